"""Thrusters: static T200 curve with its deadband, saturation, reversed flag, first-order
lag of the command, and the wrench tau = B f."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim.thrusters import ThrusterBank, curve_thrust, lag_response
from sim.vehicle import SimVehicle
from vehicle.params import VehicleParams

KGF = 9.80665


def pwm(us: float) -> float:
    return (us - 1500.0) / 400.0


@pytest.mark.parametrize(
    ("us", "kgf"),
    [
        (1100, -4.07),
        (1300, -1.44),
        (1468, -0.04),
        (1472, 0.0),
        (1500, 0.0),
        (1528, 0.0),
        (1532, 0.04),
        (1700, 1.82),
        (1900, 5.25),
    ],
)
def test_curve_reproduces_the_16v_table(heavy: VehicleParams, us: float, kgf: float) -> None:
    assert float(curve_thrust(pwm(us), heavy.thrust_curve)) == pytest.approx(kgf * KGF, abs=1e-3)


def test_deadband_is_zero_and_edges_interpolate(heavy: VehicleParams) -> None:
    curve = heavy.thrust_curve
    band = np.linspace(pwm(1472), pwm(1528), 15)
    np.testing.assert_array_equal(curve_thrust(band, curve), 0.0)
    assert float(curve_thrust(pwm(1530), curve)) == pytest.approx(0.02 * KGF, abs=1e-4)  # half-way to 1532
    assert float(curve_thrust(pwm(1536), curve)) == pytest.approx(0.06 * KGF, abs=1e-4)


def test_saturates_at_the_table_ends(heavy: VehicleParams) -> None:
    curve = heavy.thrust_curve
    np.testing.assert_allclose(
        curve_thrust([-3.0, -1.0, 1.0, 3.0], curve), [-39.9131, -39.9131, 51.4849, 51.4849]
    )
    bank = ThrusterBank(heavy.thrusters, curve, heavy.allocation_array())
    bank.set_commands([2.0, -5.0, 0.5, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(bank.commands[:3], [1.0, -1.0, 0.5])


def test_lag_reaches_63_percent_at_one_time_constant(heavy: VehicleParams) -> None:
    tau_s = heavy.thrusters[0].time_constant_s
    v = SimVehicle(heavy, initial_eta=[0, 0, 2, 0, 0, 0])
    v.set_commands([0.8] * 8)
    for _ in range(15):
        v.step(tau_s / 15)
    np.testing.assert_allclose(v.lagged_commands / 0.8, 1 - math.exp(-1), rtol=1e-9)
    for _ in range(4):
        v.step(tau_s)
    np.testing.assert_allclose(v.lagged_commands / 0.8, 1 - math.exp(-5), rtol=1e-9)


def test_lag_is_exact_whatever_the_step_split(heavy: VehicleParams) -> None:
    a = ThrusterBank(heavy.thrusters, heavy.thrust_curve, heavy.allocation_array())
    b = ThrusterBank(heavy.thrusters, heavy.thrust_curve, heavy.allocation_array())
    for bank in (a, b):
        bank.set_commands(np.linspace(-1, 1, 8))
    a.advance(0.2, 1)
    b.advance(0.01, 20)
    np.testing.assert_allclose(a.lagged_command, b.lagged_command, rtol=1e-12)
    np.testing.assert_allclose(a.lagged_command, lag_response(0.0, np.linspace(-1, 1, 8), 0.2, 0.15))


def test_settled_thrust_follows_the_curve_and_reversed_flag(heavy: VehicleParams) -> None:
    thrusters = list(heavy.thrusters)
    thrusters[2] = dataclasses.replace(thrusters[2], reversed=True)
    params = dataclasses.replace(heavy, thrusters=tuple(thrusters))
    v = SimVehicle(params, initial_eta=[0, 0, 2, 0, 0, 0])
    v.set_commands([0.5, -0.5, 0.5, 0, 0, 0, 0, 0])
    v.step(3.0)
    f = v.thrust_n
    expected = curve_thrust(np.array([0.5, -0.5, -0.5]), heavy.thrust_curve)
    np.testing.assert_allclose(f[:3], expected, rtol=1e-6)
    assert f[2] < 0  # reversed: a positive command pushes backwards along its direction
    np.testing.assert_array_equal(f[3:], 0.0)


def test_wrench_is_allocation_times_thrust_at_mid_step(heavy: VehicleParams) -> None:
    bank = ThrusterBank(heavy.thrusters, heavy.thrust_curve, heavy.allocation_array())
    cmd = np.array([0.9, 0.6, -0.7, 0.3, 0.5, -0.5, 0.2, -0.9])
    bank.set_commands(cmd)
    wrench = bank.advance(0.01, 3)
    mid = lag_response(0.0, cmd, np.array([0.005, 0.015, 0.025])[:, None], 0.15)
    np.testing.assert_allclose(
        wrench, curve_thrust(mid, heavy.thrust_curve) @ heavy.allocation_array().T, rtol=1e-12
    )


def test_batch_bank_keeps_per_vehicle_time_constants(heavy: VehicleParams) -> None:
    tc = np.array([[0.1] * 8, [0.3] * 8])
    bank = ThrusterBank(
        heavy.thrusters, heavy.thrust_curve, heavy.allocation_array(), batch=2, time_constants_s=tc
    )
    bank.set_commands(np.full((2, 8), 0.5))
    bank.advance(0.1, 1)
    np.testing.assert_allclose(
        bank.lagged_command[:, 0], [0.5 * (1 - math.exp(-1)), 0.5 * (1 - math.exp(-1 / 3))]
    )


@pytest.mark.parametrize("bad", [[0.1] * 7, [math.nan] + [0.0] * 7])
def test_bad_commands_are_refused(heavy: VehicleParams, bad: list[float]) -> None:
    v = SimVehicle(heavy)
    with pytest.raises(ValueError, match="commands"):
        v.set_commands(bad)


def test_one_vehicle_command_tuple_sets_the_same_state_as_an_array(heavy: VehicleParams) -> None:
    """set_commands with a driver's tuple (the float path) leaves the bank in the very state
    the array path does, bit for bit: clipping at and beyond +-1, negative zero, ints."""
    n = heavy.n_thrusters
    values = [(-1.5, -1.0, -0.0, 0.0, 0.3, 1.0, 1.7, 1e-300), (0, 1, -1, 2, -2, 0, 0, 0)]
    for command in values:
        command = tuple(command[:n]) + (0.0,) * max(0, n - len(command))
        banks = [ThrusterBank(heavy.thrusters, heavy.thrust_curve, heavy.allocation_array()) for _ in range(2)]
        banks[0].set_commands(command)
        banks[1].set_commands(np.array(command, dtype=float))
        for a, b in ((banks[0]._commands, banks[1]._commands), (banks[0]._target, banks[1]._target)):
            assert a.dtype == b.dtype and a.shape == b.shape
            assert a.tobytes() == b.tobytes()
        wrench = [bank.advance(0.005, 2).tobytes() for bank in banks]
        assert wrench[0] == wrench[1]


@pytest.mark.parametrize("bad", [(math.nan,), (math.inf,)])
def test_one_vehicle_command_tuple_refuses_what_the_array_path_refuses(heavy: VehicleParams, bad: tuple[float]) -> None:
    bank = ThrusterBank(heavy.thrusters, heavy.thrust_curve, heavy.allocation_array())
    n = heavy.n_thrusters
    with pytest.raises(ValueError, match="NaN or infinity"):
        bank.set_commands(bad + (0.0,) * (n - 1))
    with pytest.raises(ValueError, match="shape"):
        bank.set_commands((0.0,) * (n + 1))
