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
