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

import itertools
import linecache
import math
import weakref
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
    """dy/dt of the 6-DOF model for a held wrench and current, for one vehicle or a batch.

    With diagonal inertia and added mass the Coriolis terms C_RB(nu_r) nu_r + C_A(nu_r) nu_r
    (Fossen 3.63 and 6.43) collapse, for r_g = 0, to

        force  = [q k3 w - r k2 v,  r k1 u - p k3 w,  p k2 v - q k1 u],   k_i = m + a_i
        moment = [q r (J6 - J5) + v w (a3 - a2),  r p (J4 - J6) + w u (a1 - a3),
                  p q (J5 - J4) + u v (a2 - a1)],                     J = I_o + a_rot

    (Euler's equations plus the Munk moment), with a_i = -X_udot ... the diagonal of M_A;
    the r_g terms m w x (w x r_g) and m r_g x (w x v) are added when r_g is not zero.
    """

    __slots__ = (
        "_arms",
        "_b_arm",
        "_buoyancy",
        "_clip",
        "_cos",
        "_g_arm",
        "_has_r_g",
        "_inv_height",
        "_k",
        "_lin",
        "_m",
        "_minv",
        "_munk",
        "_quad",
        "_r_g",
        "_rot",
        "_sin",
        "_surface",
        "_weight",
        "_lin6",
        "_quad6",
        "_minv_diag",
        "batch",
    )

    def __init__(self, body: RigidBody) -> None:
        self.batch = np.ndim(body.mass) == 1
        self._cos: Callable[[Any], Any] = np.cos if self.batch else math.cos
        self._sin: Callable[[Any], Any] = np.sin if self.batch else math.sin
        self._clip = np.clip if self.batch else clip_float
        m = np.asarray(body.mass, dtype=float)
        a = [-np.asarray(body.added[..., i], dtype=float) for i in range(6)]  # diagonal of M_A, >= 0
        inertia = [np.asarray(body.inertia[..., i], dtype=float) for i in range(3)]
        j4, j5, j6 = inertia[0] + a[3], inertia[1] + a[4], inertia[2] + a[5]
        self._m = component_constant(m)
        self._k = tuple(component_constant(m + a[i]) for i in range(3))  # m - X_udot, ...
        self._rot = tuple(component_constant(d) for d in (j6 - j5, j4 - j6, j5 - j4))
        self._munk = tuple(component_constant(d) for d in (a[2] - a[1], a[0] - a[2], a[1] - a[0]))
        self._r_g = tuple(component_constant(body.r_g[..., i]) for i in range(3))
        self._has_r_g = bool(np.any(body.r_g != 0.0))
        self._lin = tuple(component_constant(body.linear[..., i]) for i in range(6))
        self._quad = tuple(component_constant(body.quadratic[..., i]) for i in range(6))
        self._minv = sparse_rows(body.mass_inverse)
        w, b = np.asarray(body.weight, dtype=float), np.asarray(body.buoyancy, dtype=float)
        self._weight, self._buoyancy = component_constant(w), component_constant(b)
        self._g_arm = tuple(component_constant(body.r_g[..., i] * w) for i in range(3))  # r_g W
        self._b_arm = tuple(component_constant(body.r_b[..., i]) for i in range(3))
        # which moment arms (r_g W - r_b B) of Fossen 4.6 can be non-zero at all
        self._arms = tuple(
            bool(np.any(body.r_g[..., i] != 0.0) or np.any(body.r_b[..., i] != 0.0)) for i in range(3)
        )
        h = np.asarray(body.hull_height, dtype=float)
        self._surface = bool(np.any(h > 0.0))
        self._inv_height = component_constant(np.where(h > 0.0, 1.0 / np.where(h > 0.0, h, 1.0), 0.0))
        # the batch's stacked form (stacked): (6, N) damping rows, M^-1 when diagonal
        if self.batch:
            self._lin6 = np.stack(self._lin)
            self._quad6 = np.stack(self._quad)
            diagonal = all(len(row) == 1 and row[0][0] == i for i, row in enumerate(self._minv))
            self._minv_diag: np.ndarray | None = np.stack([row[0][1] for row in self._minv]) if diagonal else None
        else:
            self._lin6 = self._quad6 = np.zeros((6, 1))
            self._minv_diag = None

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
        dpsi = (sphi * q + cphi * r) * inv_cth
        dphi = p + dpsi * sth
        dtheta = cphi * q - sphi * r
        if current_ned is None:
            ur, vr, wr = u, v, w
        else:
            cn, ce, cd = current_ned
            cx = r11 * cn + r21 * ce + r31 * cd  # R^T v_c
            cy = r12 * cn + r22 * ce + r32 * cd
            cz = r13 * cn + r23 * ce + r33 * cd
            ur, vr, wr = u - cx, v - cy, w - cz
        # (C_RB(nu_r) + C_A(nu_r)) nu_r, class docstring
        k1, k2, k3 = self._k
        ku, kv, kw = k1 * ur, k2 * vr, k3 * wr
        c1 = q * kw - r * kv
        c2 = r * ku - p * kw
        c3 = p * kv - q * ku
        d4, d5, d6 = self._rot
        e4, e5, e6 = self._munk
        c4 = q * r * d4 + vr * wr * e4
        c5 = r * p * d5 + wr * ur * e5
        c6 = p * q * d6 + ur * vr * e6
        if self._has_r_g:
            m = self._m
            xg, yg, zg = self._r_g
            wv1, wv2, wv3 = q * wr - r * vr, r * ur - p * wr, p * vr - q * ur
            wg1, wg2, wg3 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg
            c1 = c1 + m * (q * wg3 - r * wg2)
            c2 = c2 + m * (r * wg1 - p * wg3)
            c3 = c3 + m * (p * wg2 - q * wg1)
            c4 = c4 + m * (yg * wv3 - zg * wv2)
            c5 = c5 + m * (zg * wv1 - xg * wv3)
            c6 = c6 + m * (xg * wv2 - yg * wv1)
        # g(eta), Fossen 4.6, with the buoyancy of the submerged fraction (free surface)
        if self._surface:
            buoyancy = self._buoyancy * self._clip(0.5 + down * self._inv_height, 0.0, 1.0)
        else:
            buoyancy = self._buoyancy
        net = self._weight - buoyancy
        g1 = net * sth
        g2 = -net * r32  # r32 = cos(theta) sin(phi)
        g3 = -net * r33  # r33 = cos(theta) cos(phi)
        g4: Any = 0.0
        g5: Any = 0.0
        g6: Any = 0.0
        arm_x, arm_y, arm_z = self._arms
        if arm_z:
            mz = self._g_arm[2] - self._b_arm[2] * buoyancy
            g4, g5 = mz * r32, mz * sth
        if arm_y:
            my = self._g_arm[1] - self._b_arm[1] * buoyancy
            g4, g6 = g4 - my * r33, -my * sth
        if arm_x:
            mx = self._g_arm[0] - self._b_arm[0] * buoyancy
            g5, g6 = g5 + mx * r33, g6 - mx * r32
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


    def stacked(self, y: np.ndarray, tau: np.ndarray, current_ned: np.ndarray | None) -> np.ndarray:
        """dy/dt as one (12, N) array for a batch: :meth:`__call__`'s operations element by
        element, in its order (so the same bits), with the trigonometry and the six force
        rows (damping, tau - C nu - D nu - g, a diagonal M^-1) each done as one numpy call
        on stacked rows instead of one per component, and the rows written in place."""
        n = y.shape[1]
        out = np.empty((12, n))
        angles = y[3:6]
        cosines, sines = np.cos(angles), np.sin(angles)
        cphi, cth, cpsi = cosines
        sphi, sth, spsi = sines
        u, v, w, p, q, r = y[6], y[7], y[8], y[9], y[10], y[11]
        sth_sphi, sth_cphi = sth * sphi, sth * cphi
        r11, r12, r13 = cpsi * cth, cpsi * sth_sphi - spsi * cphi, spsi * sphi + cpsi * sth_cphi
        r21, r22, r23 = spsi * cth, cpsi * cphi + spsi * sth_sphi, spsi * sth_cphi - cpsi * sphi
        r31, r32, r33 = -sth, cth * sphi, cth * cphi
        np.add(r11 * u + r12 * v, r13 * w, out=out[0])
        np.add(r21 * u + r22 * v, r23 * w, out=out[1])
        np.add(r31 * u + r32 * v, r33 * w, out=out[2])
        inv_cth = 1.0 / cth
        dpsi = np.multiply(sphi * q + cphi * r, inv_cth, out=out[5])
        np.add(p, dpsi * sth, out=out[3])
        np.subtract(cphi * q, sphi * r, out=out[4])
        rel = np.empty((6, n))  # nu_r
        if current_ned is None:
            rel[:] = y[6:]
        else:
            cn, ce, cd = current_ned
            cx = r11 * cn + r21 * ce + r31 * cd
            cy = r12 * cn + r22 * ce + r32 * cd
            cz = r13 * cn + r23 * ce + r33 * cd
            np.subtract(u, cx, out=rel[0])
            np.subtract(v, cy, out=rel[1])
            np.subtract(w, cz, out=rel[2])
            rel[3:] = y[9:]
        ur, vr, wr = rel[0], rel[1], rel[2]
        coriolis = np.empty((6, n))
        k1, k2, k3 = self._k
        ku, kv, kw = k1 * ur, k2 * vr, k3 * wr
        np.subtract(q * kw, r * kv, out=coriolis[0])
        np.subtract(r * ku, p * kw, out=coriolis[1])
        np.subtract(p * kv, q * ku, out=coriolis[2])
        d4, d5, d6 = self._rot
        e4, e5, e6 = self._munk
        np.add(q * r * d4, vr * wr * e4, out=coriolis[3])
        np.add(r * p * d5, wr * ur * e5, out=coriolis[4])
        np.add(p * q * d6, ur * vr * e6, out=coriolis[5])
        if self._has_r_g:
            m = self._m
            xg, yg, zg = self._r_g
            wv1, wv2, wv3 = q * wr - r * vr, r * ur - p * wr, p * vr - q * ur
            wg1, wg2, wg3 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg
            coriolis[0] += m * (q * wg3 - r * wg2)
            coriolis[1] += m * (r * wg1 - p * wg3)
            coriolis[2] += m * (p * wg2 - q * wg1)
            coriolis[3] += m * (yg * wv3 - zg * wv2)
            coriolis[4] += m * (zg * wv1 - xg * wv3)
            coriolis[5] += m * (xg * wv2 - yg * wv1)
        if self._surface:
            buoyancy = self._buoyancy * np.clip(0.5 + y[2] * self._inv_height, 0.0, 1.0)
        else:
            buoyancy = self._buoyancy
        net = self._weight - buoyancy
        g = np.zeros((6, n))  # a zero row: x - 0.0 is x, as the scalar 0.0 of __call__
        np.multiply(net, sth, out=g[0])
        neg_net = -net
        np.multiply(neg_net, r32, out=g[1])
        np.multiply(neg_net, r33, out=g[2])
        arm_x, arm_y, arm_z = self._arms
        if arm_z:
            mz = self._g_arm[2] - self._b_arm[2] * buoyancy
            np.multiply(mz, r32, out=g[3])
            np.multiply(mz, sth, out=g[4])
        if arm_y:
            my = self._g_arm[1] - self._b_arm[1] * buoyancy
            g[3] -= my * r33
            np.multiply(-my, sth, out=g[5])
        if arm_x:
            mx = self._g_arm[0] - self._b_arm[0] * buoyancy
            g[4] += mx * r33
            g[5] -= mx * r32
        damping = np.abs(rel)
        damping *= self._quad6
        damping += self._lin6
        damping *= rel
        forces = np.subtract(tau, coriolis, out=coriolis)
        forces += damping
        forces -= g
        if self._minv_diag is not None:
            np.multiply(self._minv_diag, forces, out=out[6:])
        else:
            for i, value in enumerate(matvec(self._minv, forces)):
                out[6 + i] = value
        if current_ned is not None:
            out[6] += cy * r  # du + cy r - cz q, left to right
            out[6] -= cz * q
            out[7] += cz * p
            out[7] -= cx * r
            out[8] += cx * q
            out[8] -= cy * p
        return out


