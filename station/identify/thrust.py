"""Logged thruster commands -> body wrench on the analysis grid, for a trial time constant.

The chain is the simulator's (:mod:`sim.thrusters`) and the vehicle file's: each normalised
command, held from its time stamp until the next, times the thruster's ``reversed`` sign,
goes through a first-order lag of time constant ``tc_s`` (exact for a held command), then
the static thrust curve, then tau = B f. Pure functions.
"""

from __future__ import annotations

import numpy as np

from sim.params import VehicleParams
from station.identify.data import Series


def lagged_commands(commands: Series, signs: np.ndarray, tc_s: float, t_s: np.ndarray) -> np.ndarray:
    """The lagged command (T, n) of each thruster at the grid times ``t_s``, from rest at the
    first command."""
    tc = max(float(tc_s), 1e-4)
    tk = commands.t_s
    target = np.clip(commands.values, -1.0, 1.0) * signs
    lag = np.empty_like(target)
    state = np.zeros(target.shape[1])
    decay = np.exp(-np.diff(tk, prepend=tk[0]) / tc)
    for k in range(len(tk)):
        # state at tk[k]: the previous target held since tk[k-1]
        if k > 0:
            state = target[k - 1] + (state - target[k - 1]) * decay[k]
        lag[k] = state
    idx = np.clip(np.searchsorted(tk, t_s, side="right") - 1, 0, len(tk) - 1)
    elapsed = np.maximum(t_s - tk[idx], 0.0)
    return target[idx] + (lag[idx] - target[idx]) * np.exp(-elapsed / tc)[:, None]


def wrench(commands: Series, vehicle: VehicleParams, tc_s: float, t_s: np.ndarray) -> np.ndarray:
    """Body wrench (T, 6) [X Y Z K M N] (N, N m) at ``t_s`` for thruster time constant ``tc_s``."""
    signs = np.where([t.reversed for t in vehicle.thrusters], -1.0, 1.0)
    lag = lagged_commands(commands, signs, tc_s, t_s)
    thrust = np.interp(lag, vehicle.thrust_curve.command, vehicle.thrust_curve.thrust_n)
    return np.asarray(thrust @ vehicle.allocation_array().T)


def stale_commands(commands: Series, t_s: np.ndarray, max_gap_s: float) -> np.ndarray:
    """True at grid times whose latest command is older than ``max_gap_s`` (a gap in the log:
    what the thrusters did there is unknown), and for ``max_gap_s`` after such a gap."""
    tk = commands.t_s
    k = np.searchsorted(tk, t_s, side="right") - 1
    before = k < 0
    age = np.where(before, np.inf, t_s - tk[np.clip(k, 0, len(tk) - 1)])
    stale = before | (age > max_gap_s) | (t_s > tk[-1] + max_gap_s)
    # after a gap, the lag state is unknown for a while: mask max_gap_s more
    gaps = np.flatnonzero(np.diff(tk) > max_gap_s)
    for g in gaps:
        stale |= (t_s >= tk[g]) & (t_s <= tk[g + 1] + max_gap_s)
    return stale
