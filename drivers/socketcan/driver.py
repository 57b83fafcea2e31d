"""SocketCAN driver: a CAN-bus ROV through a DBC-described protocol, over python-can.

Receive: a python-can Notifier thread feeds the latest-value store; :meth:`read` turns the
store into a Measurement (SI units, NED/FRD) without touching the bus. Send: the thruster
frames every tick (neutral unless armed), a station heartbeat, arm/disarm requests that
wait for the vehicle's acknowledgement. Health: a silent vehicle, a missing vehicle
heartbeat, vehicle-reported faults, bus-off, an error-frame burst and failing sends are
faults, so the station fails safe.
"""

from __future__ import annotations

import atexit
import logging
import math
import socket
import time
import weakref
from collections.abc import Callable, Mapping
from typing import Any

import can

from drivers.base import DriverBase
from drivers.messages import DriverError, Health, Measurement, ThrusterCommands
from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.candump import CandumpTap
from drivers.socketcan.codec import FrameEncoder, RxCodec, ThrusterFrames, choice_name, choice_value
from drivers.socketcan.dbc import SignalRef
from drivers.socketcan.dronecan_out import RawCommandFrames
from drivers.socketcan.measure import MeasurementReader
from drivers.socketcan.settings import SocketCanSettings
from drivers.socketcan.store import FrameStore
from sim.params import VehicleParams

SOCKETCAND_LOGGER = "can.interfaces.socketcand.socketcand"
ARM_RESEND_S = 0.25  # an unanswered arm/disarm request is repeated (same token) this often
PROBE_TIMEOUT_S = 2.0


class _PartialReadFilter(logging.Filter):
    """python-can's socketcand client logs a warning whenever a TCP read ends mid-frame, which
    is ordinary on a busy stream; keep its other warnings."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Got incomplete message")


def quiet_socketcand_partial_reads() -> None:
    """Install the filter on python-can's socketcand logger (once)."""
    logger = logging.getLogger(SOCKETCAND_LOGGER)
    if not any(isinstance(f, _PartialReadFilter) for f in logger.filters):
        logger.addFilter(_PartialReadFilter())


