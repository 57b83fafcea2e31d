"""Reference generation: operator setpoints and missions shaped into x_d, dx_d, ddx_d.

Each axis (north, east, depth, heading: earth frame) follows its target with a bounded
velocity and acceleration: the velocity the shaper asks for is the largest that can still
stop at the target, ``sign(d) * min(v_max, ~sqrt(2 a_max |d|), |d| / dt)``, reached at no
more than ``a_max``. Heading targets are approached the short way round (wrapped error); the shaped
heading is reported wrapped to (-pi, pi].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from drivers.positional import positional_maker
from station.config.mission import MissionConfig
from station.config.shaping import ShapingLimits
from station.control.types import AxisReference

AXIS_NAMES = ("north", "east", "depth", "heading")
# positional constructor (drivers.positional): one reference a tick
_make_reference = positional_maker(AxisReference)
__all__ = ["AXIS_NAMES", "MissionPlayer", "ReferenceShaper", "ShapingLimits", "reference_trajectory"]


def _wrap(angle: float) -> float:
    """Wrap to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


class ReferenceShaper:
    """Shapes step targets into smooth trajectories, one tick at a time (plain floats:
    four axes are cheaper in Python than in numpy)."""

    def __init__(self, start: Sequence[float], limits: ShapingLimits = ShapingLimits()) -> None:
        self.limits = limits
        self._x = [float(v) for v in start]  # heading kept unwrapped internally
        self._v = [0.0] * 4
        self._a = [0.0] * 4
        self.target = list(self._x)
        self._dt = 0.02  # the last tick length, for hold()

    def set_target(
        self,
        north_m: float | None = None,
        east_m: float | None = None,
        depth_m: float | None = None,
        heading_rad: float | None = None,
    ) -> None:
        """New targets for the axes given; None leaves an axis's target alone."""
        for i, value in enumerate((north_m, east_m, depth_m, heading_rad)):
            if value is None:
                continue
            if i == 3:  # go the short way round from where the reference is now
                value = self._x[3] + _wrap(value - self._x[3])
            self.target[i] = float(value)

    def hold(self) -> None:
        """Stop every axis where it can stop without overshoot from its current velocity."""
        dt = self._dt
        for i in range(4):
            a_max = self.limits.max_acceleration[i]
            v = self._v[i]
            # the distance the discrete shaper covers while braking at a_max from v
            self.target[i] = self._x[i] + math.copysign(v * v / (2.0 * a_max) + 0.5 * abs(v) * dt, v)

    def hold_at(self, position: Sequence[float]) -> None:
        """Freeze the reference at ``position`` [north, east, depth, heading] (e.g. the vehicle's
        estimated pose when an operator presses hold), at rest. An axis whose value is not
        finite (a signal lost at that moment) is frozen where its reference is: a NaN taken
        in here would stay in the heading for good (it is unwrapped against itself)."""
        for i in range(4):
            value = float(position[i])
            if not math.isfinite(value):
                value = self._x[i]
            elif i == 3:
                value = self._x[3] + _wrap(value - self._x[3])
            self._x[i] = value
            self.target[i] = value
            self._v[i] = 0.0
            self._a[i] = 0.0

    def update(self, dt_s: float) -> AxisReference:
        """Advance by ``dt_s`` and return the reference as (4,) arrays."""
        self._dt = dt_s
        xs, vs, acc, target = self._x, self._v, self._a, self.target
        limits = self.limits
        for i, (v_max, a_max) in enumerate(zip(limits.max_velocity, limits.max_acceleration)):
            x, v = xs[i], vs[i]
            d = target[i] - x
            # Braking speed for a discrete decelerating sequence (v^2/2a + v dt/2 = |d|), and
            # |d| / dt so that close to the target the last tick lands on it.
            v_brake = a_max * (math.sqrt(0.25 * dt_s * dt_s + 2.0 * abs(d) / a_max) - 0.5 * dt_s)
            v_want = math.copysign(min(v_max, v_brake, abs(d) / dt_s), d)
            a = min(a_max, max(-a_max, (v_want - v) / dt_s))
            v_new = v + a * dt_s
            xs[i] = x + v_new * dt_s  # semi-implicit Euler: exact landing when unconstrained
            vs[i], acc[i] = v_new, a
        position = list(xs)
        position[3] = _wrap(position[3])
        return _make_reference(np.array(position), np.array(vs), np.array(acc))

    @property
    def position(self) -> tuple[float, float, float, float]:
        return (self._x[0], self._x[1], self._x[2], _wrap(self._x[3]))


class MissionPlayer:
    """Applies a mission's timed steps to a shaper as the mission clock passes them."""

    def __init__(self, mission: MissionConfig, shaper: ReferenceShaper) -> None:
        self.mission = mission
        self.shaper = shaper
        self._next = 0
        self.current_label = ""

    @property
    def finished(self) -> bool:
        return self._next >= len(self.mission.steps)

    def update(self, t_s: float, dt_s: float) -> AxisReference:
        """Apply every step due at mission time ``t_s``, then advance the shaper."""
        steps = self.mission.steps
        while self._next < len(steps) and steps[self._next].t_s <= t_s + 1e-9:
            step = steps[self._next]
            if step.hold:
                self.shaper.hold()
            else:
                self.shaper.set_target(*step.targets())
            self.current_label = step.label
            self._next += 1
        return self.shaper.update(dt_s)


def reference_trajectory(
    mission: MissionConfig,
    dt_s: float,
    duration_s: float | None = None,
    limits: ShapingLimits = ShapingLimits(),
) -> tuple[np.ndarray, AxisReference]:
    """The whole shaped reference of a mission sampled every ``dt_s``.

    Returns ``times_s`` (T,) and an AxisReference whose arrays have shape (T, 4). Tick k is
    the reference the loop uses at time k * dt_s (the shaper advanced once per tick).
    """
    duration_s = mission.duration_s if duration_s is None else duration_s
    n = int(round(duration_s / dt_s))
    player = MissionPlayer(mission, ReferenceShaper(mission.start.as_array(), limits))
    pos = np.empty((n, 4))
    vel = np.empty((n, 4))
    acc = np.empty((n, 4))
    for k in range(n):
        ref = player.update(k * dt_s, dt_s)
        pos[k], vel[k], acc[k] = ref.position, ref.velocity, ref.acceleration
    return np.arange(n) * dt_s, AxisReference(position=pos, velocity=vel, acceleration=acc)
