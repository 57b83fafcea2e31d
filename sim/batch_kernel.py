"""The 6-DOF batch plant's RK4 steps as one compiled loop (numba), for speed.

:meth:`sim.rigid_body_rhs.RigidBodyRhs.stacked` and :func:`sim.integrate.rk4_step_stacked`
step the (12, N) state with ~150 numpy calls per right-hand side, each making a temporary
array; at 1,000 vehicles that is most of :meth:`sim.batch.BatchPlant.step`'s time. Here the
same equations run for one vehicle at a time in scalar locals, all of a tick's RK4 sub-steps
and yaw wraps in one call. Every operation is the numpy path's, on the same operands in the
same order (no fast-math, so no reassociation or fused multiply-add), and numba's sin, cos
and fmod are the C library's, as numpy's float64 sin and cos are on x86-64 without AVX-512:
the same bits (tests/sim/test_batch_kernel.py holds them equal; the numpy path stays the
reference and the fallback).

Only the plain 6-DOF right-hand side is compiled (no floor contact, not the 4-DOF model:
those batches keep the numpy path). numba is optional at import: without it ``AVAILABLE``
is False and :class:`sim.batch.BatchPlant` steps with numpy. The compiled code is cached in
``sim/__pycache__`` (``cache=True``): the first call in a clean checkout compiles (a few
seconds, docs/bench.md), later processes load it.

Units: state [north, east, down (m), roll, pitch, yaw (rad), u, v, w (m/s), p, q, r (rad/s)];
wrench (N, N m); current (m/s, NED); step (s).
"""

from __future__ import annotations

import math

import numpy as np

from sim.rigid_body_rhs import RigidBodyRhs

try:  # numba is a declared dependency; without it the batch steps with numpy (same bits)
    import numba
except ImportError:  # pragma: no cover - exercised only where numba is missing
    numba = None

AVAILABLE = numba is not None

# columns of the (N, CONSTANT_ROWS) per-vehicle constants
_K, _ROT, _MUNK, _LIN, _QUAD = 0, 3, 6, 9, 15
_MASS, _R_G, _WEIGHT, _BUOYANCY, _INV_HEIGHT, _G_ARM, _B_ARM, _MINV = 21, 22, 25, 26, 27, 28, 31, 34
CONSTANT_ROWS = _MINV + 36  # M^-1 row-major, 36 rows
# flags: r_g, arm x, y, z, free surface, current, diagonal M^-1
FLAGS = 7


class KernelPlant:
    """The constants of one batch's :class:`RigidBodyRhs` laid out for the compiled step."""

    __slots__ = ("constants", "flags", "minv_mask")

    def __init__(self, rhs: RigidBodyRhs, has_current: bool) -> None:
        if not rhs.batch:
            raise ValueError("KernelPlant: expected a batch right-hand side ((N,) constants)")
        n = np.shape(rhs._weight)[0]
        c = np.zeros((CONSTANT_ROWS, n))

        def put(row: int, values: object) -> None:
            for i, v in enumerate(values):  # type: ignore[attr-defined]
                c[row + i] = np.broadcast_to(np.asarray(v, dtype=float), (n,))

        put(_K, rhs._k)
        put(_ROT, rhs._rot)
        put(_MUNK, rhs._munk)
        put(_LIN, rhs._lin)
        put(_QUAD, rhs._quad)
        put(_MASS, (rhs._m,))
        put(_R_G, rhs._r_g)
        put(_WEIGHT, (rhs._weight,))
        put(_BUOYANCY, (rhs._buoyancy,))
        put(_INV_HEIGHT, (rhs._inv_height,))
        put(_G_ARM, rhs._g_arm)
        put(_B_ARM, rhs._b_arm)
        # M^-1 as the numpy path's sparse rows: the entries kept (non-zero for some vehicle),
        # summed left to right, the first one starting the sum
        mask = np.zeros((6, 6), dtype=np.int64)
        for i, row in enumerate(rhs._minv):
            for j, coefficient in row:
                mask[i, j] = 1
                c[_MINV + 6 * i + j] = np.broadcast_to(np.asarray(coefficient, dtype=float), (n,))
        self.constants = np.ascontiguousarray(c.T)  # (N, rows): a vehicle's constants side by side
        self.minv_mask = mask
        arm_x, arm_y, arm_z = rhs._arms
        self.flags = np.array(
            [rhs._has_r_g, arm_x, arm_y, arm_z, rhs._surface, has_current, rhs._minv_diag is not None],
            dtype=np.int64,
        )

    def step(self, y: np.ndarray, wrenches: np.ndarray, current: np.ndarray | None, h: float) -> None:
        """Advance ``y`` (12, N) in place by ``len(wrenches)`` RK4 steps of ``h`` (s), the
        wrench ``wrenches[k]`` (count, N, 6) held over step k, yaw wrapped after each."""
        cur = _NO_CURRENT if current is None else current
        if cur.shape[1] != y.shape[1]:
            cur = np.zeros((3, y.shape[1]))
        _rk4_steps(y, np.ascontiguousarray(wrenches), np.ascontiguousarray(cur), float(h),
                   self.constants, self.minv_mask, self.flags)


