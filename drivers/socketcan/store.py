"""The latest-value store: a python-can Listener fed by the Notifier's receive thread.

Every received frame is classified by the :class:`~drivers.socketcan.codec.RxCodec` and
counted; valid frames replace the latest values of their message, stamped with the station
clock at arrival and with the frame's own bus-side time stamp (python-can's ``timestamp``: the
kernel's on SocketCAN, the server's on socketcand; the DBC carries no sample time), which the
sensor checks' rate limits use: frames queued in the socket while the receive thread waited
for the CPU were on the bus at their own times, not at the time the thread took them. Error
frames feed the bus health (bus-off, error rate). Readers take snapshots from the tick thread;
waiters (arming) block on a condition, never on a sleep.
"""

from __future__ import annotations

import math
import threading
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import can

from drivers.socketcan.codec import RxCodec, RxKind

# SocketCAN error classes (linux/can/error.h), carried in an error frame's identifier
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100
ERROR_BACKOFF_S = 0.05  # after the bus itself raised: give the interface room before retrying


@dataclass(frozen=True, slots=True)
class Latest:
    """One message's latest valid values (physical, DBC units), its arrival time on the
    station clock, its sequence number (1 for the first, +1 per valid frame) and its bus-side
    time stamp (another clock, untrusted; NaN when the frame had none)."""

    time_s: float
    values: Mapping[str, float]
    seq: int
    sample_s: float = math.nan


def bus_time_s(raw: object) -> float:
    """A frame's bus-side time stamp in seconds; NaN unless a finite positive number (0 is
    python-can's "none")."""
    if not isinstance(raw, (int, float)) or isinstance(raw, bool):
        return math.nan
    value = float(raw)
    return value if math.isfinite(value) and value > 0.0 else math.nan


class FrameStore(can.Listener):
    def __init__(
        self,
        codec: RxCodec,
        now: Callable[[], float],
        *,
        error_history: int = 256,
        tap: Callable[[can.Message], None] | None = None,
    ) -> None:
        self._codec = codec
        self._now = now
        self._tap = tap
        self._cond = threading.Condition()
        self._stopped = threading.Event()
        self._latest: dict[str, Latest] = {}
        self._counts: dict[str, int] = {kind.value: 0 for kind in RxKind}
        self._counts["rx_total"] = 0
        self._counts["rx_bus_exceptions"] = 0
        self._error_times: deque[float] = deque(maxlen=error_history)
        self.version = 0  # +1 per valid frame: readers rebuild only when it moved
        self.last_valid_s = math.nan
        self.bus_off = False
        self.last_exception: str = ""
        self.last_exception_s = math.nan

    # -- the receive thread --------------------------------------------------------------
    def on_message_received(self, msg: can.Message) -> None:
        t = self._now()
        if self._tap is not None:
            self._tap(msg)
        kind, name, values = self._codec.classify(msg)
        with self._cond:
            self._counts["rx_total"] += 1
            self._counts[kind.value] += 1
            if kind is RxKind.OK:
                previous = self._latest.get(name)
                self._latest[name] = Latest(t, values, 1 if previous is None else previous.seq + 1,
                                            bus_time_s(msg.timestamp))
                self.version += 1
                self.last_valid_s = t
                self.bus_off = False  # a frame got through: the bus is up
            elif kind is RxKind.ERROR_FRAME:
                self._error_times.append(t)
                if msg.arbitration_id & CAN_ERR_BUSOFF:
                    self.bus_off = True
                elif msg.arbitration_id & CAN_ERR_RESTARTED:
                    self.bus_off = False
            self._cond.notify_all()

    def on_error(self, exc: Exception) -> None:
        """The bus raised inside the Notifier: record it (a health fault) and back off."""
        with self._cond:
            self._counts["rx_bus_exceptions"] += 1
            self.last_exception = f"{type(exc).__name__}: {exc}"
            self.last_exception_s = self._now()
            self._cond.notify_all()
        self._stopped.wait(ERROR_BACKOFF_S)

    def stop(self) -> None:
        self._stopped.set()
        with self._cond:
            self._cond.notify_all()

    # -- readers (any thread) ------------------------------------------------------------
    def latest(self, name: str) -> Latest | None:
        return self._latest.get(name)

    def snapshot(self) -> dict[str, Latest]:
        with self._cond:
            return dict(self._latest)

    def counters(self) -> dict[str, int]:
        with self._cond:
            return dict(self._counts)

    def errors_since(self, t_s: float) -> int:
        """Error frames that arrived at or after station time ``t_s``."""
        with self._cond:
            return sum(1 for e in self._error_times if e >= t_s)

    def wait_until(self, predicate: Callable[[FrameStore], bool], timeout_s: float) -> bool:
        """Block until ``predicate(self)`` holds (re-checked after every frame), or the
        timeout (wall-clock seconds) passes, or the store is stopped. Returns the predicate."""
        with self._cond:
            return self._cond.wait_for(
                lambda: predicate(self) or self._stopped.is_set(), timeout=timeout_s
            ) and predicate(self)

    def wait_for_frames(self, total: int, timeout_s: float) -> bool:
        """Block until at least ``total`` frames (of any kind) have been received."""
        return self.wait_until(lambda s: s._counts["rx_total"] >= total, timeout_s)