class SocketCanDriver(DriverBase):
    """A vehicle on a CAN bus (socketcan, virtual, socketcand, or any python-can interface)."""

    Settings = SocketCanSettings

    def __init__(
        self,
        settings: Mapping[str, object] | SocketCanSettings | None = None,
        *,
        vehicle: VehicleParams,
        now: Callable[[], float],
    ) -> None:
        if isinstance(settings, SocketCanSettings):
            self.settings = settings
        else:
            self.settings = SocketCanSettings.model_validate(dict(settings or {}))
        s = self.settings
        self.n_thrusters = vehicle.n_thrusters
        self._now = now
        self.armed = False
        db = dbcmod.load_dbc(s.dbc_file)
        self._db = db
        c = s.commands
        thruster_refs = [SignalRef.parse(t) for t in c.thrusters]
        try:
            if s.output == "dronecan":
                d = s.dronecan
                self._thrusters: ThrusterFrames | RawCommandFrames = RawCommandFrames(
                    self.n_thrusters, node_id=d.node_id, priority=d.priority, esc_index=d.esc_index
                )
            else:
                self._thrusters = ThrusterFrames(db, thruster_refs, self.n_thrusters, s.counter_signal)
        except ValueError as exc:
            raise DriverError(f"socketcan driver: {exc}") from None
        hb_ref = SignalRef.parse(c.heartbeat_state)
        self._hb_state = hb_ref.signal
        self._hb_encoder = FrameEncoder(dbcmod.message(db, hb_ref.message), s.counter_signal)
        self._hb_values = {
            armed: choice_value(self._hb_encoder.message, hb_ref.signal, "ARMED" if armed else "DISARMED", int(armed))
            for armed in (False, True)
        }
        self._hb_period_s = s.heartbeat_period_s or dbcmod.cycle_time_s(self._hb_encoder.message) or 0.2
        req = SignalRef.parse(c.arm_request)
        self._arm_request_signal = req.signal
        self._arm_token_signal = SignalRef.parse(c.arm_token).signal
        self._arm = FrameEncoder(dbcmod.message(db, req.message), None)
        self._arm_values = {
            want: choice_value(self._arm.message, req.signal, "ARM" if want else "DISARM", int(want))
            for want in (False, True)
        }
        self._ack = {
            "token": SignalRef.parse(c.ack_token),
            "armed": SignalRef.parse(c.ack_armed),
            "result": SignalRef.parse(c.ack_result),
        }
        tx = {hb_ref.message, req.message, *(r.message for r in thruster_refs)}
        self._codec = RxCodec(db, tx, s.counter_signal)
        self._reader = MeasurementReader(db, s)
        self._bus: can.BusABC | None = None
        self._notifier: can.Notifier | None = None
        self._store: FrameStore | None = None
        self._tap: CandumpTap | None = None
        self._token = 0
        self._last_hb_s = -math.inf
        self._armed_since_seq = 0  # status sequence number when the arm was acknowledged
        self._tx: dict[str, int] = {"tx_frames": 0, "tx_errors": 0, "tx_consecutive_errors": 0}
        self._latency_s = math.nan
        self._events: list[tuple[float, str, str]] = []
        self._last_faults: tuple[str, ...] = ()
        self._cached: tuple[int, Measurement] = (-1, Measurement())
        self._atexit: Callable[[], None] | None = None
        self._pending_disarm: tuple[int, int, float, float] | None = None  # token, seq0, sent, last sent
        self._server_closed = False

    # -- lifecycle -----------------------------------------------------------------------
    def open(self) -> None:
        if self._bus is not None:
            return
        s = self.settings
        kwargs: dict[str, Any] = {"interface": s.interface, "channel": s.channel}
        if s.bitrate is not None:
            kwargs["bitrate"] = s.bitrate
        if s.interface == "socketcand":
            quiet_socketcand_partial_reads()
            self._probe_socketcand()
            kwargs.update(host=s.host, port=s.port, tcp_tune=True)
        where = f"{s.interface} bus {s.channel!r}" + (f" at {s.host}:{s.port}" if s.interface == "socketcand" else "")
        try:
            self._bus = can.Bus(**kwargs)
        except (can.CanError, OSError, ValueError) as exc:
            raise DriverError(f"socketcan driver: cannot open {where}: {exc}") from None
        if s.candump is not None:
            self._tap = CandumpTap(s.candump, s.channel)
        self._store = FrameStore(self._codec, self._now, tap=self._tap)
        self._notifier = can.Notifier(self._bus, [self._store], timeout=0.1)
        ref = weakref.ref(self)
        self._atexit = lambda: (d := ref()) is not None and d._send_neutral()  # type: ignore[func-returns-value]
        atexit.register(self._atexit)
        self._send_neutral()

    def close(self) -> None:
        if self._bus is None:
            return
        self.armed = False
        self._send_neutral()
        self._send(self._arm_frame(False))
        if self._notifier is not None:
            self._notifier.stop(timeout=1.0)
        self._bus.shutdown()
        if self._tap is not None:
            self._tap.close()
        if self._atexit is not None:
            atexit.unregister(self._atexit)
        self._bus = None
        self._notifier = None

    # -- the protocol --------------------------------------------------------------------
    def read(self, now_s: float) -> Measurement:
        store = self._require_store()
        version, cached = self._cached
        if store.version != version:
            cached = self._reader.measurement(store.snapshot())
            self._cached = (store.version, cached)
        return cached

    def write(self, commands: ThrusterCommands) -> None:
        self._require_store()
        if len(commands.normalised) != self.n_thrusters:
            self._send_neutral()
            raise DriverError(
                f"socketcan driver: expected {self.n_thrusters} thruster commands, got {len(commands.normalised)}"
            )
        if self.armed:
            try:
                frames = self._thrusters.frames(commands.normalised, commands.pwm_us)
            except ValueError as exc:
                self._send_neutral()
                raise DriverError(f"socketcan driver: {exc}; sent neutral") from None
        else:
            frames = self._thrusters.neutral()
        for frame in frames:
            self._send(frame)
        self._heartbeat_if_due()
        self._follow_disarm()

    def arm(self) -> None:
        """Arm through the request/acknowledgement handshake. Blocks (on the store's condition,
        at most ``arm_timeout_s`` for each step) until the vehicle is heard, fresh frames and a
        fresh status, then until it acknowledges; raises DriverError with the reason if not."""
        store = self._require_store()
        s = self.settings

        def heard(st: FrameStore) -> bool:
            now = self._now()
            status = st.latest(s.status.message)
            return (now - st.last_valid_s <= s.link_timeout_s and status is not None
                    and now - status.time_s <= s.status_timeout_s)

        if not store.wait_until(heard, s.arm_timeout_s):
            link_age = self._now() - store.last_valid_s
            if not link_age <= s.link_timeout_s:  # also NaN: never heard
                raise DriverError("socketcan driver: cannot arm: no valid frame from the vehicle"
                                  + ("" if math.isnan(link_age) else f" for {link_age:.2f} s"))
            raise DriverError(f"socketcan driver: cannot arm: no {s.status.message} from the vehicle "
                              f"within {s.status_timeout_s:g} s")
        self._send_neutral()
        armed, result = self._request_arm()
        if not armed or result != "ACCEPTED" and result != "0":
            raise DriverError(f"socketcan driver: the vehicle refused to arm: {result}")
        status = store.latest(self.settings.status.message)
        self._armed_since_seq = 0 if status is None else status.seq
        self.armed = True
        self._heartbeat()
        self._event("info", "vehicle armed (acknowledged)")

    def disarm(self) -> None:
        """Thrust stops at once (neutral setpoints, heartbeat DISARMED) and a disarm request
        goes out; it never blocks the tick. Its acknowledgement is followed up on each
        :meth:`write`: the request is repeated every ``ARM_RESEND_S`` until the vehicle answers
        or ``arm_timeout_s`` passes (station clock), with an event either way."""
        self.armed = False
        if self._bus is None:
            return
        self._send_neutral()
        token, seq0 = self._new_request()
        self._send(self._arm_frame(False))
        self._pending_disarm = (token, seq0, self._now(), self._now())

    def health(self, now_s: float) -> Health:
        if self._store is None or self._bus is None:
            return Health(ok=False, link_age_s=math.inf, faults=("closed",), counters=self._counters())
        s = self.settings
        store = self._store
        faults: list[str] = []
        link_age = math.inf if math.isnan(store.last_valid_s) else now_s - store.last_valid_s
        if link_age > s.link_timeout_s:
            faults.append("link_lost")
        status = store.latest(s.status.message)
        if status is None or now_s - status.time_s > s.status_timeout_s:
            faults.append("heartbeat_lost")
        battery_v = math.nan
        if status is not None:
            faults += self._reader.status_faults(status.values, armed=self.armed and status.seq > self._armed_since_seq)
            battery_v = self._reader.battery_v(status.values)
            if self.armed and status.seq > self._armed_since_seq + 1 and not self._reader.vehicle_armed(status.values):
                faults.append("vehicle_disarmed")
        if s.battery_min_v is not None and battery_v < s.battery_min_v:
            faults.append("battery_low")
        if store.bus_off:
            faults.append("bus_off")
        if store.errors_since(now_s - s.error_window_s) >= s.error_frames_limit:
            faults.append("bus_errors")
        if self._tx["tx_consecutive_errors"] >= s.tx_fail_limit:
            faults.append("tx_failed")
        if now_s - store.last_exception_s <= s.link_timeout_s:  # NaN (never) compares False
            faults.append("rx_failed")
        if "link_lost" in faults and s.interface == "socketcand" and not self._server_closed:
            self._server_closed = self._socketcand_closed()
        if self._server_closed:
            faults.append("socketcand_closed")
        result = tuple(faults)
        if result != self._last_faults:
            appeared = [f for f in result if f not in self._last_faults]
            cleared = [f for f in self._last_faults if f not in result]
            if appeared:
                self._event("warning", "CAN faults: " + ", ".join(appeared))
            if cleared:
                self._event("info", "CAN faults cleared: " + ", ".join(cleared))
            self._last_faults = result
        return Health(
            ok=not result,
            link_age_s=link_age,
            faults=result,
            counters=self._counters(),
            battery_v=battery_v,
            latency_s=self._latency_s,
            detail=store.last_exception,
        )

    def drain_events(self) -> list[tuple[float, str, str]]:
        """Events since the last call, as (station time, level, text), for the run log."""
        events, self._events = self._events, []
        return events

    @property
    def store(self) -> FrameStore:
        """The latest-value store (open drivers only)."""
        return self._require_store()

    @property
    def tx_frames(self) -> int:
        return self._tx["tx_frames"]

    # -- internals -----------------------------------------------------------------------
    def _require_store(self) -> FrameStore:
        if self._store is None or self._bus is None:
            raise DriverError("socketcan driver is not open")
        return self._store

    def _probe_socketcand(self) -> None:
        """python-can's socketcand client retries a refused connection for 10 s; find out
        at once, with a message that says what to start."""
        s = self.settings
        try:
            with socket.create_connection((s.host, s.port), timeout=PROBE_TIMEOUT_S):
                pass
        except OSError as exc:
            raise DriverError(
                f"socketcan driver: no socketcand server at {s.host}:{s.port} ({exc}); start socketcand "
                f"on the vehicle's machine or `rov-station sim-vehicle can --serve {s.host}:{s.port}`"
            ) from None

    def _socketcand_closed(self) -> bool:
        """python-can's socketcand client does not notice that the server closed the
        connection: its receive returns nothing at once, so its Notifier thread spins. When
        the link is lost, peek at the client's socket; at end of stream stop the Notifier
        (the fault stays: a new connection needs a new driver)."""
        sock = getattr(self._bus, "_SocketCanDaemonBus__socket", None)
        if not isinstance(sock, socket.socket):
            return False
        try:
            closed = sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
        except BlockingIOError:
            return False  # open, nothing to read: a silent vehicle, not a closed server
        except OSError:
            closed = True
        if closed and self._notifier is not None:
            self._notifier.stop(timeout=1.0)
            self._event("error", f"socketcand server {self.settings.host}:{self.settings.port} closed the connection")
        return closed

    def _send(self, frame: can.Message) -> bool:
        if self._bus is None:
            return False
        frame.channel = self.settings.channel
        frame.is_rx = False
        frame.timestamp = time.time()
        try:
            self._bus.send(frame, timeout=0.05)
        except (can.CanError, OSError) as exc:
            self._tx["tx_errors"] += 1
            self._tx["tx_consecutive_errors"] += 1
            if self._tx["tx_consecutive_errors"] == self.settings.tx_fail_limit:
                self._event("error", f"CAN send failing: {exc}")
            return False
        self._tx["tx_frames"] += 1
        self._tx["tx_consecutive_errors"] = 0
        if self._tap is not None:
            self._tap(frame)
        return True

    def _send_neutral(self) -> None:
        if self._bus is None:
            return
        for frame in self._thrusters.neutral():
            self._send(frame)
        self._heartbeat()

    def _heartbeat_if_due(self) -> None:
        if self._now() - self._last_hb_s >= self._hb_period_s - 1e-9:
            self._heartbeat()

    def _heartbeat(self) -> None:
        self._last_hb_s = self._now()
        self._send(self._hb_encoder.encode({self._hb_state: self._hb_values[self.armed]}))

    def _arm_frame(self, want: bool) -> can.Message:
        return self._arm.encode({self._arm_request_signal: self._arm_values[want], self._arm_token_signal: self._token})

    def _new_request(self) -> tuple[int, int]:
        """A fresh token and the acknowledgement sequence number it must exceed."""
        self._pending_disarm = None
        self._token = (self._token + 1) % 256
        before = self._require_store().latest(self._ack["token"].message)
        return self._token, 0 if before is None else before.seq

    def _answer(self, token: int, seq0: int) -> tuple[bool, str] | None:
        """(vehicle armed, result name) of the acknowledgement of request ``token``, if any."""
        ack = self._require_store().latest(self._ack["token"].message)
        if ack is None or ack.seq <= seq0 or int(ack.values[self._ack["token"].signal]) != token:
            return None
        result_ref = self._ack["result"]
        result = choice_name(dbcmod.message(self._db, result_ref.message), result_ref.signal,
                             ack.values[result_ref.signal])
        return bool(ack.values[self._ack["armed"].signal]), result

    def _request_arm(self) -> tuple[bool, str]:
        """Send an arm request and wait (wall clock, on the store's condition) for its answer."""
        store = self._require_store()
        token, seq0 = self._new_request()
        timeout = self.settings.arm_timeout_s
        start = time.monotonic()
        deadline = start + timeout
        while True:
            self._send(self._arm_frame(True))
            remaining = deadline - time.monotonic()
            if store.wait_until(lambda st: self._answer(token, seq0) is not None,
                                min(ARM_RESEND_S, max(remaining, 0.0))):
                break
            if time.monotonic() >= deadline:
                raise DriverError(
                    f"socketcan driver: no {self._ack['token'].message} for the arm request within {timeout:g} s"
                )
        self._latency_s = time.monotonic() - start
        answer = self._answer(token, seq0)
        assert answer is not None
        return answer

    def _follow_disarm(self) -> None:
        if self._pending_disarm is None:
            return
        token, seq0, sent_s, last_s = self._pending_disarm
        now = self._now()
        answer = self._answer(token, seq0)
        if answer is not None:
            self._pending_disarm = None
            armed, result = answer
            if armed:
                self._event("error", f"the vehicle is still armed after a disarm request: {result}")
            else:
                self._event("info", "vehicle disarmed (acknowledged)")
        elif now - sent_s > self.settings.arm_timeout_s:
            self._pending_disarm = None
            self._event("warning", f"no {self._ack['token'].message} for the disarm request within "
                                   f"{self.settings.arm_timeout_s:g} s; thrusters are held neutral")
        elif now - last_s >= ARM_RESEND_S:
            self._send(self._arm_frame(False))
            self._pending_disarm = (token, seq0, sent_s, now)

    def _event(self, level: str, text: str) -> None:
        self._events.append((self._now(), level, text))

    def _counters(self) -> dict[str, int]:
        counts = {} if self._store is None else self._store.counters()
        counts.update(self._tx)
        return counts
