"""The 6-DOF equations of :mod:`sim.rigid_body`, unrolled per component for speed.

Same model, same terms, same current handling as :func:`sim.rigid_body.derivative` (see
that module's docstring); only the arithmetic is written out component by component, and
terms whose constants are zero for every vehicle (a centre of gravity at the origin, the
zeros of M^-1) are left out. One code serves two cases:

- one vehicle: the state is 12 Python floats and ``math`` does the trigonometry, so a
  right-hand side costs a few microseconds instead of the ~100 us that numpy's per-call
  overhead adds on 6-element arrays;
- N vehicles: every component is an (N,) array (state (12, N), wrench (6, N), current
  (3, N)), and numpy does the trigonometry.

``tests/sim`` checks both against the matrix form M^-1 (tau - C nu - D nu - g).
State: y = [north, east, down, roll, pitch, yaw, u, v, w, p, q, r].
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from sim.rigid_body import RigidBody


def component_constant(value: Any) -> Any:
    """A float for one vehicle, an (N,) float array for a batch."""
    arr = np.asarray(value, dtype=float)
    return float(arr) if arr.ndim == 0 else arr


Components = Sequence[Any] | np.ndarray  # floats of one vehicle, or rows of (k, N) arrays


def clip_float(x: float, low: float, high: float) -> float:
    return low if x < low else min(x, high)


def sparse_rows(matrix: np.ndarray) -> tuple[tuple[tuple[int, Any], ...], ...]:
    """Rows of a (6, 6) or (N, 6, 6) matrix as ((column, coefficient), ...) without the
    entries that are zero for every vehicle."""
    m = np.asarray(matrix, dtype=float)
    rows = []
    for i in range(m.shape[-2]):
        entries = []
        for j in range(m.shape[-1]):
            col = m[..., i, j]
            if np.any(col != 0.0):
                entries.append((j, component_constant(col)))
        rows.append(tuple(entries))
    return tuple(rows)


def matvec(rows: Sequence[Sequence[tuple[int, Any]]], f: Sequence[Any]) -> list[Any]:
    """Sparse matrix times the component list ``f`` (floats or arrays)."""
    out = []
    for row in rows:
        j0, c0 = row[0]  # M^-1 is invertible: no row is empty
        acc = c0 * f[j0]
        for j, c in row[1:]:
            acc = acc + c * f[j]
        out.append(acc)
    return out


class RigidBodyRhs:
    """dy/dt of the 6-DOF model for a held wrench and current, for one vehicle or a batch."""

    __slots__ = (
        "_added",
        "_b_arm",
        "_buoyancy",
        "_clip",
        "_cos",
        "_g_arm",
        "_has_r_g",
        "_inertia",
        "_inv_height",
        "_lin",
        "_m",
        "_minv",
        "_quad",
        "_r_g",
        "_sin",
        "_surface",
        "_weight",
        "batch",
    )

    def __init__(self, body: RigidBody) -> None:
        self.batch = np.ndim(body.mass) == 1
        self._cos: Callable[[Any], Any] = np.cos if self.batch else math.cos
        self._sin: Callable[[Any], Any] = np.sin if self.batch else math.sin
        self._clip = np.clip if self.batch else clip_float
        self._m = component_constant(body.mass)
        self._inertia = tuple(component_constant(body.inertia[..., i]) for i in range(3))
        self._r_g = tuple(component_constant(body.r_g[..., i]) for i in range(3))
        self._has_r_g = bool(np.any(body.r_g != 0.0))
        self._added = tuple(
            component_constant(-body.added[..., i]) for i in range(6)
        )  # diagonal of M_A, >= 0
        self._lin = tuple(component_constant(body.linear[..., i]) for i in range(6))
        self._quad = tuple(component_constant(body.quadratic[..., i]) for i in range(6))
        self._minv = sparse_rows(body.mass_inverse)
        w, b = np.asarray(body.weight, dtype=float), np.asarray(body.buoyancy, dtype=float)
        self._weight, self._buoyancy = component_constant(w), component_constant(b)
        self._g_arm = tuple(component_constant(body.r_g[..., i] * w) for i in range(3))  # r_g W
        self._b_arm = tuple(component_constant(body.r_b[..., i]) for i in range(3))
        h = np.asarray(body.hull_height, dtype=float)
        self._surface = bool(np.any(h > 0.0))
        self._inv_height = component_constant(np.where(h > 0.0, 1.0 / np.where(h > 0.0, h, 1.0), 0.0))

    def __call__(self, y: Components, tau: Components, current_ned: Components | None) -> list[Any]:
        """dy/dt (list of 12 components) at state ``y`` under body wrench ``tau`` (N, N m)
        and water current ``current_ned`` (m/s, NED) or None for still water."""
        _, _, down, phi, theta, psi, u, v, w, p, q, r = y
        cos, sin = self._cos, self._sin
        cphi, sphi, cth, sth, cpsi, spsi = cos(phi), sin(phi), cos(theta), sin(theta), cos(psi), sin(psi)
        # R(Theta), Fossen 2.18
        sth_sphi, sth_cphi = sth * sphi, sth * cphi
        r11, r12, r13 = cpsi * cth, cpsi * sth_sphi - spsi * cphi, spsi * sphi + cpsi * sth_cphi
        r21, r22, r23 = spsi * cth, cpsi * cphi + spsi * sth_sphi, spsi * sth_cphi - cpsi * sphi
        r31, r32, r33 = -sth, cth * sphi, cth * cphi
        # kinematics J(eta) nu, Fossen 2.40
        dn = r11 * u + r12 * v + r13 * w
        de = r21 * u + r22 * v + r23 * w
        dd = r31 * u + r32 * v + r33 * w
        inv_cth = 1.0 / cth
        sq, cr = sphi * q, cphi * r
        dphi = p + (sq + cr) * sth * inv_cth
        dtheta = cphi * q - sphi * r
        dpsi = (sq + cr) * inv_cth
        if current_ned is None:
            ur, vr, wr = u, v, w
        else:
            cn, ce, cd = current_ned
            cx = r11 * cn + r21 * ce + r31 * cd  # R^T v_c
            cy = r12 * cn + r22 * ce + r32 * cd
            cz = r13 * cn + r23 * ce + r33 * cd
            ur, vr, wr = u - cx, v - cy, w - cz
        m = self._m
        ix, iy, iz = self._inertia
        # C_RB(nu_r) nu_r, Fossen 3.63: [m (w x v + w x (w x r_g)); m r_g x (w x v) + w x (I w)]
        wv1, wv2, wv3 = q * wr - r * vr, r * ur - p * wr, p * vr - q * ur
        ipx, ipy, ipz = ix * p, iy * q, iz * r
        c1, c2, c3 = m * wv1, m * wv2, m * wv3
        c4 = q * ipz - r * ipy
        c5 = r * ipx - p * ipz
        c6 = p * ipy - q * ipx
        if self._has_r_g:
            xg, yg, zg = self._r_g
            wg1, wg2, wg3 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg
            c1 = c1 + m * (q * wg3 - r * wg2)
            c2 = c2 + m * (r * wg1 - p * wg3)
            c3 = c3 + m * (p * wg2 - q * wg1)
            c4 = c4 + m * (yg * wv3 - zg * wv2)
            c5 = c5 + m * (zg * wv1 - xg * wv3)
            c6 = c6 + m * (xg * wv2 - yg * wv1)
        # C_A(nu_r) nu_r, Fossen 6.43: [w x A1 v; v x A1 v + w x A2 w]
        a1, a2, a3, a4, a5, a6 = self._added
        av1, av2, av3 = a1 * ur, a2 * vr, a3 * wr
        aw1, aw2, aw3 = a4 * p, a5 * q, a6 * r
        c1 = c1 + q * av3 - r * av2
        c2 = c2 + r * av1 - p * av3
        c3 = c3 + p * av2 - q * av1
        c4 = c4 + vr * av3 - wr * av2 + q * aw3 - r * aw2
        c5 = c5 + wr * av1 - ur * av3 + r * aw1 - p * aw3
        c6 = c6 + ur * av2 - vr * av1 + p * aw2 - q * aw1
        # g(eta), Fossen 4.6, with the buoyancy of the submerged fraction (free surface)
        if self._surface:
            buoyancy = self._buoyancy * self._clip(0.5 + down * self._inv_height, 0.0, 1.0)
        else:
            buoyancy = self._buoyancy
        xb, yb, zb = self._b_arm
        xw, yw, zw = self._g_arm
        net = self._weight - buoyancy
        mx, my, mz = xw - xb * buoyancy, yw - yb * buoyancy, zw - zb * buoyancy
        cth_sphi, cth_cphi = r32, r33
        g1 = net * sth
        g2 = -net * cth_sphi
        g3 = -net * cth_cphi
        g4 = mz * cth_sphi - my * cth_cphi
        g5 = mz * sth + mx * cth_cphi
        g6 = -mx * cth_sphi - my * sth
        # tau - C nu_r - D(nu_r) nu_r - g, with -D nu_r = (linear + quadratic |nu_r|) nu_r
        l1, l2, l3, l4, l5, l6 = self._lin
        q1, q2, q3, q4, q5, q6 = self._quad
        forces = (
            tau[0] - c1 + (l1 + q1 * abs(ur)) * ur - g1,
            tau[1] - c2 + (l2 + q2 * abs(vr)) * vr - g2,
            tau[2] - c3 + (l3 + q3 * abs(wr)) * wr - g3,
            tau[3] - c4 + (l4 + q4 * abs(p)) * p - g4,
            tau[4] - c5 + (l5 + q5 * abs(q)) * q - g5,
            tau[5] - c6 + (l6 + q6 * abs(r)) * r - g6,
        )
        du, dv, dw, dp, dq, dr = matvec(self._minv, forces)
        if current_ned is not None:  # nu_c_dot = -omega x v_c^b
            du = du + cy * r - cz * q
            dv = dv + cz * p - cx * r
            dw = dw + cx * q - cy * p
        return [dn, de, dd, dphi, dtheta, dpsi, du, dv, dw, dp, dq, dr]
