"""Fixed-step classical Runge-Kutta (RK4), for arrays and for plain float sequences.

The array form works on any shape (a leading batch dimension included); the float form is
the same scheme on Python lists for the single-vehicle fast path, where numpy's per-call
overhead would dominate a 12-element state.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

ArrayRhs = Callable[[float, np.ndarray], np.ndarray]
FloatRhs = Callable[[float, Sequence[float]], Sequence[float]]


def rk4_step(f: ArrayRhs, t: float, y: np.ndarray, dt: float) -> np.ndarray:
    """One RK4 step of dy/dt = f(t, y) from ``t`` to ``t + dt``; returns the new state."""
    h2 = 0.5 * dt
    k1 = f(t, y)
    k2 = f(t + h2, y + h2 * k1)
    k3 = f(t + h2, y + h2 * k2)
    k4 = f(t + dt, y + dt * k3)
    return y + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


def rk4_step_stacked(rhs: Callable[[np.ndarray, np.ndarray, np.ndarray | None], np.ndarray], y: np.ndarray,
                     tau: np.ndarray, current: np.ndarray | None, dt: float) -> np.ndarray:
    """:func:`rk4_step` for a right-hand side ``rhs(y, tau, current)`` that returns a fresh
    array, with the stage states and the sum built in place: the same operations on every
    element, in the same order, so the same bits; a new array."""
    h2 = 0.5 * dt
    k1 = rhs(y, tau, current)
    stage = np.multiply(k1, h2)
    stage += y
    k2 = rhs(stage, tau, current)
    np.multiply(k2, h2, out=stage)
    stage += y
    k3 = rhs(stage, tau, current)
    np.multiply(k3, dt, out=stage)
    stage += y
    k4 = rhs(stage, tau, current)
    k2 += k3  # k1 + 2 (k2 + k3) + k4
    k2 *= 2.0
    k1 += k2
    k1 += k4
    k1 *= dt / 6.0
    k1 += y
    return k1


def rk4_step_floats(f: FloatRhs, t: float, y: Sequence[float], dt: float) -> list[float]:
    """The same RK4 step on a flat sequence of floats, returning a new list."""
    h2 = 0.5 * dt
    k1 = f(t, y)
    k2 = f(t + h2, [a + h2 * b for a, b in zip(y, k1)])
    k3 = f(t + h2, [a + h2 * b for a, b in zip(y, k2)])
    k4 = f(t + dt, [a + dt * b for a, b in zip(y, k3)])
    h6 = dt / 6.0
    return [a + h6 * (b1 + 2.0 * (b2 + b3) + b4) for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]


def substeps(dt_s: float, max_step_s: float) -> tuple[int, float]:
    """Split ``dt_s`` into the fewest equal steps no longer than ``max_step_s``.

    Returns (count, step length). A ``dt_s`` that is a whole multiple of ``max_step_s`` up
    to rounding is split exactly (0.02 / 0.005 gives 4 steps of 0.005 s, not 5).
    """
    if not (dt_s > 0.0 and math.isfinite(dt_s)):
        raise ValueError(f"dt_s = {dt_s!r}: expected a finite time step > 0 s")
    if not (max_step_s > 0.0 and math.isfinite(max_step_s)):
        raise ValueError(f"max_step_s = {max_step_s!r}: expected a finite step > 0 s")
    count = max(1, math.ceil(dt_s / max_step_s - 1e-9))
    return count, dt_s / count