_NO_CURRENT = np.zeros((3, 0))


def _njit(func):  # type: ignore[no-untyped-def]
    return numba.njit(cache=True, nogil=True)(func) if AVAILABLE else func


@_njit
def _rhs(s, t0, t1, t2, t3, t4, t5, cn, ce, cd, c, i, mask, flags):  # type: ignore[no-untyped-def]
    """RigidBodyRhs.stacked for vehicle i at state ``s`` (12-tuple), operation by operation:
    the 12 derivatives."""
    down, u, v, w, p, q, r = s[2], s[6], s[7], s[8], s[9], s[10], s[11]
    cphi, cth, cpsi = math.cos(s[3]), math.cos(s[4]), math.cos(s[5])
    sphi, sth, spsi = math.sin(s[3]), math.sin(s[4]), math.sin(s[5])
    sth_sphi = sth * sphi
    sth_cphi = sth * cphi
    r11 = cpsi * cth
    r12 = cpsi * sth_sphi - spsi * cphi
    r13 = spsi * sphi + cpsi * sth_cphi
    r21 = spsi * cth
    r22 = cpsi * cphi + spsi * sth_sphi
    r23 = spsi * sth_cphi - cpsi * sphi
    r31 = -sth
    r32 = cth * sphi
    r33 = cth * cphi
    dn = r11 * u + r12 * v + r13 * w
    de = r21 * u + r22 * v + r23 * w
    dd = r31 * u + r32 * v + r33 * w
    inv_cth = 1.0 / cth
    dpsi = (sphi * q + cphi * r) * inv_cth
    dphi = p + dpsi * sth
    dtheta = cphi * q - sphi * r
    has_current = flags[5] != 0
    cx = cy = cz = 0.0
    if has_current:
        cx = r11 * cn + r21 * ce + r31 * cd
        cy = r12 * cn + r22 * ce + r32 * cd
        cz = r13 * cn + r23 * ce + r33 * cd
        ur, vr, wr = u - cx, v - cy, w - cz
    else:
        ur, vr, wr = u, v, w
    ku, kv, kw = c[i, _K] * ur, c[i, _K + 1] * vr, c[i, _K + 2] * wr
    c1 = q * kw - r * kv
    c2 = r * ku - p * kw
    c3 = p * kv - q * ku
    c4 = q * r * c[i, _ROT] + vr * wr * c[i, _MUNK]
    c5 = r * p * c[i, _ROT + 1] + wr * ur * c[i, _MUNK + 1]
    c6 = p * q * c[i, _ROT + 2] + ur * vr * c[i, _MUNK + 2]
    if flags[0] != 0:
        m = c[i, _MASS]
        xg, yg, zg = c[i, _R_G], c[i, _R_G + 1], c[i, _R_G + 2]
        wv1, wv2, wv3 = q * wr - r * vr, r * ur - p * wr, p * vr - q * ur
        wg1, wg2, wg3 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg
        c1 = c1 + m * (q * wg3 - r * wg2)
        c2 = c2 + m * (r * wg1 - p * wg3)
        c3 = c3 + m * (p * wg2 - q * wg1)
        c4 = c4 + m * (yg * wv3 - zg * wv2)
        c5 = c5 + m * (zg * wv1 - xg * wv3)
        c6 = c6 + m * (xg * wv2 - yg * wv1)
    buoyancy = c[i, _BUOYANCY]
    if flags[4] != 0:
        submerged = 0.5 + down * c[i, _INV_HEIGHT]
        if submerged < 0.0:  # np.clip's order: a NaN stays NaN
            submerged = 0.0
        elif submerged > 1.0:
            submerged = 1.0
        buoyancy = buoyancy * submerged
    net = c[i, _WEIGHT] - buoyancy
    g1 = net * sth
    neg_net = -net
    g2 = neg_net * r32
    g3 = neg_net * r33
    g4 = g5 = g6 = 0.0
    if flags[3] != 0:
        mz = c[i, _G_ARM + 2] - c[i, _B_ARM + 2] * buoyancy
        g4 = mz * r32
        g5 = mz * sth
    if flags[2] != 0:
        my = c[i, _G_ARM + 1] - c[i, _B_ARM + 1] * buoyancy
        g4 = g4 - my * r33
        g6 = -my * sth
    if flags[1] != 0:
        mx = c[i, _G_ARM] - c[i, _B_ARM] * buoyancy
        g5 = g5 + mx * r33
        g6 = g6 - mx * r32
    f0 = t0 - c1 + (abs(ur) * c[i, _QUAD] + c[i, _LIN]) * ur - g1
    f1 = t1 - c2 + (abs(vr) * c[i, _QUAD + 1] + c[i, _LIN + 1]) * vr - g2
    f2 = t2 - c3 + (abs(wr) * c[i, _QUAD + 2] + c[i, _LIN + 2]) * wr - g3
    f3 = t3 - c4 + (abs(p) * c[i, _QUAD + 3] + c[i, _LIN + 3]) * p - g4
    f4 = t4 - c5 + (abs(q) * c[i, _QUAD + 4] + c[i, _LIN + 4]) * q - g5
    f5 = t5 - c6 + (abs(r) * c[i, _QUAD + 5] + c[i, _LIN + 5]) * r - g6
    if flags[6] != 0:  # diagonal M^-1: one product a row (the numpy path's minv_diag * forces)
        return (dn, de, dd, dphi, dtheta, dpsi,
                _current_term(c[i, _MINV] * f0, cy * r, cz * q, has_current),
                _current_term(c[i, _MINV + 7] * f1, cz * p, cx * r, has_current),
                _current_term(c[i, _MINV + 14] * f2, cx * q, cy * p, has_current),
                c[i, _MINV + 21] * f3, c[i, _MINV + 28] * f4, c[i, _MINV + 35] * f5)
    a0 = _minv_row(0, f0, f1, f2, f3, f4, f5, c, i, mask)
    a1 = _minv_row(1, f0, f1, f2, f3, f4, f5, c, i, mask)
    a2 = _minv_row(2, f0, f1, f2, f3, f4, f5, c, i, mask)
    a3 = _minv_row(3, f0, f1, f2, f3, f4, f5, c, i, mask)
    a4 = _minv_row(4, f0, f1, f2, f3, f4, f5, c, i, mask)
    a5 = _minv_row(5, f0, f1, f2, f3, f4, f5, c, i, mask)
    if has_current:  # nu_c_dot = -omega x v_c^b, left to right
        a0 = a0 + cy * r
        a0 = a0 - cz * q
        a1 = a1 + cz * p
        a1 = a1 - cx * r
        a2 = a2 + cx * q
        a2 = a2 - cy * p
    return dn, de, dd, dphi, dtheta, dpsi, a0, a1, a2, a3, a4, a5


