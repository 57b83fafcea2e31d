"""Water current: constant part, seeded Gauss-Markov slow part, and its effect on the vehicle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.environment import Current, gauss_markov_step
from sim.vehicle import SimVehicle
from vehicle.params import CurrentParams, VehicleParams


def test_gauss_markov_statistics() -> None:
    rng = np.random.default_rng(0)
    sd, tc, dt = 0.05, 2.0, 0.5
    x = np.zeros(4000)
    state = np.array([0.0])
    for i in range(len(x)):
        state = gauss_markov_step(state, dt, sd, tc, rng.standard_normal(1))
        x[i] = state[0]
    x = x[100:]
    assert x.std() == pytest.approx(sd, rel=0.1)
    lag = round(tc / dt)
    corr = np.corrcoef(x[:-lag], x[lag:])[0, 1]
    assert corr == pytest.approx(math.exp(-1), abs=0.06)


def test_constant_current_does_not_change() -> None:
    c = Current(CurrentParams(velocity_ned_m_s=(0.2, -0.1, 0.0)), np.random.default_rng(0))
    assert c.is_still is False
    c.advance(10.0)
    np.testing.assert_array_equal(c.velocity_ned_m_s, [0.2, -0.1, 0.0])
    assert Current(CurrentParams(), np.random.default_rng(0)).is_still


def test_random_part_is_horizontal_seeded_and_moves() -> None:
    params = CurrentParams(velocity_ned_m_s=(0.1, 0.0, 0.02), random_sd_m_s=0.05, random_time_constant_s=10.0)

    def trace(seed: int) -> np.ndarray:
        c = Current(params, np.random.default_rng(seed))
        out = []
        for _ in range(50):
            c.advance(0.5)
            out.append(c.velocity_ned_m_s)
        return np.array(out)

    a = trace(1)
    np.testing.assert_array_equal(a, trace(1))
    assert not np.allclose(a, trace(2))
    np.testing.assert_array_equal(a[:, 2], 0.02)
    assert np.ptp(a[:, 0]) > 0.005


def test_bad_current_is_refused() -> None:
    with pytest.raises(ValueError, match="random_sd_m_s"):
        Current(CurrentParams(random_sd_m_s=-1.0), np.random.default_rng(0))
    with pytest.raises(ValueError, match="random_time_constant_s"):
        Current(CurrentParams(random_sd_m_s=0.1, random_time_constant_s=0.0), np.random.default_rng(0))


@pytest.mark.parametrize(("model", "heading"), [("4dof", 0.0), ("4dof", math.pi / 2), ("6dof", math.pi / 2)])
def test_unpowered_vehicle_drifts_with_the_current(
    heavy_neutral: VehicleParams, model: str, heading: float
) -> None:
    """Damping acts on the velocity relative to the water: left alone, the vehicle ends up
    moving with the current, whatever its heading."""
    v = SimVehicle(
        heavy_neutral,
        model=model,
        physics_dt_s=0.02,
        current=CurrentParams(velocity_ned_m_s=(0.3, 0.0, 0.0)),
        initial_eta=[0, 0, 2.0, 0, 0, heading],
    )
    for _ in range(600):
        v.step(0.1)
    body = np.array([math.cos(heading) * 0.3, -math.sin(heading) * 0.3, 0.0])
    # set B has no linear sway damping: the last millimetres per second go as 1 / t
    np.testing.assert_allclose(v.nu[:3], body, atol=3e-3)
    assert v.eta[0] > 5.0  # carried north
