"""Inverse T200 curve (16 V, vehicle-data.md section 3) and the PWM map."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.thruster_map import ThrusterMap
from vehicle.params import ThrustCurve

KGF = 9.80665
# Blue Robotics T200 public data, 16 V: PWM (us) -> bollard thrust (kgf)
T200_16V = [
    (1100, -4.07), (1140, -3.66), (1180, -2.99), (1220, -2.45), (1260, -1.94), (1300, -1.44),
    (1340, -1.02), (1380, -0.65), (1420, -0.32), (1460, -0.07), (1468, -0.04), (1472, 0.0),
    (1528, 0.0), (1532, 0.04), (1540, 0.08), (1580, 0.40), (1620, 0.82), (1660, 1.28),
    (1700, 1.82), (1740, 2.43), (1780, 3.11), (1820, 3.82), (1860, 4.65), (1900, 5.25),
]  # fmt: skip
COMMAND = np.array([(pwm - 1500) / 400 for pwm, _ in T200_16V])
THRUST = np.array([kgf * KGF for _, kgf in T200_16V])
CURVE = ThrustCurve(tuple(COMMAND), tuple(THRUST))


def test_table_points_invert_to_their_commands() -> None:
    tmap = ThrusterMap(CURVE, [False])
    # 1.82 kgf at 1700 us, -1.44 kgf at 1300 us, halfway between 1700 and 1740 us
    thrust = np.array([[1.82 * KGF], [-1.44 * KGF], [(1.82 + 2.43) / 2 * KGF]])
    assert tmap.normalised(thrust)[:, 0] == pytest.approx([0.5, -0.5, 0.55])


def test_zero_is_neutral_and_tiny_thrust_lands_on_the_deadband_edge() -> None:
    tmap = ThrusterMap(CURVE, [False, True])
    assert tmap.normalised(np.zeros(2)).tolist() == [0.0, 0.0]
    assert tmap.normalised(np.array([1e-9, 1e-9])) == pytest.approx([0.07, -0.07], abs=1e-9)
    assert tmap.normalised(np.array([-1e-9, -1e-9])) == pytest.approx([-0.07, 0.07], abs=1e-9)
    assert tmap.deadband == pytest.approx((-0.07, 0.07))


def test_beyond_the_curve_is_full_command() -> None:
    tmap = ThrusterMap(CURVE, [False, False])
    assert tmap.normalised(np.array([500.0, -500.0])).tolist() == [1.0, -1.0]


def test_reversed_flips_the_command_sign() -> None:
    tmap = ThrusterMap(CURVE, [False, True])
    assert tmap.normalised(np.array([1.82 * KGF, 1.82 * KGF])) == pytest.approx([0.5, -0.5])


def test_thrust_limits_along_the_direction() -> None:
    lo, hi = ThrusterMap(CURVE, [False, True, False]).thrust_limits()
    assert lo == pytest.approx([-4.07 * KGF] * 3)  # -39.91 N
    assert hi == pytest.approx([5.25 * KGF] * 3)  # 51.48 N


def test_pwm_hand_values() -> None:
    pwm = ThrusterMap.pwm_us(np.array([0.0, 0.5, -0.5, 1.0, -1.0, 1.2, -3.0, 0.00124, 0.07]))
    assert pwm.tolist() == [1500, 1700, 1300, 1900, 1100, 1900, 1100, 1500, 1528]
    assert pwm.dtype.kind == "i"


outside_deadband = st.one_of(st.floats(-1.0, -0.0701), st.floats(0.0701, 1.0))


@settings(max_examples=200, deadline=None)
@given(outside_deadband)
def test_round_trip_outside_the_deadband(command: float) -> None:
    thrust = float(np.interp(command, COMMAND, THRUST))  # the forward curve
    back = ThrusterMap(CURVE, [False]).normalised(np.array([thrust]))[0]
    assert back == pytest.approx(command, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.floats(-200.0, 200.0))
def test_forward_of_inverse_reproduces_reachable_thrust(thrust: float) -> None:
    command = ThrusterMap(CURVE, [False]).normalised(np.array([thrust]))[0]
    assert -1.0 <= command <= 1.0
    reachable = min(max(thrust, THRUST[0]), THRUST[-1])
    assert float(np.interp(command, COMMAND, THRUST)) == pytest.approx(reachable, abs=1e-9)


def test_batch_shape() -> None:
    tmap = ThrusterMap(CURVE, [False] * 8)
    out = tmap.normalised(np.linspace(-60, 60, 80).reshape(10, 8))
    assert out.shape == (10, 8)
    with pytest.raises(ValueError, match="thrust_n"):
        tmap.normalised(np.zeros(7))


def test_bad_curves_are_refused() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        ThrusterMap(ThrustCurve((0.0, 0.0, 1.0), (-1.0, 0.0, 1.0)), [False])
    with pytest.raises(ValueError, match="non-decreasing"):
        ThrusterMap(ThrustCurve((-1.0, 0.0, 1.0), (1.0, 0.0, 2.0)), [False])
    with pytest.raises(ValueError, match="reverse"):
        ThrusterMap(ThrustCurve((-1.0, 1.0), (0.0, 2.0)), [False])


def test_a_curve_without_deadband() -> None:
    tmap = ThrusterMap(ThrustCurve((-1.0, 1.0), (-30.0, 50.0)), [False])
    # linear, zero crossing at c = -0.25, 40 N per unit command: 10 N at c = 0, 30 N at 0.5
    assert tmap.normalised(np.array([10.0])) == pytest.approx([0.0], abs=1e-12)
    assert tmap.normalised(np.array([30.0])) == pytest.approx([0.5])
    assert tmap.deadband == pytest.approx((-0.25, -0.25))
    assert tmap.normalised(np.array([0.0])).tolist() == [0.0]


# -- dead-band hysteresis -------------------------------------------------------------------


def _flips(commands: np.ndarray) -> int:
    signs = np.sign(commands[commands != 0.0])
    return int(np.sum(signs[1:] * signs[:-1] < 0))


def test_without_hysteresis_a_dithering_demand_flips_every_sample() -> None:
    tmap = ThrusterMap(CURVE, [False])
    dither = 0.3 * np.where(np.arange(50) % 2 == 0, 1.0, -1.0)
    commands = np.array([tmap.normalised(np.array([f]))[0] for f in dither])
    assert _flips(commands) == 49
    # each a jump of more than the 56 us dead band (1472 <-> 1528 us and beyond)
    assert np.all((np.abs(commands) * 400 >= 28) & (np.abs(commands) * 400 <= 32))


def test_hysteresis_holds_the_branch_inside_the_band_and_crosses_beyond_it() -> None:
    tmap = ThrusterMap(CURVE, [False], hysteresis_n=1.5)
    rng = np.random.default_rng(0)
    dither = 0.8 * rng.standard_normal(500).clip(-1.8, 1.8)  # within +-1.5 N almost always
    demand = np.concatenate(([1.0], dither.clip(-1.4, 1.4), [-3.0], (-dither).clip(-1.4, 1.4)))
    commands = np.array([tmap.normalised(np.array([f]))[0] for f in demand])
    assert _flips(commands) == 1  # only at the -3 N demand
    first, second = commands[1:501], commands[502:]
    assert np.all(first > 0.0) and np.all(second < 0.0)
    # on its branch the map is the plain inverse; the other side of zero is the edge (no thrust)
    plain = ThrusterMap(CURVE, [False])
    on_branch = demand[1:501] > 0
    assert first[on_branch] == pytest.approx(plain.normalised(demand[1:501][on_branch, None])[:, 0])
    assert first[~on_branch] == pytest.approx(28 / 400)
    assert tmap.normalised(np.array([0.0]))[0] == 0.0  # exactly zero is neutral


def test_hysteresis_per_thruster_and_batch_row_with_reversed_thrusters_and_reset() -> None:
    tmap = ThrusterMap(CURVE, [False, True], hysteresis_n=1.0)
    first = tmap.normalised(np.array([[2.0, 2.0], [-2.0, -2.0]]))
    assert np.sign(first).tolist() == [[1.0, -1.0], [-1.0, 1.0]]
    held = tmap.normalised(np.array([[-0.5, -0.5], [0.5, 0.5]]))  # inside the band: branches kept
    assert np.sign(held).tolist() == [[1.0, -1.0], [-1.0, 1.0]]
    tmap.reset()
    fresh = tmap.normalised(np.array([[-0.5, -0.5], [0.5, 0.5]]))  # picked afresh by the sign
    assert np.sign(fresh).tolist() == [[-1.0, 1.0], [1.0, -1.0]]


def test_bad_hysteresis_is_refused() -> None:
    with pytest.raises(ValueError, match="hysteresis_n"):
        ThrusterMap(CURVE, [False], hysteresis_n=-1.0)


def test_commands_one_is_normalised_and_pwm_bit_for_bit() -> None:
    """ThrusterMap.commands_one (one vehicle, floats) against normalised() and pwm_us(): random
    thrusts, every knot of the inverse table, +-0, denormals, beyond the curve."""
    from station.config.vehicle import load_vehicle
    from station.runtime import thruster_chain

    for name in ("bluerov2_heavy", "bluerov2"):
        tmap, _ = thruster_chain(load_vehicle(name).to_params())
        knots = tmap.inverse_table[0]
        rng = np.random.default_rng(2)
        for k in range(3000):
            f = rng.normal(size=tmap.n_thrusters) * rng.choice([0.01, 1.0, 10.0, 40.0, 100.0])
            if k % 3 == 0:
                f = knots[rng.integers(len(knots), size=tmap.n_thrusters)].copy()
            if k % 11 == 0:
                f[:3] = (-0.0, 5e-324, -5e-324)
            normalised, pwm = tmap.commands_one(f.tolist())
            want = tmap.normalised(f)
            got = np.array(normalised)
            assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
            assert list(pwm) == tmap.pwm_us(want).tolist()


def test_commands_one_with_hysteresis_is_the_array_forms_with_their_branch_memory() -> None:
    """With dead-band hysteresis commands_one hands over to normalised() (the branches are
    state): a sequence through the dead band gives what normalised() and pwm_us() give on a
    twin map fed the same sequence."""
    from station.config.vehicle import load_vehicle
    from station.runtime import thruster_chain

    params = load_vehicle("bluerov2_heavy").to_params()
    one, _ = thruster_chain(params, hysteresis_n=0.5)
    twin, _ = thruster_chain(params, hysteresis_n=0.5)
    rng = np.random.default_rng(4)
    for k in range(400):
        f = rng.normal(size=one.n_thrusters) * (0.4 if k % 2 else 5.0)  # across the dead band and back
        normalised, pwm = one.commands_one(f.tolist())
        want = twin.normalised(f)
        assert np.array_equal(np.array(normalised), want)
        assert list(pwm) == twin.pwm_us(want).tolist()
