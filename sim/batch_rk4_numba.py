"""The compiled RK4 steps of :mod:`sim.batch_kernel` (numba, ``cache=True``): imported only
when a 6-DOF batch first steps, as it imports numba. The layout of the constants, flags and
M^-1 mask, and why the bits are the numpy path's, are in :mod:`sim.batch_kernel`.

Units: state [north, east, down (m), roll, pitch, yaw (rad), u, v, w (m/s), p, q, r (rad/s)];
wrench (N, N m); current (m/s, NED); step (s).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from sim.batch_kernel_layout import (
    COL_B_ARM,
    COL_BUOYANCY,
    COL_G_ARM,
    COL_INV_HEIGHT,
    COL_K,
    COL_LIN,
    COL_MASS,
    COL_MINV,
    COL_MUNK,
    COL_QUAD,
    COL_R_G,
    COL_ROT,
    COL_WEIGHT,
    FLAG_ARM_X,
    FLAG_ARM_Y,
    FLAG_ARM_Z,
    FLAG_CURRENT,
    FLAG_DIAGONAL_MINV,
    FLAG_R_G,
    FLAG_SURFACE,
)


def _njit(func):  # type: ignore[no-untyped-def]
    return numba.njit(cache=True, nogil=True)(func)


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
    has_current = flags[FLAG_CURRENT] != 0
    cx = cy = cz = 0.0
    if has_current:
        cx = r11 * cn + r21 * ce + r31 * cd
        cy = r12 * cn + r22 * ce + r32 * cd
        cz = r13 * cn + r23 * ce + r33 * cd
        ur, vr, wr = u - cx, v - cy, w - cz
    else:
        ur, vr, wr = u, v, w
    ku, kv, kw = c[i, COL_K] * ur, c[i, COL_K + 1] * vr, c[i, COL_K + 2] * wr
    c1 = q * kw - r * kv
    c2 = r * ku - p * kw
    c3 = p * kv - q * ku
    c4 = q * r * c[i, COL_ROT] + vr * wr * c[i, COL_MUNK]
    c5 = r * p * c[i, COL_ROT + 1] + wr * ur * c[i, COL_MUNK + 1]
    c6 = p * q * c[i, COL_ROT + 2] + ur * vr * c[i, COL_MUNK + 2]
    if flags[FLAG_R_G] != 0:
        m = c[i, COL_MASS]
        xg, yg, zg = c[i, COL_R_G], c[i, COL_R_G + 1], c[i, COL_R_G + 2]
        wv1, wv2, wv3 = q * wr - r * vr, r * ur - p * wr, p * vr - q * ur
        wg1, wg2, wg3 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg
        c1 = c1 + m * (q * wg3 - r * wg2)
        c2 = c2 + m * (r * wg1 - p * wg3)
        c3 = c3 + m * (p * wg2 - q * wg1)
        c4 = c4 + m * (yg * wv3 - zg * wv2)
        c5 = c5 + m * (zg * wv1 - xg * wv3)
        c6 = c6 + m * (xg * wv2 - yg * wv1)
    buoyancy = c[i, COL_BUOYANCY]
    if flags[FLAG_SURFACE] != 0:
        submerged = 0.5 + down * c[i, COL_INV_HEIGHT]
        if submerged < 0.0:  # np.clip's order: a NaN stays NaN
            submerged = 0.0
        elif submerged > 1.0:
            submerged = 1.0
        buoyancy = buoyancy * submerged
    net = c[i, COL_WEIGHT] - buoyancy
    g1 = net * sth
    neg_net = -net
    g2 = neg_net * r32
    g3 = neg_net * r33
    g4 = g5 = g6 = 0.0
    if flags[FLAG_ARM_Z] != 0:
        mz = c[i, COL_G_ARM + 2] - c[i, COL_B_ARM + 2] * buoyancy
        g4 = mz * r32
        g5 = mz * sth
    if flags[FLAG_ARM_Y] != 0:
        my = c[i, COL_G_ARM + 1] - c[i, COL_B_ARM + 1] * buoyancy
        g4 = g4 - my * r33
        g6 = -my * sth
    if flags[FLAG_ARM_X] != 0:
        mx = c[i, COL_G_ARM] - c[i, COL_B_ARM] * buoyancy
        g5 = g5 + mx * r33
        g6 = g6 - mx * r32
    f0 = t0 - c1 + (abs(ur) * c[i, COL_QUAD] + c[i, COL_LIN]) * ur - g1
    f1 = t1 - c2 + (abs(vr) * c[i, COL_QUAD + 1] + c[i, COL_LIN + 1]) * vr - g2
    f2 = t2 - c3 + (abs(wr) * c[i, COL_QUAD + 2] + c[i, COL_LIN + 2]) * wr - g3
    f3 = t3 - c4 + (abs(p) * c[i, COL_QUAD + 3] + c[i, COL_LIN + 3]) * p - g4
    f4 = t4 - c5 + (abs(q) * c[i, COL_QUAD + 4] + c[i, COL_LIN + 4]) * q - g5
    f5 = t5 - c6 + (abs(r) * c[i, COL_QUAD + 5] + c[i, COL_LIN + 5]) * r - g6
    if flags[FLAG_DIAGONAL_MINV] != 0:  # diagonal M^-1: one product a row (the numpy path's minv_diag * forces)
        return (dn, de, dd, dphi, dtheta, dpsi,
                _current_term(c[i, COL_MINV] * f0, cy * r, cz * q, has_current),
                _current_term(c[i, COL_MINV + 7] * f1, cz * p, cx * r, has_current),
                _current_term(c[i, COL_MINV + 14] * f2, cx * q, cy * p, has_current),
                c[i, COL_MINV + 21] * f3, c[i, COL_MINV + 28] * f4, c[i, COL_MINV + 35] * f5)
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
            term = c[i, COL_MINV + 6 * row + j] * forces[j]
            if first:
                acc = term
                first = False
            else:
                acc = acc + term
    return acc


@_njit
def rk4_steps(y, wrenches, current, h, c, mask, flags):  # type: ignore[no-untyped-def]
    """rk4_step_stacked and the yaw wrap, ``len(wrenches)`` times, vehicle by vehicle, in place."""
    n = y.shape[1]
    count = wrenches.shape[0]
    h2 = 0.5 * h
    h6 = h / 6.0
    two_pi = 2.0 * math.pi
    has_current = flags[FLAG_CURRENT] != 0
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
