"""The pieces: repeated readings, gaps, derivatives, the thruster lag."""

from __future__ import annotations

import numpy as np
import pytest

from sim.thrusters import ThrusterBank
from station.config.vehicle import load_vehicle
from station.identify.data import Series, unique_samples
from station.identify.signals import resample, savgol_runs
from station.identify.thrust import lagged_commands, stale_commands


def test_repeated_readings_are_one_sample():
    t = np.array([0.0, 0.02, 0.02, 0.04, 0.04, 0.04, 0.1])
    s = unique_samples(t, np.arange(7.0))
    assert list(s.t_s) == [0.0, 0.02, 0.04, 0.1]
    assert list(s.values) == [0.0, 1.0, 3.0, 6.0]


def test_a_gap_is_masked_not_interpolated():
    t = np.concatenate((np.arange(0, 2, 0.1), np.arange(3, 5, 0.1)))
    s = Series(t, np.sin(t))
    grid = np.arange(0, 5, 0.05)
    values, ok = resample(s, grid, max_gap_s=0.3)
    assert not ok[(grid > 1.95) & (grid < 3.0)].any()
    assert ok[(grid > 0.1) & (grid < 1.8)].all()
    assert np.isnan(values[~ok]).all()


def test_savgol_derivative_of_a_parabola_is_exact():
    t = np.arange(0, 5, 0.05)
    x = 0.3 * t**2
    (v, a), good = savgol_runs(x, np.ones_like(t, dtype=bool), 11, 3, (1, 2), 0.05)
    assert np.allclose(v[good], 0.6 * t[good]) and np.allclose(a[good], 0.6)
    assert not good[:5].any() and not good[-5:].any()


def test_lag_matches_the_simulator_thrusters():
    p = load_vehicle("bluerov2_heavy").to_params()
    bank = ThrusterBank(p.thrusters, p.thrust_curve, p.allocation_array())
    rng = np.random.default_rng(0)
    tk = np.cumsum(rng.uniform(0.015, 0.025, 200))
    cmds = rng.uniform(-1, 1, (200, p.n_thrusters))
    lag_sim = []
    t = tk[0]
    for k in range(len(tk) - 1):
        bank.set_commands(cmds[k])
        bank.advance(tk[k + 1] - tk[k], 1)
        lag_sim.append(bank.lagged_command)
    ours = lagged_commands(Series(tk - tk[0] + t, cmds), np.ones(p.n_thrusters), 0.15, tk[1:] - tk[0] + t)
    assert np.allclose(ours, np.array(lag_sim), atol=1e-9)


def test_commands_after_a_gap_are_stale():
    tk = np.concatenate((np.arange(0, 2, 0.02), np.arange(4, 6, 0.02)))
    grid = np.arange(0, 6, 0.05)
    stale = stale_commands(Series(tk, np.zeros((len(tk), 1))), grid, 0.3)
    assert stale[(grid > 2.1) & (grid < 4.25)].all()
    assert not stale[(grid > 0.5) & (grid < 1.9)].any()
    assert not stale[(grid > 4.4) & (grid < 5.9)].any()
    assert stale[0] == pytest.approx(False)


def test_tilted_stretches_are_left_out():
    """Beyond 15 degrees of roll the decoupled model does not hold: those points are masked."""
    from station.identify.data import IdentLog
    from station.identify.prepare import GridSettings, prepare

    t = np.arange(0.0, 30.0, 0.02)
    n = len(t)
    roll = np.where((t > 10.0) & (t < 12.0), np.radians(30.0), 0.0)
    attitude = Series(t, np.column_stack([roll, np.zeros(n), 0.1 * np.sin(t), 0.1 * np.cos(t)]))
    dvl = Series(t[::5], np.column_stack([0.2 * np.sin(t[::5])] * 3))
    log = IdentLog("synthetic", Series(t, np.zeros((n, 8))), Series(t[::2], 1.0 + 0.1 * np.sin(t[::2])),
                   attitude, dvl, tuple(f"T{i}" for i in range(8)))
    prep = prepare(log, GridSettings(), hull_height_m=0.25)
    tilted = (prep.t_s > 10.0) & (prep.t_s < 12.0)
    for axis in ("surge", "sway", "heave", "yaw"):
        good = prep.axes[axis].good
        assert not good[tilted].any(), axis
        assert good[(prep.t_s > 3.0) & (prep.t_s < 8.0)].all(), axis
