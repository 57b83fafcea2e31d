"""First thrust follows the vehicle's arming COMMAND_ACK, never its 1 Hz heartbeat, and never
comes before the ACK (issue 9). The latency figure itself is in ``rov-station bench``
(station/bench/mavlink.py, "arming ACK to first thrust"): a shared 2-core machine stalls threads
for longer than the 0.2 s bound now and then, so this test asserts the behaviour, not the time."""

from __future__ import annotations

import math
import time

import pytest

from drivers.mavlink import MavlinkDriver
from sim.ardusub.settings import ArduSubSettings, passthrough_functions
from station.bench.mavlink import arm_to_thrust

pytestmark = pytest.mark.integration


def test_thrust_follows_the_ack_without_waiting_for_a_heartbeat(vehicle_thread, heavy) -> None:
    # the vehicle's heartbeat every 60 s: one at start, then none while the test runs, so only
    # a driver that takes the ACK as the arming can send thrust at all
    t0 = time.monotonic()
    settings = {"connection": "udpin:127.0.0.1:0", "output": "passthrough", "thruster_channels": list(range(1, 9)),
                "heartbeat_timeout_s": 30.0}
    driver = MavlinkDriver(settings, vehicle=heavy, now=lambda: time.monotonic() - t0)
    _, port = driver.bind()  # the vehicle sends to us (BlueOS GCS Client Link): its first heartbeat arrives
    vt = vehicle_thread(ArduSubSettings(servo_functions=passthrough_functions(8), heartbeat_period_s=60.0),
                        endpoint=f"udpout:127.0.0.1:{port}")
    with driver:
        hb_before = driver.status().heartbeat_time_s
        assert not driver.thrust_allowed
        ack_s, thrust_s = arm_to_thrust(driver, period_s=0.01, timeout_s=5.0)
        assert not math.isnan(ack_s), "no COMMAND_ACK for arming"
        assert not math.isnan(thrust_s), "no thrust within 5 s of arming"
        assert ack_s <= thrust_s  # never before the ACK
        assert driver.status().heartbeat_time_s == hb_before  # no heartbeat came in between
        assert driver.thrust_allowed and driver.read(0.0).armed
        assert driver.health(driver._now()).faults == ()  # noqa: SLF001  armed by ACK: no vehicle_disarmed
        assert vt.vehicle.armed
        print(f"arming ACK to first thrust: {1e3 * (thrust_s - ack_s):.1f} ms")
        driver.disarm()  # the disarming ACK stops thrust at once, too
        assert not driver.thrust_allowed and not vt.vehicle.armed
