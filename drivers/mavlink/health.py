"""Link and vehicle health from what the receive path has seen.

Faults (``Health.faults``); the first three make ``Health.ok`` False so the station fails safe:

- ``link_lost``: nothing valid from the vehicle for ``link_timeout_s`` (or never, once open);
- ``heartbeat_lost``: no autopilot HEARTBEAT for ``heartbeat_timeout_s``;
- ``vehicle_disarmed``: the station armed through this driver, the vehicle confirmed it, and
  its heartbeat now says disarmed (a vehicle-side failsafe or another ground station);
- ``vehicle_critical`` (information): HEARTBEAT.system_status is MAV_STATE_CRITICAL or worse,
  ArduSub's sign that one of its own failsafes is active;
- ``rate_low:NAME`` (information): a requested stream arrives below ``rate_tolerance`` of its rate.

Counters are cumulative: frames and datagrams received, frames lost (sequence gaps), unusable
frames by reason (``rx_bad_crc``, ``rx_truncated``, ``rx_unknown_id``, ``rx_bad_prefix``,
``rx_bad_header``, ``rx_bad_signature``, ``rx_unsigned``), frames from other systems,
datagrams from foreign addresses, frames sent, stream re-requests.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.store import VehicleStatus
from drivers.mavlink.wire import mavlink
from drivers.messages import Health

FATAL = ("link_lost", "heartbeat_lost", "vehicle_disarmed")


def low_rates(requested_hz: Mapping[str, float], measured_hz: Mapping[str, float], tolerance: float) -> list[str]:
    """Names of the requested streams that arrive below ``tolerance`` of their requested rate."""
    return [name for name, rate in requested_hz.items() if measured_hz.get(name, 0.0) < tolerance * rate]


def rates_text(requested_hz: Mapping[str, float], rates_hz: Mapping[str, float]) -> str:
    """The measured rate of each requested stream, for Health.detail."""
    return ", ".join(f"{name} {rates_hz.get(name, 0.0):.1f} Hz" for name in requested_hz)


def build_health(
    *,
    settings: MavlinkSettings,
    now_s: float,
    last_rx_s: float,
    status: VehicleStatus,
    counters: dict[str, int],
    rates: str,
    low: list[str],
    armed_by_us: bool,
    latency_s: float,
    arm_blockers: tuple[str, ...] = (),
) -> Health:
    """The Health of the link at ``now_s`` (station clock); ``rates`` is :func:`rates_text`."""
    link_age = math.inf if math.isnan(last_rx_s) else now_s - last_rx_s
    hb_age = math.inf if math.isnan(status.heartbeat_time_s) else now_s - status.heartbeat_time_s
    faults: list[str] = []
    if link_age > settings.link_timeout_s:
        faults.append("link_lost")
    if hb_age > settings.heartbeat_timeout_s:
        faults.append("heartbeat_lost")
    if armed_by_us and not status.armed:
        faults.append("vehicle_disarmed")
    if status.system_status >= mavlink.MAV_STATE_CRITICAL:
        faults.append("vehicle_critical")
    faults.extend(f"rate_low:{name}" for name in low)
    detail = f"{settings.connection} heartbeat {hb_age:.2f} s ago, mode {status.mode or '?'}; {rates}"
    return Health(
        ok=not any(f in FATAL for f in faults),
        link_age_s=link_age,
        faults=tuple(faults),
        counters=counters,
        battery_v=status.battery_v,
        latency_s=latency_s,
        detail=detail,
        arm_blockers=arm_blockers,
    )
