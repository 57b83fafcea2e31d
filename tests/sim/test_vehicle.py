"""SimVehicle's interface: commands, stepping, state properties, validation, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.vehicle import SimVehicle
from vehicle.params import CurrentParams, VehicleParams

CMD = [0.4, 0.3, -0.2, -0.5, 0.3, -0.3, -0.25, 0.35]


def test_initial_state_and_properties(heavy: VehicleParams) -> None:
    v = SimVehicle(heavy, initial_eta=[1.0, 2.0, 3.0, 0.0, 0.0, 7.0], initial_nu=[0.1, 0, 0, 0, 0, 0.2])
    assert v.time_s == 0.0
    assert v.n_thrusters == 8
    np.testing.assert_allclose(v.eta, [1.0, 2.0, 3.0, 0.0, 0.0, 7.0 - 2 * math.pi])  # yaw wrapped
    np.testing.assert_allclose(v.nu, [0.1, 0, 0, 0, 0, 0.2])
    np.testing.assert_array_equal(v.thrust_n, np.zeros(8))
    np.testing.assert_array_equal(v.current_ned_m_s, np.zeros(3))
    v.eta[0] = 99.0  # a copy, not the state
    assert v.eta[0] == 1.0


def test_commands_are_clipped_and_held(heavy: VehicleParams) -> None:
    v = SimVehicle(heavy, initial_eta=[0, 0, 2, 0, 0, 0])
    v.set_commands([2.0, -2.0, 0.5, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(v.commands, [1.0, -1.0, 0.5, 0, 0, 0, 0, 0])
    v.step(1.0)
    assert v.time_s == pytest.approx(1.0)
    assert v.thrust_n[0] > 40.0 and v.thrust_n[1] < -30.0


def test_one_long_step_equals_many_short_ones(heavy: VehicleParams) -> None:
    a = SimVehicle(heavy, seed=1, initial_eta=[0, 0, 1, 0, 0, 0])
    b = SimVehicle(heavy, seed=1, initial_eta=[0, 0, 1, 0, 0, 0])
    for v in (a, b):
        v.set_commands(CMD)
    a.step(0.1)
    for _ in range(20):
        b.step(0.005)
    np.testing.assert_allclose(a.eta, b.eta, atol=1e-12)
    np.testing.assert_allclose(a.nu, b.nu, atol=1e-12)
    samples_a, samples_b = a.poll_sensors(), b.poll_sensors()
    assert [type(s) for s in samples_a] == [type(s) for s in samples_b]
    for sa, sb in zip(samples_a, samples_b):
        fa = [x for f in sa.__slots__ for x in np.ravel(getattr(sa, f))]  # type: ignore[union-attr]
        fb = [x for f in sb.__slots__ for x in np.ravel(getattr(sb, f))]  # type: ignore[union-attr]
        np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-12)


def test_physics_step_size_converges(heavy: VehicleParams) -> None:
    """The default 5 ms step agrees with a 1 ms step to a fraction of a millimetre after 2 s
    of a hard manoeuvre (the vehicle rolls over a radian)."""
    runs = []
    for dt in (0.005, 0.001):
        v = SimVehicle(heavy, physics_dt_s=dt, initial_eta=[0, 0, 1, 0, 0, 0])
        v.set_commands(CMD)
        for _ in range(100):
            v.step(0.02)
        runs.append(np.concatenate((v.eta, v.nu)))
    assert abs(runs[0][3]) > 0.5
    np.testing.assert_allclose(runs[0], runs[1], atol=2e-4)


def test_same_seed_same_trajectory_with_random_current(heavy: VehicleParams) -> None:
    current = CurrentParams(velocity_ned_m_s=(0.1, 0.0, 0.0), random_sd_m_s=0.05, random_time_constant_s=5.0)

    def final(seed: int) -> np.ndarray:
        v = SimVehicle(heavy, seed=seed, current=current, initial_eta=[0, 0, 1, 0, 0, 0])
        v.set_commands(CMD)
        for _ in range(50):
            v.step(0.02)
        return np.concatenate((v.eta, v.nu, v.current_ned_m_s))

    np.testing.assert_array_equal(final(4), final(4))
    assert not np.allclose(final(4), final(5))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"model": "3dof"}, "model"),
        ({"physics_dt_s": 0.0}, "physics_dt_s"),
        ({"physics_dt_s": math.nan}, "physics_dt_s"),
        ({"initial_eta": [0, 0, math.nan, 0, 0, 0]}, "initial_eta"),
        ({"model": "4dof", "initial_eta": [0, 0, 0, 0.1, 0, 0]}, "4dof"),
    ],
)
def test_bad_arguments_are_refused(heavy: VehicleParams, kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SimVehicle(heavy, **kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize("dt", [0.0, -0.1, math.inf])
def test_bad_step_is_refused(heavy: VehicleParams, dt: float) -> None:
    with pytest.raises(ValueError, match="dt_s"):
        SimVehicle(heavy).step(dt)


def test_4dof_keeps_roll_and_pitch_at_zero(heavy: VehicleParams) -> None:
    v = SimVehicle(heavy, model="4dof", initial_eta=[0, 0, 1, 0, 0, 0])
    v.set_commands(CMD)  # a wrench with roll and pitch moments
    v.step(2.0)
    assert v.eta[3] == 0.0 and v.eta[4] == 0.0 and v.nu[3] == 0.0 and v.nu[4] == 0.0
    assert np.abs(v.nu[[0, 1, 2, 5]]).max() > 0.01
