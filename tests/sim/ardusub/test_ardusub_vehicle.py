"""The simulated ArduSub autopilot in virtual time, driven by a scripted ground station."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink import mavutil

from drivers.mavlink.wire import WireCodec, mavlink
from sim.ardusub.failsafe import FailsafeSettings
from sim.ardusub.settings import ArduSubSettings, passthrough_functions

ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
SET_MODE = mavlink.MAV_CMD_DO_SET_MODE
INTERVAL = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
NO_PILOT_FS = FailsafeSettings(pilot_input=0)


def test_heartbeat_is_what_pymavlink_expects_of_an_ardusub(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    gcs.run(1.5)
    hb = gcs.last_heartbeat()
    assert (hb.type, hb.autopilot, hb.custom_mode) == (12, 3, 19)
    assert hb.base_mode == 81 and hb.system_status == mavlink.MAV_STATE_STANDBY
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert mavutil.mode_string_v10(hb) == "MANUAL"
    gcs.command(ARM, 1)
    gcs.run(1.1, lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 500, 0, 0)))
    hb = gcs.last_heartbeat()
    assert hb.base_mode == 209 and hb.base_mode & 128 and hb.system_status == mavlink.MAV_STATE_ACTIVE
    assert len(gcs.of_type("HEARTBEAT")) == 3  # 1 Hz


def test_arm_and_disarm_are_acknowledged_and_announced(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    gcs.command(ARM, 1)
    gcs.command(ARM, 2)  # neither arm nor disarm
    gcs.command(ARM, 0)
    assert gcs.acks(ARM) == [ACCEPTED, mavlink.MAV_RESULT_DENIED, ACCEPTED]
    texts = [m.text for _, m in gcs.of_type("STATUSTEXT")]
    assert texts == ["Arming motors", "Disarming motors"]
    ack = gcs.of_type("COMMAND_ACK")[0][1]
    assert (ack.target_system, ack.target_component) == (255, 190)


def test_modes_by_command_and_by_the_legacy_message(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    gcs.command(SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2)
    assert gcs.vehicle.mode_name == "ALT_HOLD"
    gcs.command(SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)  # GUIDED is not simulated
    gcs.command(SET_MODE, 0, 0)  # no custom-mode flag
    assert gcs.acks(SET_MODE) == [ACCEPTED, mavlink.MAV_RESULT_FAILED, mavlink.MAV_RESULT_FAILED]
    gcs.send(gcs.mav.set_mode_encode(1, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0))
    assert gcs.acks(mavlink.MAVLINK_MSG_ID_SET_MODE) == [ACCEPTED]  # ArduPilot ACKs it with command 11
    gcs.run(1.05)
    assert gcs.last_heartbeat().custom_mode == 0
    assert mavutil.mode_string_v10(gcs.last_heartbeat()) == "STABILIZE"


def test_message_intervals_and_one_shot_requests(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    gcs.command(INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, 50_000)
    gcs.command(INTERVAL, mavlink.MAVLINK_MSG_ID_PARAM_VALUE, 100_000)
    gcs.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_BATTERY_STATUS)
    gcs.command(mavlink.MAV_CMD_DO_MOTOR_TEST, 1, 1, 1600)
    assert gcs.acks(INTERVAL) == [ACCEPTED, mavlink.MAV_RESULT_DENIED]
    assert gcs.acks(mavlink.MAV_CMD_REQUEST_MESSAGE) == [ACCEPTED]
    assert gcs.acks(mavlink.MAV_CMD_DO_MOTOR_TEST) == [mavlink.MAV_RESULT_UNSUPPORTED]
    assert len(gcs.of_type("BATTERY_STATUS")) == 1
    gcs.run(5.0)
    assert len(gcs.of_type("ATTITUDE")) == pytest.approx(100, abs=1)
    assert len(gcs.of_type("SYS_STATUS")) == pytest.approx(10, abs=1)


def test_pilot_input_only_from_the_ground_station_system(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy, ArduSubSettings(failsafe=NO_PILOT_FS))
    stranger = WireCodec(42, 190)
    gcs.command(ARM, 1)
    v = gcs.vehicle
    v.receive(stranger.encode(stranger.mav.manual_control_encode(1, 0, 0, 0, 0, 0)))
    gcs.send(gcs.mav.manual_control_encode(7, 0, 0, 0, 0, 0))  # addressed to another vehicle
    gcs.run(0.5)
    assert v.counters["rx_control_refused"] == 2
    assert v.servo_us[:8] == (1500,) * 8
    gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 0, 0, 0))  # full down from the GCS
    gcs.run(0.1)
    assert v.servo_us[4:8] == (1700,) * 4  # MOT_n_DIRECTION +1 as ArduSub ships: every vertical alike (SITL)


def test_receive_reports_valid_ground_station_frames_only(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    v = gcs.vehicle
    assert not v.receive(b"\xfd\x00garbage")  # 'g' is no incompatibility flag MAVLink 2 knows
    assert not v.receive(b"\xfd\x09\x00\x00\x00")
    stranger = WireCodec(42, 1)
    assert not v.receive(stranger.encode(stranger.mav.heartbeat_encode(6, 8, 0, 0, 4, 3)))
    assert v.receive(gcs.codec.encode(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4, 3)))
    assert v.counters["rx_other_system"] == 1 and v.counters["rx_truncated"] == 1
    assert v.counters["rx_bad_header"] == 1


def test_manual_control_in_manual_descends(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy, ArduSubSettings(failsafe=NO_PILOT_FS))
    gcs.command(ARM, 1)
    gcs.run(4.0, lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 200, 0, 0)))
    v = gcs.vehicle
    assert v.plant.eta[2] > 1.0
    # throttle -0.3 with MOT_n_DIRECTION +1 (as ArduSub ships): every vertical 1620, as in SITL
    assert v.servo_us[4:8] == (1620,) * 4
    assert v.servo_us[:4] == (1500,) * 4


def test_alt_hold_holds_depth_and_stabilize_holds_heading(make_gcs, heavy_wu) -> None:
    gcs = make_gcs(heavy_wu, ArduSubSettings(failsafe=NO_PILOT_FS), depth_m=2.0)
    v = gcs.vehicle
    gcs.command(SET_MODE, 1, 2)
    gcs.command(ARM, 1)
    neutral = lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 500, 0, 0))  # noqa: E731
    gcs.run(10.0, neutral)
    assert v.plant.eta[2] == pytest.approx(2.0, abs=0.1)  # positively buoyant, yet held
    yaw = lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 500, 500, 0))  # noqa: E731
    start = float(v.plant.eta[5])
    gcs.run(2.0, yaw)
    turned = math.degrees(float(v.plant.eta[5]) - start)
    assert 30.0 < turned < 120.0  # about 34 deg/s commanded at r=500, as the recording shows
    gcs.run(1.0, neutral)
    held = float(v.plant.eta[5])
    gcs.run(4.0, neutral)
    assert abs(math.degrees(float(v.plant.eta[5]) - held)) < 3.0
    assert v.plant.eta[2] == pytest.approx(2.0, abs=0.15)
    gcs.command(SET_MODE, 1, 0)  # STABILIZE: depth no longer held, heading still is
    gcs.run(6.0, neutral)
    assert v.plant.eta[2] < 1.9
    assert abs(math.degrees(float(v.plant.eta[5]) - held)) < 3.0


def test_passthrough_drives_thrusters_by_rc_channel_even_disarmed(make_gcs, heavy) -> None:
    s = ArduSubSettings(servo_functions=passthrough_functions(8), failsafe=NO_PILOT_FS)
    gcs = make_gcs(heavy, s)
    v = gcs.vehicle
    channels = [1700, 1500, 1500, 1500, 1500, 1500, 1500, 1300] + [65535] * 10
    gcs.send(gcs.mav.rc_channels_override_encode(1, 1, *channels))
    gcs.run(0.1)
    assert not v.armed
    assert v.servo_us[:8] == (1700, 1500, 1500, 1500, 1500, 1500, 1500, 1300)
    assert v.plant.commands[0] == pytest.approx(0.5) and v.plant.commands[7] == pytest.approx(-0.5)
    gcs.send(gcs.mav.rc_channels_override_encode(1, 1, 0, *([65535] * 17)))  # release 1, keep the rest
    gcs.run(0.1)
    assert v.servo_us[0] == 0 and v.servo_us[7] == 1300
    gcs.run(3.0)  # RC_OVERRIDE_TIME: no pulse any more, the ESCs stop
    assert v.servo_us[:8] == (0,) * 8
    assert np.all(v.plant.commands == 0.0)


def test_gcs_failsafe_disarms_five_seconds_after_the_last_heartbeat(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy, ArduSubSettings(failsafe=NO_PILOT_FS))
    gcs.command(ARM, 1)
    gcs.run(2.0)
    last_heartbeat = max(t for t, m in gcs.received if m.get_type() == "HEARTBEAT") - 1.0
    gcs.heartbeat_period_s = None
    gcs.run(7.0)
    texts = [(t, m.text) for t, m in gcs.of_type("STATUSTEXT")]
    lost = [t for t, text in texts if text == "MYGCS: heartbeat lost"]
    disarmed = [t for t, text in texts if text == "Disarming motors"]
    assert len(lost) == 1 and len(disarmed) == 1
    gap = disarmed[0] - gcs.vehicle.failsafes._gcs_last_s  # noqa: SLF001
    assert 5.0 <= gap <= 5.3
    assert disarmed[0] > last_heartbeat
    assert not gcs.vehicle.armed
    assert gcs.last_heartbeat().system_status == mavlink.MAV_STATE_CRITICAL


def test_pilot_input_failsafe_neutral_then_disarm(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    gcs.command(ARM, 1)
    gcs.run(1.0, lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 200, 0, 0)))
    assert gcs.vehicle.servo_us[4] != 1500
    gcs.run(3.2)  # heartbeats go on, pilot input stops
    texts = [m.text for _, m in gcs.of_type("STATUSTEXT")]
    assert texts == ["Arming motors", "Lost manual control", "Disarming motors"]
    assert not gcs.vehicle.armed and gcs.vehicle.servo_us[4] == 1500


def test_timesync_is_answered_with_vehicle_time(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy)
    gcs.run(2.0)
    gcs.send(gcs.mav.timesync_encode(0, 123456789))
    replies = [m for _, m in gcs.of_type("TIMESYNC") if m.ts1 == 123456789]
    assert len(replies) == 1 and replies[0].tc1 == pytest.approx(2.0e9, rel=1e-3)


def test_standard_frame_with_six_thrusters(make_gcs, standard) -> None:
    gcs = make_gcs(standard, ArduSubSettings(frame_config=1, failsafe=NO_PILOT_FS))
    gcs.command(ARM, 1)
    gcs.run(3.0, lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 200, 0, 0)))
    assert gcs.vehicle.plant.eta[2] > 0.5
    assert all(p != 1500 for p in gcs.vehicle.servo_us[4:6])
    with pytest.raises(ValueError, match="FRAME_CONFIG 2 .* has 8 motors but vehicle 'bluerov2' has 6"):
        make_gcs(standard, ArduSubSettings(frame_config=2))


def test_signed_vehicle_takes_only_signed_frames(make_gcs, heavy) -> None:
    key = bytes(range(32))
    gcs = make_gcs(heavy, ArduSubSettings(failsafe=NO_PILOT_FS), signing_key=key, codec=WireCodec(255, 190, signing_key=key))
    unsigned = WireCodec(255, 190)
    v = gcs.vehicle
    assert not v.receive(unsigned.encode(unsigned.mav.command_long_encode(1, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0)))
    assert not v.armed and v.counters["rx_unsigned"] == 1
    gcs.command(ARM, 1)
    assert v.armed
    gcs.run(1.0)
    assert all(m._signed for _, m in gcs.received)  # noqa: SLF001  every frame it sends is signed


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.binary(max_size=300), max_size=8))
def test_random_datagrams_never_crash_the_vehicle(make_gcs, heavy, datagrams: list[bytes]) -> None:
    gcs = make_gcs(heavy)
    for data in datagrams:
        gcs.vehicle.receive(data)
    gcs.vehicle.step()
    assert not gcs.vehicle.armed


def test_explicit_wiring_and_motor_directions_are_used(make_gcs, heavy) -> None:
    # MOT_5_DIRECTION -1: ArduSub flips motor 5's pulse, and the plant's thruster 5 (set up for it)
    # still pushes down, only on the T200's weaker reverse side (a wrongly set MOT_5_DIRECTION
    # would push it up and roll the vehicle past 2 rad in these 2 s)
    s = ArduSubSettings(failsafe=NO_PILOT_FS, motor_directions=(1, 1, 1, 1, -1, 1, 1, 1))
    gcs = make_gcs(heavy, s)
    assert gcs.vehicle.motor_directions == (1, 1, 1, 1, -1, 1, 1, 1)
    gcs.command(ARM, 1)
    gcs.run(2.0, lambda: gcs.send(gcs.mav.manual_control_encode(1, 0, 0, 200, 0, 0)))
    assert gcs.vehicle.servo_us[4:8] == (1380, 1620, 1620, 1620)
    assert gcs.vehicle.plant.eta[2] > 0.3 and abs(gcs.vehicle.plant.eta[3]) < 0.3  # down, hardly rolled
    # servo 1 wired to the thruster in motor 2's place and servo 2 to motor 1's: ESCs swapped
    swapped = ArduSubSettings(failsafe=NO_PILOT_FS, wiring=(1, 0, 2, 3, 4, 5, 6, 7))
    gcs = make_gcs(heavy, swapped)
    gcs.command(ARM, 1)
    gcs.run(0.2, lambda: gcs.send(gcs.mav.manual_control_encode(1, 600, 0, 500, 0, 0)))
    servo = gcs.vehicle.servo_us
    commands = gcs.vehicle.plant.commands
    assert commands[1] == pytest.approx((servo[0] - 1500) / 400) and commands[0] == pytest.approx((servo[1] - 1500) / 400)
