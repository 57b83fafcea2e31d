"""The compiled thrust chain of :mod:`station.review.batch_chain` (numba, ``cache=True``):
the trip latch, the leveller, the allocator and the inverse thrust curve for every row of a
batch in one loop, imported with numba on the first compiled step.

Each operation is the station's array form's (station.control.level.level_moments,
station.allocation.Allocator.allocate, station.thruster_map.ThrusterMap.normalised without
hysteresis, np.interp's C loop) on the same operands in the same order; the row products
are einsum's, which sums j = 0, 1, ... onto a zero; np.maximum(a, b) is ``a if a > b or
a != a else b`` (a tie gives b), np.minimum likewise; np.min propagates NaN.

Units: forces (N, N m), attitude [roll, pitch (rad), roll rate, pitch rate (rad/s)],
thrust (N), commands normalised in [-1, 1].
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _maximum(a, b):  # type: ignore[no-untyped-def]
    return a if (a > b or a != a) else b


@numba.njit(cache=True, nogil=True)
def _minimum(a, b):  # type: ignore[no-untyped-def]
    return a if (a < b or a != a) else b


@numba.njit(cache=True, nogil=True, inline="always")  # inlined: a call passes each array as 7 arguments
def _feasible_scale(base, step, lo, hi):  # type: ignore[no-untyped-def]
    """station.allocation._feasible_scale for one row: the largest a in [0, 1] keeping
    lo <= base + a step <= hi (a thruster that does not move never binds)."""
    smallest = math.inf
    nan = False
    for i in range(base.shape[0]):
        bound = (hi[i] if step[i] > 0.0 else lo[i]) - base[i]
        room = bound / step[i] if step[i] != 0.0 else math.inf
        if room != room:
            nan = True
        elif room < smallest:
            smallest = room
    if nan:
        smallest = math.nan
    return _minimum(_maximum(smallest, 0.0), 1.0)


@numba.njit(cache=True, nogil=True, inline="always")  # inlined: a call passes each array as 7 arguments
def _interp(x, xp, fp, slopes):  # type: ignore[no-untyped-def]
    """np.interp of one value (numpy's C loop: the end values outside, a point's own value
    on it, the other end's formula where the first gives NaN)."""
    if x != x:
        return x
    last = xp.shape[0] - 1
    if x > xp[last]:
        return fp[last]
    if x < xp[0]:
        return fp[0]
    # the largest j with xp[j] <= x (numpy's search finds the same): the table points at or
    # below x, counted; a short table's count vectorises and has no branch to mispredict,
    # where a bisection's steps, at random sides of each point, mostly were
    count = 0
    for m in range(last + 1):
        count += 1 if xp[m] <= x else 0
    j = count - 1
    if j == last or xp[j] == x:
        return fp[j]
    value = slopes[j] * (x - xp[j]) + fp[j]
    if value != value:
        value = slopes[j] * (x - xp[j + 1]) + fp[j + 1]
        if value != value and fp[j] == fp[j + 1]:
            value = fp[j]
    return value


@numba.njit(cache=True, nogil=True)
def chain_step(force, attitude, tripped, level, level_on, rows, pinv_t, group_rows, group_sizes,  # type: ignore[no-untyped-def]
               group_blocks, lo, hi, lo_at, hi_at, bias, has_bias, inverse_thrust, inverse_command, slopes, sign,
               force_out, commands, saturated):
    """For every row: latch ``tripped`` on a non-finite force, the latched force into
    ``force_out`` (N, 4), the wrench with the leveller's moments, its allocation, and the
    normalised commands (N, n) and saturation flags (N, n) of the result."""
    n_rows = force.shape[0]
    n = lo.shape[0]
    tau = np.zeros(6)
    thrust = np.empty(n)
    step = np.empty(n)
    roll_kp, roll_kd, pitch_kp, pitch_kd, limit = level[0], level[1], level[2], level[3], level[4]
    for r in range(n_rows):
        for a in range(4):
            if not math.isfinite(force[r, a]):
                tripped[r] = True
        t = tripped[r]
        for a in range(4):
            force_out[r, a] = 0.0 if t else force[r, a]
        tau[0], tau[1], tau[2], tau[5] = force_out[r, 0], force_out[r, 1], force_out[r, 2], force_out[r, 3]
        if level_on:  # level_moments: -kp angle - kd rate, clipped to the moment limit
            k = -roll_kp * attitude[r, 0] - roll_kd * attitude[r, 2]
            m = -pitch_kp * attitude[r, 1] - pitch_kd * attitude[r, 3]
            tau[3] = 0.0 if t else _minimum(_maximum(k, -limit), limit)
            tau[4] = 0.0 if t else _minimum(_maximum(m, -limit), limit)
        # Allocator.allocate: B_w^+ tau, scaled group by group where it is infeasible
        feasible = True
        for i in range(n):
            acc = 0.0
            for j in range(rows.shape[0]):
                acc = acc + tau[rows[j]] * pinv_t[j, i]
            thrust[i] = acc
            if not (thrust[i] <= hi[i] and thrust[i] >= lo[i]):
                feasible = False
        if not feasible:
            for i in range(n):
                thrust[i] = 0.0
            for g in range(group_sizes.shape[0]):
                for i in range(n):
                    acc = 0.0
                    for j in range(group_sizes[g]):
                        acc = acc + tau[group_rows[g, j]] * group_blocks[g, j, i]
                    step[i] = acc
                factor = _feasible_scale(thrust, step, lo, hi)
                for i in range(n):
                    thrust[i] = _minimum(_maximum(thrust[i] + factor * step[i], lo[i]), hi[i])
        if has_bias:
            room = _feasible_scale(thrust, bias, lo, hi)
            for i in range(n):
                thrust[i] = thrust[i] + room * bias[i]
        for i in range(n):
            saturated[r, i] = thrust[i] >= hi_at[i] or thrust[i] <= lo_at[i]
            # ThrusterMap.normalised: exactly 0 at zero thrust, a tripped row neutral
            if thrust[i] == 0.0 or t:
                commands[r, i] = 0.0
            else:
                commands[r, i] = sign[i] * _interp(thrust[i], inverse_thrust, inverse_command, slopes)
