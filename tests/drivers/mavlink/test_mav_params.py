"""The driver reads FRAME_CONFIG, MOT_n_DIRECTION and SERVOn_FUNCTION from the simulated ArduSub
over UDP and turns a disagreement with the vehicle file into arm blockers."""

from __future__ import annotations

import time

import pytest

from drivers.mavlink import MavlinkDriver
from drivers.mavlink.vehicle_check import PARAM_NAMES
from sim.ardusub.settings import ArduSubSettings, passthrough_functions
from station.config.vehicle import load_vehicle
from station.paths import shipped

pytestmark = pytest.mark.integration
PASSTHROUGH = ArduSubSettings(servo_functions=passthrough_functions(8))


def clock():
    t0 = time.monotonic()
    return lambda: time.monotonic() - t0


def driver_for(vt, vehicle: str, **settings: object) -> MavlinkDriver:
    params = load_vehicle(shipped("vehicles", vehicle)).to_params()
    base = {"connection": vt.address, "output": "passthrough", "thruster_channels": list(range(1, 9)),
            "param_timeout_s": 0.3}
    return MavlinkDriver(base | settings, vehicle=params, now=clock())


def test_the_published_heavy_file_is_refused_in_stock_passthrough(vehicle_thread) -> None:
    vt = vehicle_thread(PASSTHROUGH)
    driver = driver_for(vt, "bluerov2_heavy")
    with driver:
        state = driver.wait_params(5.0)
        assert state.complete and state.values["FRAME_CONFIG"] == 2.0
        assert [state.values[f"MOT_{n}_DIRECTION"] for n in range(1, 9)] == [1.0] * 8  # as ArduSub ships
        assert [state.values[f"SERVO{n}_FUNCTION"] for n in range(1, 9)] == [float(50 + n) for n in range(1, 9)]
        blockers = driver.health(0.0).arm_blockers
        assert [b.split(" ", 1)[0] for b in blockers] == ["T1", "T2", "T3", "T4", "T5", "T8"]
        assert all(b.endswith("reversed = true") for b in blockers)
        assert driver.vehicle_check().corrected_lines() == [f"T{n}: reversed = true" for n in (1, 2, 3, 4, 5, 8)]


def test_the_ardusub_heavy_file_passes_and_a_turned_motor_is_seen(vehicle_thread) -> None:
    vt = vehicle_thread(PASSTHROUGH)
    with driver_for(vt, "bluerov2_heavy_ardusub") as driver:
        assert driver.wait_params(5.0).complete
        assert driver.health(0.0).arm_blockers == ()
    turned = vehicle_thread(ArduSubSettings(servo_functions=passthrough_functions(8), motor_directions=(1, 1, 1, 1, 1, -1, 1, 1)))
    with driver_for(turned, "bluerov2_heavy_ardusub") as driver:
        driver.wait_params(5.0)
        (blocker,) = driver.health(0.0).arm_blockers
        assert blocker.startswith("T6 on RC6 -> SERVO6") and "MOT_6_DIRECTION = -1" in blocker
        assert blocker.endswith("reversed = true")


def test_unanswered_parameter_requests_block_arming_in_passthrough_only(vehicle_thread) -> None:
    vt = vehicle_thread(PASSTHROUGH)
    vt.vehicle.parameters = {}  # a vehicle that never answers PARAM_REQUEST_READ
    driver = driver_for(vt, "bluerov2_heavy_ardusub", param_retries=2, param_timeout_s=0.2)
    with driver:
        early = driver.health(0.0).arm_blockers
        assert len(early) == 1 and early[0].startswith("vehicle parameters not read yet: FRAME_CONFIG")
        state = driver.wait_params(5.0)
        assert state.failed and state.attempts == 2 and set(state.missing) == set(PARAM_NAMES)
        (blocker,) = driver.health(0.0).arm_blockers
        assert blocker.startswith("vehicle parameters not read: FRAME_CONFIG, MOT_1_DIRECTION")
        assert "(no PARAM_VALUE after 2 PARAM_REQUEST_READ of 0.2 s each)" in blocker
        assert driver.health(0.0).ok  # a blocker for arming, not a link fault
    assert vt.vehicle.counters["param_unknown"] == 2 * len(PARAM_NAMES)  # asked twice, each name
    manual = vehicle_thread()
    manual.vehicle.parameters = {}
    with driver_for(manual, "bluerov2_heavy", output="manual_control", param_retries=1, param_timeout_s=0.1) as driver:
        assert driver.wait_params(5.0).failed
        assert driver.health(0.0).arm_blockers == ()  # MANUAL_CONTROL: ArduSub's own mixer allocates


def test_manual_control_against_a_passthrough_vehicle_is_refused(vehicle_thread) -> None:
    vt = vehicle_thread(PASSTHROUGH)
    with driver_for(vt, "bluerov2_heavy", output="manual_control") as driver:
        driver.wait_params(5.0)
        blockers = driver.health(0.0).arm_blockers
        assert len(blockers) == 8 and blockers[0].startswith("SERVO1_FUNCTION = 51 (RCIN1): with output = manual_control")
