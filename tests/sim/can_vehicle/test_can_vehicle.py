"""The simulated CAN vehicle, stepped in lockstep: sensor frames at their rates, thrust only
while armed, its own command and heartbeat timeouts, the arm handshake, untrusted input."""

from __future__ import annotations

import math
from collections import Counter

import can
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ARM, DISARM = 1, 0
RESULTS = ("ACCEPTED", "REJECTED_LEAK", "REJECTED_FAULT", "REJECTED_NO_HEARTBEAT", "REJECTED_BUSY")


def run(vehicle, seconds, dt=0.01):
    for _ in range(int(round(seconds / dt))):
        vehicle.step(dt)


def arm(vehicle, probe, delivered, token=7):
    probe.send("STATION_HEARTBEAT", State=0)
    probe.send("ARM_REQUEST", Request=ARM, Token=token)
    delivered(vehicle)
    acks = [v for n, v in probe.frames() if n == "ARM_ACK"]
    assert acks, "no ARM_ACK"
    return acks[-1]


def test_sensor_frames_come_at_the_sensors_rates(make_vehicle, probe, params):
    vehicle = make_vehicle()
    run(vehicle, 2.0)
    frames = probe.frames()
    counts = Counter(name for name, _ in frames)
    s = params.sensors
    assert counts["DEPTH"] == pytest.approx(2.0 * s.depth.rate_hz, abs=2)
    assert counts["ATTITUDE"] == pytest.approx(2.0 * s.ahrs.rate_hz, abs=2)
    assert counts["DVL_VELOCITY"] == pytest.approx(2.0 * s.dvl.rate_hz, abs=3)
    assert counts["DVL_ALTITUDE"] == counts["DVL_VELOCITY"]
    assert counts["VEHICLE_STATUS"] == pytest.approx(20, abs=1)  # the DBC's 100 ms cycle time
    depth = [v["Depth"] for n, v in frames if n == "DEPTH"]
    assert np.mean(depth) == pytest.approx(vehicle.plant.eta[2], abs=0.05)
    counters = [v["Counter"] for n, v in frames if n == "ATTITUDE"]
    assert all((b - a) % 16 == 1 for a, b in zip(counters, counters[1:]))
    alt = [v for n, v in frames if n == "DVL_ALTITUDE" and v["Valid"]]
    assert alt and alt[-1]["Altitude"] == pytest.approx(params.sensors.dvl.water_depth_m - 1.0, abs=0.1)


def test_one_missing_thruster_frame_is_a_command_timeout(make_vehicle, probe, delivered):
    vehicle = make_vehicle(command_timeout_s=0.3)
    arm(vehicle, probe, delivered)
    for _ in range(5):
        probe.send("THR_CMD_1_4", T1=0.4)  # thrusters 5-8 never commanded
        delivered(vehicle)
        run(vehicle, 0.1)
    assert vehicle.command_timed_out and np.all(vehicle.applied_commands == 0.0)


def test_thruster_frames_move_the_vehicle_only_while_armed(make_vehicle, probe, delivered):
    vehicle = make_vehicle()
    probe.send("STATION_HEARTBEAT", State=0)
    probe.thrusters([0.5] * 8)
    delivered(vehicle)
    run(vehicle, 0.1)
    assert np.all(vehicle.applied_commands == 0.0)
    ack = arm(vehicle, probe, delivered)
    assert (ack["Armed"], RESULTS[int(ack["Result"])], ack["Token"]) == (1, "ACCEPTED", 7)
    probe.thrusters([0.5, -0.5, 0.25, 0, 0, 0, 0, 1.0])
    delivered(vehicle)
    vehicle.step(0.01)
    assert vehicle.applied_commands == pytest.approx([0.5, -0.5, 0.25, 0, 0, 0, 0, 1.0], abs=2e-4)
    run(vehicle, 0.1)
    status = [v for n, v in probe.frames() if n == "VEHICLE_STATUS"]
    assert status[-1]["Armed"] == 1 and status[-1]["CommandTimeout"] == 0


def test_silent_station_neutral_after_the_command_timeout(make_vehicle, probe, delivered):
    vehicle = make_vehicle(command_timeout_s=0.3, heartbeat_timeout_s=5.0)
    arm(vehicle, probe, delivered)
    probe.thrusters([0.6] * 8)
    delivered(vehicle)
    vehicle.step(0.01)
    assert np.all(vehicle.applied_commands > 0.5)
    run(vehicle, 0.25)
    assert np.all(vehicle.applied_commands > 0.5)  # still within the timeout
    run(vehicle, 0.1)
    assert np.all(vehicle.applied_commands == 0.0)
    assert vehicle.command_timed_out and vehicle.armed
    run(vehicle, 0.2)
    assert [v["CommandTimeout"] for n, v in probe.frames() if n == "VEHICLE_STATUS"][-1] == 1
    probe.thrusters([0.2] * 8)  # commands again: thrust again
    delivered(vehicle)
    vehicle.step(0.01)
    assert vehicle.applied_commands == pytest.approx([0.2] * 8, abs=2e-4)


