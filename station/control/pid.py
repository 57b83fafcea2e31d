"""PID per axis, the baseline a user would pick instead (and what ArduSub's holds do).

Per axis, with e1 the body-frame position error (measured minus desired) and I its integral:

    F = F_ff - (kp e1 + ki I + kd lowpass(d))

- Without feed-forward (``feedforward = False``): F_ff = 0 and d = x2, the measured body
  velocity [u, v, w, r] (derivative on measurement: a setpoint step gives no kick).
- With feed-forward (``feedforward = True``, the shipped file): the same model feed-forward
  as the sliding-mode laws, F_ff = E (xdd_d - alpha(x2)) (reference acceleration, modelled
  drag and net buoyancy, eq 21's equivalent control), and d = e2, the velocity error against
  the shaped reference (no kick either: the reference is smooth).
- Derivative filtering: lowpass is a first-order filter of time constant ``d_filter_s``
  (s, 0 = none), discretised by backward Euler, y += (x - y) dt / (tau + dt); it starts on
  the first sample after a reset (bumpless).
- Anti-windup by conditional integration (clamping): the integral is not advanced on a step
  where the unclipped output is beyond ``output_limit`` and the error would push it further
  out. The integral term is also bounded, |ki I| <= integral_limit.
- Output limit: |F| <= output_limit (N, N m).

The output is the force F per axis; AxisOutput carries s = 0, k = 0 and u = F / E.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from station.control.errors import axis_errors
from station.control.model import NominalModel, alpha
from station.control.types import AxisOutput, AxisReference, AxisState


def _axis_array(values: object, name: str, *, positive: bool) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.shape != (4,):
        raise ValueError(f"{name}: expected 4 values (surge, sway, heave, yaw), got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0 if positive else array < 0.0):
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{name}: expected finite values {bound}, got {array.tolist()}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, slots=True)
class PidGains:
    """(4,) arrays over (surge, sway, heave, yaw).

    kp: N/m (N m/rad for yaw), ki: N/(m s), kd: N s/m, all >= 0.
    integral_limit: bound on the integral term |ki I| (N, N m), > 0.
    output_limit: bound on |F| (N, N m), > 0.
    d_filter_s: derivative low-pass time constant (s), >= 0 (0: no filter).
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    integral_limit: np.ndarray
    output_limit: np.ndarray
    d_filter_s: np.ndarray = field(default_factory=lambda: np.zeros(4))
    integral_bound: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("kp", "ki", "kd", "d_filter_s"):
            object.__setattr__(self, name, _axis_array(getattr(self, name), name, positive=False))
        for name in ("integral_limit", "output_limit"):
            object.__setattr__(self, name, _axis_array(getattr(self, name), name, positive=True))
        # bound on |I| itself (m s, rad s): integral_limit / ki, 0 where ki = 0 (no integral)
        integrating = self.ki > 0.0
        bound = np.where(integrating, self.integral_limit / np.where(integrating, self.ki, 1.0), 0.0)
        bound.flags.writeable = False
        object.__setattr__(self, "integral_bound", bound)


def pid_step(
    gains: PidGains,
    integral: np.ndarray,
    e1: np.ndarray,
    velocity: np.ndarray,
    dt_s: float,
    feedforward: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """One PID step over (..., 4). ``velocity`` is what the D term acts on (already filtered),
    ``feedforward`` the model force F_ff (N, N m). Returns (force, new integral); inputs are
    not modified."""
    bound = gains.integral_bound
    proportional_derivative = feedforward - (gains.kp * e1 + gains.kd * velocity)
    limit = gains.output_limit
    candidate = _clamp(integral + e1 * dt_s, bound)
    unclipped = proportional_derivative - gains.ki * candidate
    # conditional integration: freeze where saturated and integrating would push further out
    winding = (np.abs(unclipped) > limit) & (np.sign(unclipped) == -np.sign(e1))
    new_integral = np.where(winding, _clamp(integral, bound), candidate)
    force = _clamp(proportional_derivative - gains.ki * new_integral, limit)
    return force, new_integral


def _clamp(x: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """clip(x, -bound, bound), by np.minimum/np.maximum (cheaper than np.clip on small arrays)."""
    return np.minimum(np.maximum(x, -bound), bound)


class PidController:
    """Vectorised PID over the four axes (and any leading batch shape).

    The integral starts at zero on the first step, after :meth:`reset`, and whenever the
    batch shape of the errors changes (a different number of vehicles)."""

    def __init__(self, model: NominalModel, gains: PidGains, *, feedforward: bool = False) -> None:
        self.model = model
        self.gains = gains
        self.feedforward = feedforward
        self._integral: np.ndarray | None = None
        self._derivative: np.ndarray | None = None  # the filtered D input

    @property
    def integral(self) -> np.ndarray | None:
        """Integral of e1 (m s, rad s) per axis, None before the first step."""
        return self._integral

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        """One step of length dt_s (s, >= 0): the time since the previous step."""
        if not (math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"dt_s = {dt_s}: expected a finite time step >= 0 s")
        e1, e2, xdd_d = axis_errors(state, ref)
        velocity = np.asarray(state.velocity, dtype=float)
        integral = self._integral
        if integral is None or integral.shape != e1.shape:
            integral = np.zeros_like(e1)
            self._derivative = None
        if self.feedforward:
            ff: np.ndarray | float = self.model.inertia * (xdd_d - alpha(self.model, velocity))
            d_input = e2
        else:
            ff, d_input = 0.0, velocity
        previous = self._derivative
        if previous is None or not np.any(self.gains.d_filter_s > 0.0):
            filtered = np.array(d_input, dtype=float)
        else:
            filtered = previous + (d_input - previous) * (dt_s / (self.gains.d_filter_s + dt_s))
        filtered = np.where(np.isfinite(filtered), filtered, d_input)
        self._derivative = filtered
        force, self._integral = pid_step(self.gains, integral, e1, filtered, dt_s, ff)
        zeros = np.zeros_like(force)
        return AxisOutput(e1=e1, e2=e2, s=zeros, k=zeros, u=force / self.model.inertia, force=force)

    def reset(self) -> None:
        """Forget the integral and the derivative filter (on arming)."""
        self._integral = None
        self._derivative = None