@_njit
def _current_term(a, plus, minus, has_current):  # type: ignore[no-untyped-def]
    """(a + plus) - minus with a current, else a (the numpy path's two in-place steps)."""
    if has_current:
        a = a + plus
        a = a - minus
    return a


@_njit
def _minv_row(row, f0, f1, f2, f3, f4, f5, c, i, mask):  # type: ignore[no-untyped-def]
    """Row ``row`` of M^-1 times the forces: the kept entries left to right (sim.rigid_body_rhs.matvec)."""
    forces = (f0, f1, f2, f3, f4, f5)
    acc = 0.0
    first = True
    for j in range(6):
        if mask[row, j] != 0:
            term = c[i, _MINV + 6 * row + j] * forces[j]
            if first:
                acc = term
                first = False
            else:
                acc = acc + term
    return acc


@_njit
def _rk4_steps(y, wrenches, current, h, c, mask, flags):  # type: ignore[no-untyped-def]
    """rk4_step_stacked and the yaw wrap, ``len(wrenches)`` times, vehicle by vehicle, in place."""
    n = y.shape[1]
    count = wrenches.shape[0]
    h2 = 0.5 * h
    h6 = h / 6.0
    two_pi = 2.0 * math.pi
    has_current = flags[5] != 0
    for i in range(n):
        s = (y[0, i], y[1, i], y[2, i], y[3, i], y[4, i], y[5, i],
             y[6, i], y[7, i], y[8, i], y[9, i], y[10, i], y[11, i])
        cn = ce = cd = 0.0
        if has_current:
            cn, ce, cd = current[0, i], current[1, i], current[2, i]
        for k in range(count):
            t0, t1, t2 = wrenches[k, i, 0], wrenches[k, i, 1], wrenches[k, i, 2]
            t3, t4, t5 = wrenches[k, i, 3], wrenches[k, i, 4], wrenches[k, i, 5]
            k1 = _rhs(s, t0, t1, t2, t3, t4, t5, cn, ce, cd, c, i, mask, flags)
            st = _stage(k1, h2, s)
            k2 = _rhs(st, t0, t1, t2, t3, t4, t5, cn, ce, cd, c, i, mask, flags)
            st = _stage(k2, h2, s)
            k3 = _rhs(st, t0, t1, t2, t3, t4, t5, cn, ce, cd, c, i, mask, flags)
            st = _stage(k3, h, s)
            k4 = _rhs(st, t0, t1, t2, t3, t4, t5, cn, ce, cd, c, i, mask, flags)
            s = _combine(s, k1, k2, k3, k4, h6)
            yaw = s[5]
            # np.mod(a, b) for b > 0: the remainder, moved into [0, b) when its sign differs (+0.0 for 0)
            rem = np.fmod(math.pi - yaw, two_pi)  # exact: fmod has no rounding
            if rem != 0.0:
                if rem < 0.0:
                    rem = rem + two_pi
            else:
                rem = 0.0
            s = (s[0], s[1], s[2], s[3], s[4], math.pi - rem, s[6], s[7], s[8], s[9], s[10], s[11])
        for j in range(12):
            y[j, i] = s[j]


