"""The metric set over a window, for one run and for a batch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from station.review.evaluate import (
    AXIS_METRICS,
    RUN_METRICS,
    THRUSTER_METRICS,
    MetricSettings,
    RunSignals,
    evaluate,
    tracking_error,
)

RATE_HZ = 50.0


def synthetic(n_runs: int | None = None, duration_s: float = 30.0) -> RunSignals:
    """A north step of 2 m at t = 5 s answered by a first-order lag (tau 1 s), a constant
    depth offset of 0.1 m, a yaw step across +-pi (170 deg -> -170 deg) answered exactly."""
    t = np.arange(0.0, duration_s, 1 / RATE_HZ)
    ref = np.zeros((t.size, 4))
    ref[:, 0] = np.where(t >= 5.0, 2.0, 0.0)
    ref[:, 2] = 1.0
    ref[:, 3] = np.where(t >= 5.0, math.radians(-170.0), math.radians(170.0))
    pos = ref.copy()
    pos[:, 0] = np.where(t >= 5.0, 2.0 * (1 - np.exp(-(t - 5.0))), 0.0)
    pos[:, 2] = 1.1
    force = np.zeros((t.size, 4))
    force[:, 0] = 3.0
    cmd = np.zeros((t.size, 2))
    cmd[:, 1] = 0.2 * np.sin(2 * math.pi * 1.0 * t)
    sat = np.zeros((t.size, 2), dtype=bool)
    sat[t >= 20.0, 0] = True
    if n_runs is None:
        return RunSignals(t, ref, pos, force, cmd, sat, np.asarray(1))
    rep = lambda a: np.repeat(a[:, None], n_runs, axis=1)  # noqa: E731
    return RunSignals(t, ref, rep(pos), rep(force), rep(cmd), rep(sat), np.arange(n_runs))


def test_every_metric_is_present_with_the_batch_shape() -> None:
    ev = evaluate(synthetic(3))
    assert set(ev.axes) == set(AXIS_METRICS)
    assert set(ev.thrusters) == set(THRUSTER_METRICS)
    assert set(ev.run) == set(RUN_METRICS)
    assert all(v.shape == (3, 4) for v in ev.axes.values())
    assert all(v.shape == (3, 2) for v in ev.thrusters.values())
    assert all(v.shape == (3,) for v in ev.run.values())
    np.testing.assert_array_equal(ev.run["failsafe_events"], [0, 1, 2])


def test_known_values_of_the_synthetic_run() -> None:
    sig = synthetic()
    ev = evaluate(sig)
    t_end = sig.t_s[-1]
    # north: IAE of 2 exp(-t) from the step ~ 2 (the tail is negligible)
    assert ev.axes["iae"][0] == pytest.approx(2.0, rel=0.02)
    assert ev.axes["rise_time_s"][0] == pytest.approx(math.log(9.0), abs=0.04)
    assert ev.axes["settling_time_s"][0] == pytest.approx(math.log(50.0), abs=0.04)
    assert ev.axes["overshoot_pct"][0] == 0.0
    # depth: constant 0.1 m offset, no step
    assert ev.axes["iae"][2] == pytest.approx(0.1 * t_end)
    assert ev.axes["steady_state_error"][2] == pytest.approx(0.1)
    assert math.isnan(ev.axes["rise_time_s"][2])
    # yaw: 20 deg step across the wrap, tracked exactly: zero error, instant rise, no overshoot
    assert ev.step_amplitude[3] == pytest.approx(math.radians(20.0))
    assert ev.axes["iae"][3] == pytest.approx(0.0, abs=1e-12)
    assert ev.axes["overshoot_pct"][3] == 0.0
    # effort and chattering
    assert ev.axes["effort"][0] == pytest.approx(9.0 * t_end)
    assert ev.thrusters["command_tv_per_s"][1] == pytest.approx(4 * 0.2 * 1.0, rel=0.01)
    assert ev.thrusters["command_tv_per_s"][0] == 0.0
    assert ev.thrusters["saturation_s"][0] == pytest.approx(t_end - 20.0, abs=0.03)
    assert ev.run["saturation_fraction"] == pytest.approx((t_end - 20.0) / t_end, abs=0.01)
    assert ev.run["diverged"] == 0.0
    assert ev.step_time_s[0] == pytest.approx(5.0 - 1 / RATE_HZ)


def test_window_limits_the_integrals() -> None:
    sig = synthetic()
    ev = evaluate(sig, MetricSettings(start_s=10.0, end_s=20.0))
    assert ev.window == pytest.approx((10.0, 20.0))
    assert ev.axes["iae"][2] == pytest.approx(0.1 * 10.0)
    assert math.isnan(ev.axes["rise_time_s"][0])  # no step inside this window
    with pytest.raises(ValueError, match="window 40..50 s"):
        evaluate(sig, MetricSettings(start_s=40.0, end_s=50.0))


def test_divergence_flags_non_finite_and_large_final_error() -> None:
    sig = synthetic(3)
    pos = sig.position.copy()
    pos[-10:, 1, 0] = np.nan
    pos[:, 2, 2] += 5.0
    ev = evaluate(RunSignals(sig.t_s, sig.reference, pos, sig.force, sig.commands, sig.saturated))
    np.testing.assert_array_equal(ev.run["diverged"], [0.0, 1.0, 1.0])


def test_tracking_error_wraps_heading() -> None:
    ref = np.array([[0.0, 0.0, 0.0, math.radians(179.0)]])
    pos = np.array([[[1.0, 0.0, 0.0, math.radians(-179.0)]]])
    e = tracking_error(ref, pos)
    assert e.shape == (1, 1, 4)
    assert e[0, 0, 3] == pytest.approx(math.radians(2.0))
    assert e[0, 0, 0] == 1.0


def test_chunked_evaluation_equals_one_piece(monkeypatch: pytest.MonkeyPatch) -> None:
    import station.review.evaluate as ev_mod

    sig = synthetic(7)
    rng = np.random.default_rng(5)
    pos = sig.position + 0.01 * rng.standard_normal(sig.position.shape)
    sig = RunSignals(sig.t_s, sig.reference, pos, sig.force, sig.commands, sig.saturated, np.arange(7))
    whole = evaluate(sig)
    monkeypatch.setattr(ev_mod, "CHUNK_RUNS", 3)
    chunked = ev_mod.evaluate(sig)
    for group in ("axes", "thrusters", "run"):
        for key, value in getattr(whole, group).items():
            np.testing.assert_array_equal(getattr(chunked, group)[key], value, err_msg=f"{group}.{key}")


def test_limit_cycles_deadband_split_and_attitude() -> None:
    sig = synthetic()
    t = sig.t_s
    pos = sig.position.copy()
    pos[:, 1] = 0.04 * np.sin(2 * math.pi * 0.5 * t)  # 8 cm peak-to-peak on sway: a limit cycle
    cmd = np.zeros((t.size, 2))
    cmd[:, 0] = np.where(np.arange(t.size) % 2 == 0, 0.07, -0.07)  # dead-band edge flips only
    cmd[:, 1] = 0.2 * np.sin(2 * math.pi * 1.0 * t)
    attitude = np.zeros((t.size, 2))
    attitude[:, 1] = 0.05
    ev = evaluate(RunSignals(t, sig.reference, pos, sig.force, cmd, sig.saturated, attitude=attitude))
    assert ev.axes["limit_cycle_p2p"][1] == pytest.approx(0.08, rel=0.01)
    assert ev.run["limit_cycle"] == 1.0
    assert ev.thrusters["command_tv_free_per_s"][0] == pytest.approx(0.0)
    assert ev.thrusters["command_tv_per_s"][0] == pytest.approx(0.14 * RATE_HZ, rel=0.01)
    assert ev.thrusters["neutral_crossings_per_s"][0] == pytest.approx(RATE_HZ, rel=0.01)
    assert ev.run["chatter_deadband_tv_per_s"] + ev.run["chatter_free_tv_per_s"] == pytest.approx(ev.run["chatter_tv_per_s"])
    assert ev.attitude["max_abs"] == pytest.approx([0.0, 0.05])
    calm = evaluate(RunSignals(t, sig.reference, sig.position, sig.force, cmd, sig.saturated))
    assert calm.run["limit_cycle"] == 0.0 and calm.attitude == {}
