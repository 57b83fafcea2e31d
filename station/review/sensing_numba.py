"""The compiled arithmetic of :class:`station.review.sensing.BatchSensing` (numba,
``cache=True``), imported with numba on the first compiled tick.

BatchSensing keeps its schedule (which sample arrives at which tick), its history of true
states and its noise draws in Python; each arriving sample and the estimator's rules are
these loops over the rows, updating BatchSensing's (N,) state arrays in place. Every
operation is the numpy form's on the same operands in the same order (np.where's chosen
branch; ``x + 0.0`` where numpy adds a masked 0.0); exp, sin, cos and fmod are the C
library's, as numpy's float64 ones are on this machine (tests/station/review/
test_sensing_compiled.py holds both forms equal to the last bit).

The draws ``r`` (N, 11) are BatchSensing's: normals 0 depth, 1-4 roll, pitch, heading, yaw
rate, 5-7 DVL u, v, w; uniforms 8 depth, 9 AHRS, 10 DVL dropout.

Units: depth (m), angles (rad), rates (rad/s), velocities (m/s), times (s).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _wrap(x):  # type: ignore[no-untyped-def]
    """pi - np.mod(pi - x, 2 pi): the remainder (exact) moved into [0, 2 pi) when negative."""
    two_pi = 2.0 * math.pi
    remainder = np.fmod(math.pi - x, two_pi)
    if remainder != 0.0:
        if remainder < 0.0:
            remainder = remainder + two_pi
    else:
        remainder = 0.0
    return math.pi - remainder


@numba.njit(cache=True, nogil=True)
def depth_sample(e, r, t_s, on, bias, sd, drop, rate_coefficient, depth, depth_time,  # type: ignore[no-untyped-def]
                 depth_prev, depth_prev_time, w_depth):
    """A depth sample of the true states ``e`` (N, 6) with draws ``r`` arrives (column 8:
    the dropout's uniform): the held depth, its time, and the low-passed depth rate."""
    for i in range(e.shape[0]):
        got = r[i, 8] >= drop
        value = e[i, 2] + on * (bias + sd * r[i, 0])
        span = t_s - depth_prev_time[i]
        if got and span > 0:
            raw = (value - depth_prev[i]) / span
            alpha = 1.0 - math.exp(rate_coefficient * span)
            w_depth[i] = w_depth[i] + alpha * (raw - w_depth[i])
            depth_prev[i] = value
            depth_prev_time[i] = t_s
        if got:
            depth[i] = value
            depth_time[i] = t_s


@numba.njit(cache=True, nogil=True)
def ahrs_sample(e, v, r, t_s, on, attitude_sd, heading_bias, heading_sd, rate_bias, rate_sd, drop,  # type: ignore[no-untyped-def]
                rate_coefficient, roll, pitch, heading, yaw_rate, ahrs_time, roll_prev, pitch_prev, prev_time,
                roll_rate, pitch_rate):
    """An AHRS sample arrives (draw columns 1-4, the dropout's uniform 9): the held attitude,
    heading and yaw rate, and the low-passed roll and pitch rates."""
    on_sd = on * attitude_sd
    for i in range(e.shape[0]):
        got = r[i, 9] >= drop
        roll_i = e[i, 3] + on_sd * r[i, 1]
        pitch_i = e[i, 4] + on_sd * r[i, 2]
        span = t_s - prev_time[i]
        if got and span > 0:
            alpha = 1.0 - math.exp(rate_coefficient * span)
            roll_rate[i] = roll_rate[i] + alpha * ((roll_i - roll_prev[i]) / span - roll_rate[i])
            pitch_rate[i] = pitch_rate[i] + alpha * ((pitch_i - pitch_prev[i]) / span - pitch_rate[i])
            roll_prev[i] = roll_i
            pitch_prev[i] = pitch_i
            prev_time[i] = t_s
        if got:
            roll[i] = roll_i
            pitch[i] = pitch_i
            heading[i] = _wrap(e[i, 5] + on * (heading_bias + heading_sd * r[i, 3]))
            yaw_rate[i] = v[i, 5] + on * (rate_bias + rate_sd * r[i, 4])
            ahrs_time[i] = t_s


@numba.njit(cache=True, nogil=True)
def dvl_sample(e, v, r, t_s, on, noise, gap, water_depth, min_depth, min_altitude, max_altitude, drop, bias, sd,  # type: ignore[no-untyped-def]
               dvl_valid, dvl_time, dvl_uvw, dvl_valid_time):
    """A DVL report arrives (draw columns 5-7, the dropout's uniform 10; ``gap``: inside the
    periodic cycling gap): validity, the held bottom velocity and the last valid time."""
    for i in range(e.shape[0]):
        altitude = water_depth - e[i, 2]
        valid = e[i, 2] >= min_depth and altitude >= min_altitude and altitude <= max_altitude
        if noise:
            valid = valid and r[i, 10] >= drop
            if gap:
                valid = False
        dvl_valid[i] = valid
        dvl_time[i] = t_s
        if valid:
            for c in range(3):
                dvl_uvw[i, c] = v[i, c] + on * (bias + sd * r[i, 5 + c])
            dvl_valid_time[i] = t_s


@numba.njit(cache=True, nogil=True)
def estimate(now, moving, dt, decay, dvl_stale_s, attitude_stale_s, dvl_valid_time, ahrs_time, dvl_uvw,  # type: ignore[no-untyped-def]
             w_depth, roll, pitch, heading, yaw_rate, roll_rate, pitch_rate, depth, north, east, u, v,
             position, velocity, attitude):
    """The estimator's rules (station.estimator) for tick ``now`` (s): the body velocity from
    the DVL while fresh, else decaying; north/east dead reckoned while the DVL and the
    attitude are fresh (``moving``: not on the first tick); heave from the DVL or the depth
    rate. Fills position, velocity, attitude (N, 4)."""
    for i in range(north.shape[0]):
        dvl_stale = now - dvl_valid_time[i] > dvl_stale_s
        heading_stale = now - ahrs_time[i] > attitude_stale_s
        if moving:
            u[i] = u[i] * decay if dvl_stale else dvl_uvw[i, 0]
            v[i] = v[i] * decay if dvl_stale else dvl_uvw[i, 1]
            # body_to_horizontal: a non-finite roll or pitch counts as level
            phi = roll[i] if math.isfinite(roll[i]) else 0.0
            theta = pitch[i] if math.isfinite(pitch[i]) else 0.0
            cf, sf = math.cos(phi), math.sin(phi)
            ct, st = math.cos(theta), math.sin(theta)
            cp, sp = math.cos(heading[i]), math.sin(heading[i])
            w = dvl_uvw[i, 2]
            d_north = cp * ct * u[i] + (cp * st * sf - sp * cf) * v[i] + (cp * st * cf + sp * sf) * w
            d_east = sp * ct * u[i] + (sp * st * sf + cp * cf) * v[i] + (sp * st * cf - cp * sf) * w
            move = not dvl_stale and not heading_stale
            north[i] = north[i] + (d_north * dt if move else 0.0)
            east[i] = east[i] + (d_east * dt if move else 0.0)
        position[i, 0], position[i, 1], position[i, 2], position[i, 3] = north[i], east[i], depth[i], heading[i]
        velocity[i, 0], velocity[i, 1] = u[i], v[i]
        velocity[i, 2] = w_depth[i] if dvl_stale else dvl_uvw[i, 2]
        velocity[i, 3] = yaw_rate[i]
        attitude[i, 0], attitude[i, 1], attitude[i, 2], attitude[i, 3] = roll[i], pitch[i], roll_rate[i], pitch_rate[i]