@_njit
def _stage(k, h, s):  # type: ignore[no-untyped-def]
    """k h + y, component by component (np.multiply then +=)."""
    return (k[0] * h + s[0], k[1] * h + s[1], k[2] * h + s[2], k[3] * h + s[3],
            k[4] * h + s[4], k[5] * h + s[5], k[6] * h + s[6], k[7] * h + s[7],
            k[8] * h + s[8], k[9] * h + s[9], k[10] * h + s[10], k[11] * h + s[11])


@_njit
def _combine(s, k1, k2, k3, k4, h6):  # type: ignore[no-untyped-def]
    """y + dt/6 (k1 + 2 (k2 + k3) + k4) in rk4_step_stacked's order: ((k1 + (k2 + k3) 2) + k4) h6 + y."""
    return (
        (k1[0] + (k2[0] + k3[0]) * 2.0 + k4[0]) * h6 + s[0],
        (k1[1] + (k2[1] + k3[1]) * 2.0 + k4[1]) * h6 + s[1],
        (k1[2] + (k2[2] + k3[2]) * 2.0 + k4[2]) * h6 + s[2],
        (k1[3] + (k2[3] + k3[3]) * 2.0 + k4[3]) * h6 + s[3],
        (k1[4] + (k2[4] + k3[4]) * 2.0 + k4[4]) * h6 + s[4],
        (k1[5] + (k2[5] + k3[5]) * 2.0 + k4[5]) * h6 + s[5],
        (k1[6] + (k2[6] + k3[6]) * 2.0 + k4[6]) * h6 + s[6],
        (k1[7] + (k2[7] + k3[7]) * 2.0 + k4[7]) * h6 + s[7],
        (k1[8] + (k2[8] + k3[8]) * 2.0 + k4[8]) * h6 + s[8],
        (k1[9] + (k2[9] + k3[9]) * 2.0 + k4[9]) * h6 + s[9],
        (k1[10] + (k2[10] + k3[10]) * 2.0 + k4[10]) * h6 + s[10],
        (k1[11] + (k2[11] + k3[11]) * 2.0 + k4[11]) * h6 + s[11],
    )
