"""ArduSub's pilot scaling and mixer against hand-computed values and the recorded dive."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.ardusub.frame_plant import frame_plant_params
from sim.ardusub.mixer import (
    PilotAxes,
    factor_table,
    factor_wrench_signs,
    manual_control_to_rc,
    mix,
    norm_input,
    norm_input_dz,
    output_to_pwm,
)
from station.config.vehicle import load_vehicle
from station.paths import shipped


def test_factor_tables_are_the_ap_motors6dof_tables() -> None:
    heavy = factor_table(2)
    assert heavy.shape == (8, 6)
    # M1 (roll, pitch, yaw, throttle, forward, lateral) = 0, 0, +1, 0, -1, +1; M5 = +1, -1, 0, -1, 0, 0
    assert heavy[0].tolist() == [0, 0, 1, 0, -1, 1]
    assert heavy[4].tolist() == [1, -1, 0, -1, 0, 0]
    assert heavy[7].tolist() == [-1, 1, 0, -1, 0, 0]
    standard = factor_table(1)
    assert standard.shape == (6, 6)
    assert standard[5].tolist() == [-1, 0, 0, -1, 0, 0]
    with pytest.raises(ValueError, match="FRAME_CONFIG = 3"):
        factor_table(3)


def test_manual_control_scaling_at_default_gain() -> None:
    # joystick.cpp: rpyScale = 0.4 * gain, throttleScale = 0.8 * gain, base 1500 - 500 * throttleScale
    assert manual_control_to_rc(0, 0, 500, 0)[3] == 1500
    rc = manual_control_to_rc(1000, -1000, 0, 500, gain=0.5)
    assert rc[5] == 1700 and rc[6] == 1300 and rc[3] == 1300 and rc[4] == 1600
    assert rc[1] == rc[2] == 1500
    # the recorded dive: z=200 gave 1380 on RC3 -> 1620 on the verticals
    assert manual_control_to_rc(0, 0, 200, 0)[3] == 1380
    full = manual_control_to_rc(1000, 0, 1000, 0, gain=1.0)
    assert full[5] == 1900 and full[3] == 1900
    assert manual_control_to_rc(5000, 0, 500, 0, gain=1.0)[5] == 1900  # clamped


def test_norm_input_and_dead_zone() -> None:
    assert norm_input(1700) == pytest.approx(0.5)
    assert norm_input(1000) == -1.0
    assert norm_input_dz(1530, 40) == 0.0
    assert norm_input_dz(1600, 40) == pytest.approx(60 / 360)
    assert norm_input_dz(1100, 40) == pytest.approx(-1.0)


def test_mix_reproduces_the_recorded_servo_outputs() -> None:
    factors = factor_table(2)
    ones = np.ones(8)
    # forward x=600 at gain 0.5 -> forward 0.3 -> M1, M2 1380 and M3, M4 1620 (dive.tlog at 30 s)
    fwd = output_to_pwm(mix(factors, PilotAxes(forward=0.3), ones))
    assert fwd[:4].tolist() == [1380, 1380, 1620, 1620]
    assert fwd[4:].tolist() == [1500] * 4
    # descent z=200 -> throttle -0.3 -> verticals 1620 with MOT_n_DIRECTION = 1 (SITL)
    down = output_to_pwm(mix(factors, PilotAxes(throttle=-0.3), ones))
    assert down[4:].tolist() == [1620] * 4
    # lateral y=300 -> 0.15 -> 1560, 1440, 1560, 1440 (dive.tlog in STABILIZE)
    lat = output_to_pwm(mix(factors, PilotAxes(lateral=0.15), ones))
    assert lat[:4].tolist() == [1560, 1440, 1560, 1440]


def test_mix_scales_each_group_to_keep_its_direction() -> None:
    factors = factor_table(2)
    out = mix(factors, PilotAxes(forward=0.8, lateral=0.8, yaw=0.8), np.ones(8))
    # yfl of M1 = 0.8 - 0.8 + 0.8 = 0.8; of M2 = -0.8 -0.8 -0.8 = -2.4 -> group scaled by 1/2.4
    assert out[1] == pytest.approx(-1.0)
    assert out[0] == pytest.approx(0.8 / 2.4)
    assert np.all(np.abs(out) <= 1.0)
    reversed_out = mix(factors, PilotAxes(forward=0.3), -np.ones(8))
    assert reversed_out[0] == pytest.approx(0.3)


def test_the_plant_pushes_as_the_frame_table_says_whatever_the_file_says() -> None:
    heavy = load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()
    flipped = load_vehicle(shipped("vehicles", "bluerov2_heavy_ardusub")).to_params()
    plant = frame_plant_params(heavy, 2)
    expected = factor_wrench_signs(factor_table(2))
    b = plant.allocation_array()
    for motor in range(8):
        assert not plant.thrusters[motor].reversed
        named = expected[motor] != 0  # every force and moment the factors name has their sign
        assert np.all(np.sign(b[:, motor][named]) == expected[motor][named])
        assert plant.thrusters[motor].position_m == heavy.thrusters[motor].position_m
    # the file's reversed flags never reach the plant
    assert frame_plant_params(flipped, 2).allocation_matrix == plant.allocation_matrix
    # MOT_n_DIRECTION -1 turns that motor's thruster round
    turned = frame_plant_params(heavy, 2, (-1, 1, 1, 1, 1, 1, 1, 1)).allocation_array()
    assert turned[:, 0] == pytest.approx(-b[:, 0]) and turned[:, 1:] == pytest.approx(b[:, 1:])


def test_a_file_whose_thrusters_are_not_in_motor_order_is_refused() -> None:
    heavy = load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()
    t = list(heavy.thrusters)
    swapped = dataclasses.replace(heavy, thrusters=(t[3], *t[1:3], t[0], *t[4:]))  # FR and RL horizontals
    with pytest.raises(ValueError, match=r"thruster 1 \(T4\) .* does not sit where VECTORED_6DOF motor 1 does"):
        frame_plant_params(swapped, 2)
    with pytest.raises(ValueError, match="FRAME_CONFIG 1 .* has 6 motors but vehicle 'bluerov2_heavy' has 8"):
        frame_plant_params(heavy, 1)