# -- one vehicle: a generated RK4 step ---------------------------------------------------------

_FUSED_NAMES = itertools.count()  # the generated steps' file names: unique within the process

def _lit(value: Any) -> str:
    """A float constant as source text that evaluates to the very same double."""
    return f"({float(value)!r})"


def _rhs_source(rhs: RigidBodyRhs, y: Sequence[str], out: Sequence[str], still: bool, tag: str) -> list[str]:
    """Source lines computing ``out`` (12 names) = rhs(y, tau, current) with the vehicle's
    constants as literals and its always-zero terms left out: the operations of
    :meth:`RigidBodyRhs.__call__`, one by one and in the same order (so the same bits);
    only ``x - 0.0`` (exact for every double) is dropped."""
    _, _, down, phi, theta, psi, u, v, w, p, q, r = y
    t = tag
    L = [
        f"cphi{t}, sphi{t}, cth{t}, sth{t}, cpsi{t}, spsi{t} = cos({phi}), sin({phi}), cos({theta}), sin({theta}), "
        f"cos({psi}), sin({psi})",
        f"sth_sphi{t} = sth{t} * sphi{t}",
        f"sth_cphi{t} = sth{t} * cphi{t}",
        f"r11{t} = cpsi{t} * cth{t}",
        f"r12{t} = cpsi{t} * sth_sphi{t} - spsi{t} * cphi{t}",
        f"r13{t} = spsi{t} * sphi{t} + cpsi{t} * sth_cphi{t}",
        f"r21{t} = spsi{t} * cth{t}",
        f"r22{t} = cpsi{t} * cphi{t} + spsi{t} * sth_sphi{t}",
        f"r23{t} = spsi{t} * sth_cphi{t} - cpsi{t} * sphi{t}",
        f"r32{t} = cth{t} * sphi{t}",
        f"r33{t} = cth{t} * cphi{t}",
        f"{out[0]} = r11{t} * {u} + r12{t} * {v} + r13{t} * {w}",
        f"{out[1]} = r21{t} * {u} + r22{t} * {v} + r23{t} * {w}",
        f"{out[2]} = -sth{t} * {u} + r32{t} * {v} + r33{t} * {w}",
        f"inv_cth{t} = 1.0 / cth{t}",
        f"{out[5]} = (sphi{t} * {q} + cphi{t} * {r}) * inv_cth{t}",
        f"{out[3]} = {p} + {out[5]} * sth{t}",
        f"{out[4]} = cphi{t} * {q} - sphi{t} * {r}",
    ]
    if still:
        ur, vr, wr = u, v, w
    else:
        ur, vr, wr = f"ur{t}", f"vr{t}", f"wr{t}"
        L += [
            f"cx{t} = r11{t} * cn + r21{t} * ce + -sth{t} * cd",
            f"cy{t} = r12{t} * cn + r22{t} * ce + r32{t} * cd",
            f"cz{t} = r13{t} * cn + r23{t} * ce + r33{t} * cd",
            f"{ur} = {u} - cx{t}",
            f"{vr} = {v} - cy{t}",
            f"{wr} = {w} - cz{t}",
        ]
    k1, k2, k3 = (_lit(k) for k in rhs._k)
    d4, d5, d6 = (_lit(d) for d in rhs._rot)
    e4, e5, e6 = (_lit(e) for e in rhs._munk)
    L += [
        f"ku{t} = {k1} * {ur}",
        f"kv{t} = {k2} * {vr}",
        f"kw{t} = {k3} * {wr}",
        f"c1{t} = {q} * kw{t} - {r} * kv{t}",
        f"c2{t} = {r} * ku{t} - {p} * kw{t}",
        f"c3{t} = {p} * kv{t} - {q} * ku{t}",
        f"c4{t} = {q} * {r} * {d4} + {vr} * {wr} * {e4}",
        f"c5{t} = {r} * {p} * {d5} + {wr} * {ur} * {e5}",
        f"c6{t} = {p} * {q} * {d6} + {ur} * {vr} * {e6}",
    ]
    if rhs._has_r_g:
        m = _lit(rhs._m)
        xg, yg, zg = (_lit(g) for g in rhs._r_g)
        L += [
            f"wv1{t} = {q} * {wr} - {r} * {vr}",
            f"wv2{t} = {r} * {ur} - {p} * {wr}",
            f"wv3{t} = {p} * {vr} - {q} * {ur}",
            f"wg1{t} = {q} * {zg} - {r} * {yg}",
            f"wg2{t} = {r} * {xg} - {p} * {zg}",
            f"wg3{t} = {p} * {yg} - {q} * {xg}",
            f"c1{t} = c1{t} + {m} * ({q} * wg3{t} - {r} * wg2{t})",
            f"c2{t} = c2{t} + {m} * ({r} * wg1{t} - {p} * wg3{t})",
            f"c3{t} = c3{t} + {m} * ({p} * wg2{t} - {q} * wg1{t})",
            f"c4{t} = c4{t} + {m} * ({yg} * wv3{t} - {zg} * wv2{t})",
            f"c5{t} = c5{t} + {m} * ({zg} * wv1{t} - {xg} * wv3{t})",
            f"c6{t} = c6{t} + {m} * ({xg} * wv2{t} - {yg} * wv1{t})",
        ]
    if rhs._surface:
        L += [
            f"sub{t} = 0.5 + {down} * {_lit(rhs._inv_height)}",
            # clip_float's order: a NaN depth stays NaN (min(x, 1.0) returns x unless 1.0 < x)
            f"buoy{t} = {_lit(rhs._buoyancy)} * (0.0 if sub{t} < 0.0 else (1.0 if 1.0 < sub{t} else sub{t}))",
        ]
        buoy = f"buoy{t}"
    else:
        buoy = _lit(rhs._buoyancy)
    L += [
        f"net{t} = {_lit(rhs._weight)} - {buoy}",
        f"g1{t} = net{t} * sth{t}",
        f"g2{t} = -net{t} * r32{t}",
        f"g3{t} = -net{t} * r33{t}",
    ]
    g: list[str | None] = [f"g1{t}", f"g2{t}", f"g3{t}", None, None, None]
    arm_x, arm_y, arm_z = rhs._arms
    if arm_z:
        L += [f"mz{t} = {_lit(rhs._g_arm[2])} - {_lit(rhs._b_arm[2])} * {buoy}",
              f"g4{t} = mz{t} * r32{t}", f"g5{t} = mz{t} * sth{t}"]
        g[3], g[4] = f"g4{t}", f"g5{t}"
    if arm_y:
        L.append(f"my{t} = {_lit(rhs._g_arm[1])} - {_lit(rhs._b_arm[1])} * {buoy}")
        L.append(f"g4{t} = {g[3] or '0.0'} - my{t} * r33{t}")
        L.append(f"g6{t} = -my{t} * sth{t}")
        g[3], g[5] = f"g4{t}", f"g6{t}"
    if arm_x:
        L.append(f"mx{t} = {_lit(rhs._g_arm[0])} - {_lit(rhs._b_arm[0])} * {buoy}")
        L.append(f"g5{t} = {g[4] or '0.0'} + mx{t} * r33{t}")
        L.append(f"g6{t} = {g[5] or '0.0'} - mx{t} * r32{t}")
        g[4], g[5] = f"g5{t}", f"g6{t}"
    rel = (ur, vr, wr, p, q, r)
    for i in range(6):
        term = f"tau{i} - c{i + 1}{t} + ({_lit(rhs._lin[i])} + {_lit(rhs._quad[i])} * abs({rel[i]})) * {rel[i]}"
        if g[i] is not None:
            term += f" - {g[i]}"
        L.append(f"f{i}{t} = {term}")
    acc = []
    for row in rhs._minv:
        acc.append(" + ".join(f"{_lit(c)} * f{j}{t}" for j, c in row))
    for i in range(6):
        L.append(f"{out[6 + i]} = {acc[i]}")
    if not still:
        L += [
            f"{out[6]} = {out[6]} + cy{t} * {r} - cz{t} * {q}",
            f"{out[7]} = {out[7]} + cz{t} * {p} - cx{t} * {r}",
            f"{out[8]} = {out[8]} + cx{t} * {q} - cy{t} * {p}",
        ]
    return L