def test_lost_station_heartbeat_disarms(make_vehicle, probe, delivered):
    vehicle = make_vehicle(heartbeat_timeout_s=0.5)
    arm(vehicle, probe, delivered)
    assert vehicle.armed
    for _ in range(10):  # thruster frames alone are not a heartbeat
        probe.thrusters([0.3] * 8)
        delivered(vehicle)
        run(vehicle, 0.06)
    assert not vehicle.armed and vehicle.heartbeat_lost
    assert np.all(vehicle.applied_commands == 0.0)
    assert [v["HeartbeatLost"] for n, v in probe.frames() if n == "VEHICLE_STATUS"][-1] == 1


@pytest.mark.parametrize(
    ("setup", "result"),
    [("leak", "REJECTED_LEAK"), ("fault", "REJECTED_FAULT"), ("silent", "REJECTED_NO_HEARTBEAT")],
)
def test_arm_is_refused_with_a_reason(make_vehicle, probe, delivered, setup, result):
    vehicle = make_vehicle()
    if setup == "leak":
        vehicle.leak = True
    elif setup == "fault":
        vehicle.faults.add("FaultThruster")
    if setup != "silent":
        probe.send("STATION_HEARTBEAT", State=0)
    probe.send("ARM_REQUEST", Request=ARM, Token=42)
    delivered(vehicle)
    ack = [v for n, v in probe.frames() if n == "ARM_ACK"][-1]
    assert (ack["Armed"], RESULTS[int(ack["Result"])], ack["Token"]) == (0, result, 42)
    assert not vehicle.armed


def test_disarm_request_is_acknowledged(make_vehicle, probe, delivered):
    vehicle = make_vehicle()
    arm(vehicle, probe, delivered)
    probe.send("ARM_REQUEST", Request=DISARM, Token=8)
    delivered(vehicle)
    ack = [v for n, v in probe.frames() if n == "ARM_ACK"][-1]
    assert (ack["Armed"], ack["Result"], ack["Token"]) == (0, 0, 8)
    assert not vehicle.armed


def test_repeated_counters_are_stale_and_ignored(make_vehicle, probe, delivered):
    vehicle = make_vehicle()
    arm(vehicle, probe, delivered)
    probe.send("THR_CMD_1_4", counter=5, T1=0.4)
    probe.send("THR_CMD_1_4", counter=5, T1=0.9)  # a repeat: stale
    probe.send("THR_CMD_1_4", counter=3, T1=0.9)  # backwards: stale
    probe.send("THR_CMD_5_8", T5=0.1)
    delivered(vehicle)
    vehicle.step(0.01)
    assert vehicle.applied_commands[0] == pytest.approx(0.4, abs=2e-4)
    assert vehicle.counts["rx_stale"] == 2


def test_muted_vehicle_sends_nothing_and_error_frames_can_be_injected(make_vehicle, probe):
    vehicle = make_vehicle()
    vehicle.muted = True
    run(vehicle, 0.5)
    assert probe.frames() == []
    vehicle.send_error_frame(0x040)
    assert [n for n, _ in probe.frames()] == ["<error>"]


@pytest.fixture
def fuzzed_vehicle(make_vehicle, probe, delivered):
    vehicle = make_vehicle()
    arm(vehicle, probe, delivered)
    return vehicle


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, 0x7FF), st.booleans(), st.binary(min_size=0, max_size=8)), max_size=30))
def test_random_frames_never_crash_the_vehicle_and_are_counted(fuzzed_vehicle, probe, delivered, frames):
    vehicle = fuzzed_vehicle  # one vehicle for all examples: state carries over, as on a real bus
    before = dict(vehicle.counts)
    for can_id, extended, data in frames:
        probe.send_raw(can.Message(arbitration_id=can_id, is_extended_id=extended, data=data))
    delivered(vehicle)
    vehicle.step(0.01)
    handled = ("rx_thruster", "rx_heartbeat", "rx_arm", "rx_dronecan", "rx_ignored", "rx_bad", "rx_stale")
    got = sum(vehicle.counts[k] - before[k] for k in handled)
    assert vehicle.counts["rx_frames"] - before["rx_frames"] == len(frames)
    assert got == len(frames)
    assert np.all(np.isfinite(vehicle.applied_commands))


def test_dronecan_esc_input(make_vehicle, probe, delivered):
    from drivers.socketcan.dronecan_out import RawCommandFrames

    vehicle = make_vehicle(thruster_input="dronecan")
    arm(vehicle, probe, delivered)
    encoder = RawCommandFrames(8, node_id=100, priority=16, esc_index=None)
    target = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7, -0.8]
    for frame in encoder.frames(target):
        probe.send_raw(frame)
    probe.thrusters([0.9] * 8)  # DBC setpoints are ignored when the ESCs speak DroneCAN
    delivered(vehicle)
    vehicle.step(0.01)
    assert vehicle.applied_commands == pytest.approx(target, abs=2e-4)
    assert vehicle.counts["rx_dronecan"] == 1
    assert not math.isnan(vehicle.plant.eta[2])
