"""The compiled sliding-mode law of :mod:`station.review.batch_law` (numba, ``cache=True``),
imported with numba on a batch's first compiled control step.

One row (vehicle) at a time, axis by axis: :func:`station.control.errors.axis_errors`, the
fuzzy gain (:class:`station.control.smc.FuzzyGain`) or the fixed one,
:func:`station.control.smc.sliding_mode_step` and
:func:`station.control.smc.advance_integral`, each operation as the station's one-vehicle
float path (``_SlidingLaw._update_one``) does it, which its tests hold to the array form's
bits; numba's sin and cos are the C library's, as numpy's are here. np.maximum(a, b) is
``a if a > b or a != a else b`` (a tie gives b), np.minimum likewise: written out so.

Units: position [north, east, depth (m), heading (rad)], velocity [u, v, w (m/s), r (rad/s)],
forces (N, N m), dt (s). The parameter columns are :mod:`station.review.batch_law`'s.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from station.review.batch_law_layout import (
    P_BOUND,
    P_C,
    P_CORIOLIS,
    P_FLOOR,
    P_FUZZY,
    P_INERTIA,
    P_INTEGRATING,
    P_K_MIN,
    P_K_SPAN,
    P_KI,
    P_LIMIT,
    P_LIN,
    P_NEG_BOUND,
    P_NEG_EPS,
    P_NET,
    P_PHI,
    P_QUAD,
    P_SAT,
    P_SLOPE_DE,
    P_SLOPE_E,
)

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def _maximum(a, b):  # type: ignore[no-untyped-def]
    return a if (a > b or a != a) else b


@numba.njit(cache=True, nogil=True)
def _minimum(a, b):  # type: ignore[no-untyped-def]
    return a if (a < b or a != a) else b


@numba.njit(cache=True, nogil=True)
def _sign(x):  # type: ignore[no-untyped-def]
    """np.sign: NaN stays NaN, -0.0 gives 0.0."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    if x == 0.0:
        return 0.0
    return x


@numba.njit(cache=True, nogil=True)
def _fuzzy(e, de, rules):  # type: ignore[no-untyped-def]
    """adapt_saturated_floats of one (e, de) pair within [-1, 1]: k_norm in [0, 1] (NaN stays)."""
    position = (e - -1.0) / 0.5
    i = min(int(position) if position > 0.0 else 0, 3)
    t_e = position - i
    position = (de - -1.0) / 0.5
    j = min(int(position) if position > 0.0 else 0, 3)
    t_de = position - j
    cell = i * 5 + j
    low = rules[cell]
    low = low + (rules[cell + 1] - low) * t_de
    high = rules[cell + 5]
    high = high + (rules[cell + 5 + 1] - high) * t_de
    k = low + (high - low) * t_e
    if k != k:
        return k
    return 0.0 if k < 0.0 else (1.0 if k > 1.0 else k)