def fused_rk4(rhs: RigidBodyRhs, still: bool) -> Callable[..., list[float]]:
    """One RK4 step of the 6-DOF model for one vehicle as a single generated function
    ``step(y, tau, current, dt) -> list`` (12 floats in, 12 out): the four right-hand sides
    of :meth:`RigidBodyRhs.__call__` and the stages of :func:`sim.integrate.rk4_step_floats`
    inlined, the vehicle's constants as literals, no lists, closures or attribute look-ups.
    The same operations in the same order as those two, so the same bits (tests/sim and
    tests/station/test_golden_run.py); ``still``: no current (``current`` is ignored)."""
    if rhs.batch:
        raise ValueError("fused_rk4 is the one-vehicle form: the batch steps arrays")
    ys = [f"y{i}" for i in range(12)]
    body = [
        "def step(y, tau, current, dt):",
        "    " + ", ".join(ys) + " = y",
        "    tau0, tau1, tau2, tau3, tau4, tau5 = tau",
        "    h2 = 0.5 * dt",
    ]
    if not still:
        body.append("    cn, ce, cd = current")
    stages = (("a", ys, None), ("b", None, "h2"), ("c", None, "h2"), ("d", None, "dt"))
    previous: list[str] = []
    for n, (tag, given, h) in enumerate(stages):
        if given is None:
            names = [f"s{tag}{i}" for i in range(12)]
            body += [f"    {names[i]} = y{i} + {h} * {previous[i]}" for i in range(12)]
        else:
            names = list(given)
        out = [f"k{n + 1}_{i}" for i in range(12)]
        body += ["    " + line for line in _rhs_source(rhs, names, out, still, f"_{tag}")]
        previous = out
    body.append("    h6 = dt / 6.0")
    body.append("    return [" + ", ".join(
        f"y{i} + h6 * (k1_{i} + 2.0 * (k2_{i} + k3_{i}) + k4_{i})" for i in range(12)) + "]")
    namespace: dict[str, Any] = {"cos": math.cos, "sin": math.sin}
    source = "\n".join(body) + "\n"
    # a name of its own for as long as the process lives (an rhs's id() is reused once it is freed)
    filename = f"<fused_rk4 {'still' if still else 'current'} {next(_FUSED_NAMES)}>"
    # the source kept where tracebacks, pdb and profilers look for it (it has no file)
    linecache.cache[filename] = (len(source), None, source.splitlines(keepends=True), filename)
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102
    step: Callable[..., list[float]] = namespace["step"]
    weakref.finalize(step, linecache.cache.pop, filename, None)  # dropped with the function
    return step
