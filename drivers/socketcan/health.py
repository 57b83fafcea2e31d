"""Which faults the bus and the vehicle show now: any one sends the station to failsafe."""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.socketcan.measure import MeasurementReader
from drivers.socketcan.settings import SocketCanSettings
from drivers.socketcan.store import FrameStore


@dataclass(frozen=True, slots=True)
class LinkState:
    """The station's side of the link that the faults depend on."""

    armed: bool
    armed_since_seq: int  # status sequence number when the vehicle acknowledged the arm
    tx_consecutive_errors: int


def assess(
    store: FrameStore, reader: MeasurementReader, s: SocketCanSettings, now_s: float, link: LinkState
) -> tuple[list[str], float, float]:
    """(faults, link age s, battery V) at station time ``now_s``.

    link_lost: nothing valid for link_timeout_s; heartbeat_lost: no vehicle status for
    status_timeout_s; the vehicle's own faults (and, while armed, its armed faults and a
    vehicle that reports itself disarmed in two statuses after the arm); battery_low;
    bus_off; bus_errors (error-frame burst); tx_failed; rx_failed (the interface raised).
    """
    faults: list[str] = []
    link_age = math.inf if math.isnan(store.last_valid_s) else now_s - store.last_valid_s
    if link_age > s.link_timeout_s:
        faults.append("link_lost")
    status = store.latest(s.status.message)
    if status is None or now_s - status.time_s > s.status_timeout_s:
        faults.append("heartbeat_lost")
    battery_v = math.nan
    if status is not None:
        since_arm = link.armed and status.seq > link.armed_since_seq
        faults += reader.status_faults(status.values, armed=since_arm)
        battery_v = reader.battery_v(status.values)
        if link.armed and status.seq > link.armed_since_seq + 1 and not reader.vehicle_armed(status.values):
            faults.append("vehicle_disarmed")
    if s.battery_min_v is not None and battery_v < s.battery_min_v:
        faults.append("battery_low")
    if store.bus_off:
        faults.append("bus_off")
    if store.errors_since(now_s - s.error_window_s) >= s.error_frames_limit:
        faults.append("bus_errors")
    if link.tx_consecutive_errors >= s.tx_fail_limit:
        faults.append("tx_failed")
    if now_s - store.last_exception_s <= s.link_timeout_s:  # NaN (never) compares False
        faults.append("rx_failed")
    return faults, link_age, battery_v


class RateMeter:
    """The arrival rate of the messages the station flies on, from the store's sequence
    numbers: O(1) per call, no per-frame work. Each message's rate is measured over
    successive windows of ``window_s`` (station clock), the first starting at its first
    frame; NaN until a window has passed."""

    def __init__(self, floors_hz: dict[str, float], window_s: float) -> None:
        self.floors_hz = dict(floors_hz)  # message -> lowest acceptable rate (Hz)
        self.window_s = window_s
        self._ref: dict[str, tuple[float, int]] = {}  # message -> (window start s, seq then)
        self.rates_hz: dict[str, float] = {name: math.nan for name in floors_hz}

    def update(self, store: FrameStore, now_s: float) -> None:
        for name in self.floors_hz:
            latest = store.latest(name)
            ref = self._ref.get(name)
            if ref is None:
                if latest is not None:
                    self._ref[name] = (latest.time_s, latest.seq)
                continue
            t0, seq0 = ref
            if now_s - t0 >= self.window_s:
                seq = seq0 if latest is None else latest.seq
                self.rates_hz[name] = (seq - seq0) / (now_s - t0)
                self._ref[name] = (now_s, seq)


def rate_floors_hz(cycle_times_s: dict[str, float | None], share: float) -> dict[str, float]:
    """Lowest acceptable rate of each message: ``share`` of its DBC cycle rate (messages
    without a cycle time get no floor)."""
    return {name: share / cycle for name, cycle in cycle_times_s.items() if cycle}


def arm_blockers(store: FrameStore, s: SocketCanSettings, now_s: float, meter: RateMeter) -> list[str]:
    """Why arming must wait now, one readable line each: no vehicle status yet (or too old),
    a message the station flies on (status, depth, attitude) arriving below its rate floor
    (or not measured yet). A sensor message never heard is the station's own finding (its
    signal never received), not repeated here."""
    blockers: list[str] = []
    status = store.latest(s.status.message)
    if status is None:
        blockers.append(f"no {s.status.message} from the vehicle yet")
    elif now_s - status.time_s > s.status_timeout_s:
        blockers.append(f"{s.status.message} last heard {now_s - status.time_s:.2f} s ago "
                        f"(status_timeout_s {s.status_timeout_s:g})")
    for name, floor in meter.floors_hz.items():
        rate = meter.rates_hz[name]
        if store.latest(name) is None:
            continue  # never heard: the status line above, or the station's own stale signal
        if math.isnan(rate):
            blockers.append(f"{name} rate not measured yet ({meter.window_s:g} s window)")
        elif rate < floor:
            blockers.append(f"{name} at {rate:.1f} Hz, below its floor of {floor:.1f} Hz")
    return blockers
