"""RK4 against analytic solutions, its order of accuracy, and the step splitter."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.integrate import rk4_step, rk4_step_floats, substeps


def integrate(dt: float, t_end: float, y0: np.ndarray, f) -> np.ndarray:  # type: ignore[no-untyped-def]
    y, t = y0, 0.0
    for _ in range(round(t_end / dt)):
        y = rk4_step(f, t, y, dt)
        t += dt
    return y


def oscillator(_t: float, y: np.ndarray) -> np.ndarray:
    """x'' = -omega^2 x with omega = 2 rad/s, as a first-order system."""
    return np.array([y[1], -4.0 * y[0]])


def test_exponential_decay_matches_exp() -> None:
    y = integrate(0.1, 1.0, np.array([1.0]), lambda _t, y: -y)
    assert y[0] == pytest.approx(math.exp(-1.0), abs=1e-6)
    assert y[0] != pytest.approx(math.exp(-1.0), abs=1e-9)  # it is an approximation, not exact


def test_oscillator_matches_cos_and_sin() -> None:
    y = integrate(0.01, 3.0, np.array([1.0, 0.0]), oscillator)
    np.testing.assert_allclose(y, [math.cos(6.0), -2.0 * math.sin(6.0)], atol=1e-8)


def test_time_dependent_rhs_uses_stage_times() -> None:
    y = integrate(0.05, 2.0, np.array([0.0]), lambda t, _y: np.array([math.cos(t)]))
    assert y[0] == pytest.approx(math.sin(2.0), abs=1e-8)


def test_fourth_order_convergence() -> None:
    exact = np.array([math.cos(6.0), -2.0 * math.sin(6.0)])
    errors = [
        np.abs(integrate(dt, 3.0, np.array([1.0, 0.0]), oscillator) - exact).max() for dt in (0.1, 0.05)
    ]
    assert 12.0 < errors[0] / errors[1] < 20.0  # 2^4 = 16


def test_float_version_equals_array_version() -> None:
    y_arr, y_flt = np.array([1.0, 0.0]), [1.0, 0.0]
    for k in range(100):
        y_arr = rk4_step(oscillator, 0.01 * k, y_arr, 0.01)
        y_flt = rk4_step_floats(lambda t, y: [y[1], -4.0 * y[0]], 0.01 * k, y_flt, 0.01)
    np.testing.assert_allclose(y_flt, y_arr, rtol=0, atol=1e-14)


def test_batch_dimension_steps_independent_systems() -> None:
    y0 = np.array([[1.0, 0.0], [0.0, 2.0], [0.5, -1.0]])
    batch = integrate(0.01, 1.0, y0, lambda _t, y: np.stack((y[:, 1], -4.0 * y[:, 0]), axis=-1))
    for i in range(3):
        np.testing.assert_allclose(batch[i], integrate(0.01, 1.0, y0[i], oscillator), atol=1e-15)


@pytest.mark.parametrize(
    ("dt", "max_step", "count"),
    [(0.02, 0.005, 4), (0.02, 0.02, 1), (0.021, 0.005, 5), (0.001, 0.005, 1), (0.1, 0.01, 10), (0.3, 0.1, 3)],
)
def test_substeps_split_into_fewest_equal_steps(dt: float, max_step: float, count: int) -> None:
    n, h = substeps(dt, max_step)
    assert n == count
    assert h * n == pytest.approx(dt)
    assert h <= max_step * (1 + 1e-9)


@pytest.mark.parametrize("dt", [0.0, -0.01, math.nan, math.inf])
def test_substeps_reject_bad_dt(dt: float) -> None:
    with pytest.raises(ValueError, match="dt_s"):
        substeps(dt, 0.005)