@numba.njit(cache=True, nogil=True)
def law_step(position, velocity, ref_position, ref_velocity, ref_acceleration, dt,  # type: ignore[no-untyped-def]
             params, rules, integral, e1_out, e2_out, s_out, k_out, u_out, force_out):
    """The law for every row of ``position``/``velocity`` (N, 4) against the reference (4,):
    fills e1, e2, s, k, u, force (N, 4) and advances ``integral`` (N, 4) in place."""
    n = position.shape[0]
    rn, re, rd, rpsi = ref_position[0], ref_position[1], ref_position[2], ref_position[3]
    vn, ve, vd, vpsi = ref_velocity[0], ref_velocity[1], ref_velocity[2], ref_velocity[3]
    an, ae, ad, apsi = ref_acceleration[0], ref_acceleration[1], ref_acceleration[2], ref_acceleration[3]
    e1 = np.empty(4)
    e2 = np.empty(4)
    xdd = np.empty(4)
    fv = np.empty(4)
    for row in range(n):
        p = params[row]
        psi = position[row, 3]
        c, s_ = math.cos(psi), math.sin(psi)
        # axis_errors: the difference first, then rotated by R(psi)^T, the heading wrapped
        north, east = position[row, 0] - rn, position[row, 1] - re
        e1[0] = c * north + s_ * east
        e1[1] = c * east - s_ * north
        e1[2] = position[row, 2] - rd
        remainder = np.fmod(math.pi - (psi - rpsi), _TWO_PI)  # np.mod(x, 2 pi): fmod is exact
        if remainder != 0.0:
            if remainder < 0.0:
                remainder = remainder + _TWO_PI
        else:
            remainder = 0.0
        wrapped = math.pi - remainder
        e1[3] = wrapped + (_TWO_PI if wrapped <= -math.pi else 0.0)
        u0, u1, u2, u3 = velocity[row, 0], velocity[row, 1], velocity[row, 2], velocity[row, 3]
        e2[0] = u0 - (c * vn + s_ * ve)
        e2[1] = u1 - (c * ve - s_ * vn)
        e2[2] = u2 - vd
        e2[3] = u3 - vpsi
        xdd[0] = c * an + s_ * ae
        xdd[1] = c * ae - s_ * an
        xdd[2] = ad
        xdd[3] = apsi
        # alpha's F_vis: lin v + quad v |v|, the net weight on heave, the Coriolis and Munk terms
        vel = (u0, u1, u2, u3)
        for a in range(4):
            fv[a] = p[P_LIN + a] * vel[a] + p[P_QUAD + a] * vel[a] * abs(vel[a])
        if p[P_NET] != 0.0:
            fv[2] = fv[2] + p[P_NET]
        if p[P_CORIOLIS] != 0.0:
            eu, ev = p[P_INERTIA], p[P_INERTIA + 1]
            fv[0] = fv[0] + ev * u1 * u3
            fv[1] = fv[1] - eu * u0 * u3
            fv[3] = fv[3] - (ev - eu) * u0 * u1
        integrating = p[P_INTEGRATING] != 0.0
        for a in range(4):
            if p[P_FUZZY] != 0.0:  # FuzzyGain.gain: both inputs clipped to +-1, the adapter, k
                x = p[P_SLOPE_E + a] * e1[a]
                x = -1.0 if x < -1.0 else x
                x_e = 1.0 if x > 1.0 else x
                x = p[P_SLOPE_DE + a] * e2[a]
                x = -1.0 if x < -1.0 else x
                x_de = 1.0 if x > 1.0 else x
                k = p[P_K_MIN + a] + p[P_K_SPAN + a] * _fuzzy(x_e, x_de, rules)
            else:
                k = p[P_K_MIN + a]  # SMC: the fixed gain
            s = p[P_C + a] * e1[a] + e2[a]
            if p[P_SAT + a] != 0.0:
                sw = s / p[P_PHI + a]
                sw = -1.0 if sw < -1.0 else sw
                sw = 1.0 if sw > 1.0 else sw
            else:
                sw = _sign(s)
            reaching = p[P_NEG_EPS + a] * sw - k * s
            z = integral[row, a]
            if integrating:
                reaching = reaching - p[P_KI + a] * z
            inertia = p[P_INERTIA + a]
            u = (xdd[a] - fv[a] / inertia) + reaching - p[P_C + a] * e2[a]
            f = inertia * u
            floor, limit = p[P_FLOOR + a], p[P_LIMIT + a]
            f = f if (f > floor or f != f) else floor
            f = f if (f < limit or f != f) else limit
            e1_out[row, a] = e1[a]
            e2_out[row, a] = e2[a]
            s_out[row, a] = s
            k_out[row, a] = k
            u_out[row, a] = f / inertia
            force_out[row, a] = f
            if integrating:  # advance_integral
                winding = (f >= limit or f <= floor) and _sign(f) == -_sign(s)
                candidate = z if winding else z + s * dt
                candidate = candidate if math.isfinite(candidate) else 0.0
                candidate = candidate if candidate > p[P_NEG_BOUND + a] else p[P_NEG_BOUND + a]
                integral[row, a] = candidate if candidate < p[P_BOUND + a] else p[P_BOUND + a]

