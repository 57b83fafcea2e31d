"""Health faults from the link state, and the stream watchdog against a vehicle that slows down."""

from __future__ import annotations

import math
import time

import pytest

from drivers.mavlink import MavlinkDriver
from drivers.mavlink.health import build_health, low_rates, rates_text
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.store import VehicleStatus
from drivers.mavlink.wire import mavlink
from drivers.messages import ThrusterCommands

S = MavlinkSettings(link_timeout_s=1.0, heartbeat_timeout_s=3.5)


def health(now_s: float = 10.0, last_rx_s: float = 9.9, status: VehicleStatus | None = None, **kw):
    status = status or VehicleStatus(armed=True, mode="MANUAL", system_status=4, heartbeat_time_s=9.5)
    args = dict(settings=S, now_s=now_s, last_rx_s=last_rx_s, status=status, counters={"rx_frames": 5},
                rates="ATTITUDE 20.0 Hz", low=[], armed_by_us=True, latency_s=0.001)
    args.update(kw)
    return build_health(**args)


def test_a_healthy_link() -> None:
    h = health()
    assert h.ok and h.faults == () and h.link_age_s == pytest.approx(0.1)
    assert h.latency_s == 0.001 and h.counters == {"rx_frames": 5}
    assert "heartbeat 0.50 s ago, mode MANUAL; ATTITUDE 20.0 Hz" in h.detail


@pytest.mark.parametrize(
    "kwargs, fault, ok",
    [
        ({"last_rx_s": 8.9}, "link_lost", False),
        ({"last_rx_s": math.nan}, "link_lost", False),
        ({"status": VehicleStatus(armed=True, system_status=4, heartbeat_time_s=6.0)}, "heartbeat_lost", False),
        ({"status": VehicleStatus(armed=False, system_status=3, heartbeat_time_s=9.5)}, "vehicle_disarmed", False),
        ({"status": VehicleStatus(armed=True, system_status=5, heartbeat_time_s=9.5)}, "vehicle_critical", True),
        ({"low": ["ATTITUDE"]}, "rate_low:ATTITUDE", True),
    ],
)
def test_faults(kwargs: dict, fault: str, ok: bool) -> None:
    h = health(**kwargs)
    assert fault in h.faults and h.ok is ok


def test_disarmed_by_the_station_is_no_fault() -> None:
    h = health(status=VehicleStatus(armed=False, system_status=3, heartbeat_time_s=9.5), armed_by_us=False)
    assert h.ok and h.faults == ()


def test_low_rates_and_their_text() -> None:
    requested = {"ATTITUDE": 20.0, "SYS_STATUS": 2.0}
    assert low_rates(requested, {"ATTITUDE": 15.9, "SYS_STATUS": 2.0}, 0.8) == ["ATTITUDE"]
    assert low_rates(requested, {}, 0.8) == ["ATTITUDE", "SYS_STATUS"]
    assert rates_text(requested, {"ATTITUDE": 19.96}) == "ATTITUDE 20.0 Hz, SYS_STATUS 0.0 Hz"


@pytest.mark.integration
def test_a_stream_that_slows_down_is_requested_again(vehicle_thread, heavy) -> None:
    vt = vehicle_thread()
    t0 = time.monotonic()
    now = lambda: time.monotonic() - t0  # noqa: E731
    settings = {"connection": vt.address, "rate_check_period_s": 0.5, "message_rates_hz": {"ATTITUDE": 20.0}}
    with MavlinkDriver(settings, vehicle=heavy, now=now) as driver:
        # behind the driver's back the vehicle drops ATTITUDE to 2 Hz (a reboot, another GCS, ...)
        vt.vehicle.streams.set_interval(mavlink.MAVLINK_MSG_ID_ATTITUDE, 500_000, vt.vehicle.time_s)
        deadline = time.monotonic() + 5.0
        neutral = ThrusterCommands.neutral(8)
        restored = lambda: vt.vehicle.streams.rate_hz(mavlink.MAVLINK_MSG_ID_ATTITUDE) == pytest.approx(20.0)  # noqa: E731
        while time.monotonic() < deadline and not (driver.service.rerequests and restored()):
            driver.write(neutral)
            time.sleep(0.05)
        assert driver.service.rerequests >= 1 and restored()
        assert driver.health(now()).counters["rate_rerequests"] >= 1
