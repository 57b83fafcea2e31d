"""An optional flat floor (pool or sea bottom): contact, not a pass-through.

Off unless a floor depth is given (``SimVehicle(floor=...)``, ``BatchPlant(floor=...)``, the
sim driver's ``floor_depth_m``, ``rov-station sim --floor-depth M``); off, the right-hand side
is the plain one, untouched, so every result without a floor stays bit for bit as it was.

The hull touches the floor at one point, the lowest point of the hull, ``hull_offset_m`` below
the body origin along the body z axis (default half the vehicle file's ``hull_height_m``).
NED, positive down: the point is at depth ``down + hull_offset * cos(theta) cos(phi)`` and
penetrates the floor by ``pen = that - depth_m`` when positive. Then the floor pushes up with a
stiff spring-damper that never pulls,

    N = max(0, k pen + c d(pen)/dt),   c = 2 zeta sqrt(k m_z),   m_z = m - Z_wdot,

(``damping_ratio`` zeta of the heave mass on the spring; 1: critically damped, no bounce), and
Coulomb friction on the horizontal velocity of the contact point, smoothed so the equations
stay continuous: ``F_h = -mu N tanh(|v_h| / slip) v_h / |v_h|``. The NED contact force is
rotated into the body frame and applied at the contact point (so friction trips the hull:
moments r_c x F). It is a wrench added to the thrusters' (``FloorContact`` wraps any
right-hand side ``rhs(y, tau, current)``), so the 6-DOF and the 4-DOF plants, one vehicle
(floats) and a batch ((N,) arrays), all get it the same way.

Stiffness and step: the spring's frequency sqrt(k / m_z) times the physics step must stay
below ``MAX_OMEGA_DT`` for RK4 to integrate it stably (:func:`check_floor`); the default k
(2e4 N/m: 160 N of downward thrust sinks the hull 8 mm) is fine for steps up to 0.05 s on the
shipped vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

MAX_OMEGA_DT = 2.0  # RK4's stability limit on an undamped oscillator is 2.83; keep a margin


@dataclass(frozen=True, slots=True)
class FloorParams:
    """A flat floor at ``depth_m`` (NED down, m) and how it pushes back. ``hull_offset_m``
    None: half the vehicle's hull height."""

    depth_m: float
    stiffness_n_m: float = 2.0e4
    damping_ratio: float = 1.0
    friction: float = 0.5
    slip_m_s: float = 0.05
    hull_offset_m: float | None = None

    def __post_init__(self) -> None:
        checks = (
            ("depth_m", self.depth_m, 0.0 < self.depth_m <= 11000.0, "a floor depth in (0, 11000] m"),
            ("stiffness_n_m", self.stiffness_n_m, self.stiffness_n_m > 0.0, "a stiffness > 0 N/m"),
            ("damping_ratio", self.damping_ratio, self.damping_ratio >= 0.0, "a damping ratio >= 0"),
            ("friction", self.friction, 0.0 <= self.friction <= 2.0, "a friction coefficient in [0, 2]"),
            ("slip_m_s", self.slip_m_s, self.slip_m_s > 0.0, "a slip speed > 0 m/s"),
        )
        for name, value, ok, expected in checks:
            if not (math.isfinite(value) and ok):
                raise ValueError(f"floor {name} = {value!r}: expected {expected}")
        if self.hull_offset_m is not None and not (math.isfinite(self.hull_offset_m) and self.hull_offset_m >= 0.0):
            raise ValueError(f"floor hull_offset_m = {self.hull_offset_m!r}: expected an offset >= 0 m")


def heave_mass(mass: Any, added_z: Any) -> Any:
    """m - Z_wdot (added_z is Z_wdot, <= 0)."""
    return np.asarray(mass, dtype=float) - np.asarray(added_z, dtype=float)


def check_floor(floor: FloorParams, heave_mass_kg: Any, physics_dt_s: float) -> None:
    """Raise ValueError when the floor's spring is too stiff for the physics step."""
    omega = math.sqrt(floor.stiffness_n_m / float(np.min(heave_mass_kg)))
    if omega * physics_dt_s > MAX_OMEGA_DT:
        raise ValueError(
            f"floor stiffness_n_m = {floor.stiffness_n_m:g}: with physics_dt_s = {physics_dt_s:g} s the contact "
            f"(sqrt(k / m_z) = {omega:.3g} rad/s) is too stiff for the integrator: expected sqrt(k / m_z) x dt <= "
            f"{MAX_OMEGA_DT:g} (a smaller step or stiffness)"
        )


