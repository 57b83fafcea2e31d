"""Sliding mode control (paper section 3) and its fuzzy-adapted form (section 4).

Per axis i, with e1, e2 the body-frame errors of :func:`station.control.errors.axis_errors`:

    s = C e1 + e2                                          (eq 19)
    ds/dt = -eps sw(s) - k s                               (eq 20, sw = sgn | sat | tanh)
    u = -(alpha - xdd_d) - eps sw(s) - k s - C e2          (eq 21)
    F = E u                                                (eq 13)

SMC uses a fixed k; FSMC sets k = k_min + (k_max - k_min) adapt_gain(e1 slope_e, e2 slope_de)
per axis. An optional per-axis force limit clips F to +-force_limit (N, N m), so a huge error
(a new far waypoint, a bad estimate) does not ask the thrusters for kilonewtons; u is then
reported as the clipped F / E. Axes without a limit carry +inf.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from station.control.errors import axis_errors
from station.control.fuzzy import adapt_saturated_gain, normalise
from station.control.model import NominalModel, alpha
from station.control.switching import AxisSwitching
from station.control.types import AxisOutput, AxisReference, AxisState


def _axis_array(values: object, name: str, *, positive: bool = False, allow_inf: bool = False) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.shape != (4,):
        raise ValueError(f"{name}: expected 4 values (surge, sway, heave, yaw), got shape {array.shape}")
    if np.any(np.isnan(array)) or (not allow_inf and not np.all(np.isfinite(array))):
        raise ValueError(f"{name}: expected finite numbers, got {array.tolist()}")
    if positive and np.any(array <= 0.0):
        raise ValueError(f"{name}: expected every value > 0, got {array.tolist()}")
    if not positive and np.any(array < 0.0):
        raise ValueError(f"{name}: expected every value >= 0, got {array.tolist()}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, slots=True)
class SlidingGains:
    """Surface and reaching-law gains shared by SMC and FSMC, (4,) arrays over the axes.

    c: surface slope C (1/s), > 0. eps: constant reaching rate (m/s^2, rad/s^2), >= 0.
    switching: sw(s) per axis. force_limit: |F| bound (N, N m), +inf for none.
    """

    c: np.ndarray
    eps: np.ndarray
    switching: AxisSwitching
    force_limit: np.ndarray = field(default_factory=lambda: np.full(4, np.inf))
    force_floor: np.ndarray = field(init=False, repr=False, compare=False)  # -force_limit

    def __post_init__(self) -> None:
        object.__setattr__(self, "c", _axis_array(self.c, "c", positive=True))
        object.__setattr__(self, "eps", _axis_array(self.eps, "eps"))
        limit = _axis_array(self.force_limit, "force_limit", positive=True, allow_inf=True)
        object.__setattr__(self, "force_limit", limit)
        floor = -limit
        floor.flags.writeable = False
        object.__setattr__(self, "force_floor", floor)


@dataclass(frozen=True, slots=True)
class FixedGain:
    """Conventional SMC: the reaching-law gain k (1/s), > 0 per axis."""

    k: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "k", _axis_array(self.k, "k", positive=True))


@dataclass(frozen=True, slots=True)
class FuzzyGain:
    """FSMC: k = k_min + (k_max - k_min) k_norm, k_norm from the fuzzy adapter.

    k_min, k_max: 1/s, 0 < k_min <= k_max. slope_e: 1/m (1/rad for yaw), slope_de: s/m
    (s/rad): the normalisation slopes of e1 and e2 before the adapter's saturation.
    """

    k_min: np.ndarray
    k_max: np.ndarray
    slope_e: np.ndarray
    slope_de: np.ndarray

    def __post_init__(self) -> None:
        for name in ("k_min", "k_max", "slope_e", "slope_de"):
            object.__setattr__(self, name, _axis_array(getattr(self, name), name, positive=True))
        if np.any(self.k_min > self.k_max):
            raise ValueError(f"k_min: expected k_min <= k_max per axis, got {self.k_min} > {self.k_max}")

    def gain(self, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
        """Reaching-law gain k (..., 4) for the current errors (paper section 4)."""
        k_norm = adapt_saturated_gain(normalise(e1, self.slope_e), normalise(e2, self.slope_de))
        return self.k_min + (self.k_max - self.k_min) * k_norm


def sliding_mode_step(
    model: NominalModel,
    gains: SlidingGains,
    k: np.ndarray,
    e1: np.ndarray,
    e2: np.ndarray,
    xdd_d_body: np.ndarray,
    velocity: np.ndarray,
) -> AxisOutput:
    """One evaluation of the law (eqs 19-21, 13), vectorised over (..., 4).

    velocity is the measured body velocity [u, v, w, r] that alpha is evaluated at; k is
    the reaching-law gain per axis (fixed or fuzzy).
    """
    s = gains.c * e1 + e2  # eq 19
    reaching = -gains.eps * gains.switching(s) - k * s  # eq 20
    u = (xdd_d_body - alpha(model, velocity)) + reaching - gains.c * e2  # eq 21
    force = np.minimum(np.maximum(model.inertia * u, gains.force_floor), gains.force_limit)  # eq 13, clipped
    if np.shape(k) != s.shape:
        k = np.broadcast_to(k, s.shape)
    return AxisOutput(e1=e1, e2=e2, s=s, k=k, u=force / model.inertia, force=force)


class SlidingModeController:
    """Conventional SMC with a fixed reaching-law gain (the paper's comparison)."""

    def __init__(self, model: NominalModel, gains: SlidingGains, gain: FixedGain) -> None:
        self.model = model
        self.gains = gains
        self.gain = gain

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        """One step; the law is memoryless, so dt_s (s) does not enter it."""
        e1, e2, xdd_d = axis_errors(state, ref)
        return sliding_mode_step(self.model, self.gains, self.gain.k, e1, e2, xdd_d, state.velocity)

    def reset(self) -> None:
        """Nothing to forget: the sliding-mode law keeps no state between steps."""


class FuzzySlidingModeController:
    """FSMC: the sliding-mode law with the reaching gain k set per step by the fuzzy adapter."""

    def __init__(self, model: NominalModel, gains: SlidingGains, gain: FuzzyGain) -> None:
        self.model = model
        self.gains = gains
        self.gain = gain

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        """One step; the law and the adapter are memoryless, so dt_s (s) does not enter it."""
        e1, e2, xdd_d = axis_errors(state, ref)
        k = self.gain.gain(e1, e2)
        return sliding_mode_step(self.model, self.gains, k, e1, e2, xdd_d, state.velocity)

    def reset(self) -> None:
        """Nothing to forget: the law and the fuzzy adapter keep no state between steps."""