Rhs = Callable[[Any, Any, Any], list[Any]]


class FloorContact:
    """``rhs(y, tau, current)`` with the floor's contact wrench added to ``tau``."""

    __slots__ = ("_batch", "_c", "_depth", "_k", "_mu", "_off", "_slip", "rhs")

    def __init__(self, rhs: Rhs, floor: FloorParams, heave_mass_kg: Any, hull_height_m: Any, *, batch: bool) -> None:
        self.rhs = rhs
        self._batch = batch
        self._depth = floor.depth_m
        self._k = floor.stiffness_n_m
        m_z = np.asarray(heave_mass_kg, dtype=float)
        c = 2.0 * floor.damping_ratio * np.sqrt(floor.stiffness_n_m * m_z)
        off = np.asarray(0.5 * np.asarray(hull_height_m, dtype=float) if floor.hull_offset_m is None else floor.hull_offset_m)
        if batch:
            self._c: Any = np.broadcast_to(c, np.shape(m_z)).astype(float)
            self._off: Any = np.broadcast_to(off, np.shape(m_z)).astype(float)
        else:
            self._c, self._off = float(c), float(off)
        self._mu, self._slip = floor.friction, floor.slip_m_s

    def __call__(self, y: Sequence[Any], tau: Sequence[Any], current: Any) -> list[Any]:
        down = y[2]
        if self._batch:
            if not np.any(down + self._off > self._depth):
                return self.rhs(y, tau, current)
        elif down + self._off <= self._depth:
            return self.rhs(y, tau, current)
        return self.rhs(y, self._add(y, tau), current)

    def wrench(self, y: Sequence[Any]) -> list[Any]:
        """The contact wrench [X, Y, Z, K, M, N] (body, N and N m) at state ``y``."""
        return self._add(y, [0.0] * 6)

    def _add(self, y: Sequence[Any], tau: Sequence[Any]) -> list[Any]:
        xp: Any = np if self._batch else math
        _, _, down, phi, theta, psi, u, v, w, p, q, _r = y
        cphi, sphi, cth, sth, cpsi, spsi = xp.cos(phi), xp.sin(phi), xp.cos(theta), xp.sin(theta), xp.cos(psi), xp.sin(psi)
        r11, r12, r13 = cpsi * cth, cpsi * sth * sphi - spsi * cphi, spsi * sphi + cpsi * sth * cphi
        r21, r22, r23 = spsi * cth, cpsi * cphi + spsi * sth * sphi, spsi * sth * cphi - cpsi * sphi
        r31, r32, r33 = -sth, cth * sphi, cth * cphi
        off = self._off
        pen = down + off * r33 - self._depth
        # velocity of the contact point (0, 0, off) in the body: v + omega x r_c = (u + q off, v - p off, w)
        bu, bv = u + q * off, v - p * off
        vn = r11 * bu + r12 * bv + r13 * w
        ve = r21 * bu + r22 * bv + r23 * w
        vd = r31 * bu + r32 * bv + r33 * w
        normal: Any
        speed: Any
        scale: Any
        if self._batch:
            normal = np.where(pen > 0.0, np.maximum(0.0, self._k * pen + self._c * vd), 0.0)
            speed = np.hypot(vn, ve)
            scale = self._mu * normal * np.tanh(speed / self._slip) / np.maximum(speed, 1e-12)
        else:
            normal = max(0.0, self._k * pen + self._c * vd) if pen > 0.0 else 0.0
            speed = math.hypot(vn, ve)
            scale = self._mu * normal * math.tanh(speed / self._slip) / max(speed, 1e-12)
        fn, fe, fd = -scale * vn, -scale * ve, -normal  # NED: the floor pushes up (negative down)
        fx = r11 * fn + r21 * fe + r31 * fd  # R^T f
        fy = r12 * fn + r22 * fe + r32 * fd
        fz = r13 * fn + r23 * fe + r33 * fd
        # r_c x F with r_c = (0, 0, off): (-off fy, off fx, 0)
        return [tau[0] + fx, tau[1] + fy, tau[2] + fz, tau[3] - off * fy, tau[4] + off * fx, tau[5]]
