"""Outcome monitors (station/outcomes.py) on synthetic signals: each trips on its condition
after its duration with the measured value in the cause, not before, and not on what a
healthy flight looks like (a step response, a short burst of saturation)."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from drivers.messages import Health, Measurement
from station.estimator import Estimator
from station.outcomes import (
    DepthLimit,
    OscillationLimit,
    OutcomeMonitor,
    OutcomeSettings,
    SaturationLimit,
    ShareWindow,
    WindowStats,
)
from station.safety import FailsafeAction, SafetySettings, SafetyState, Supervisor

DT = 0.02


def state(**fields):
    m = Measurement(depth_m=1.0, depth_time_s=0.0, heading_rad=0.0, yaw_rate_rad_s=0.0, attitude_time_s=0.0)
    return replace(Estimator().update(m, 0.0), **fields)


def run(monitor, seconds, make_state=lambda t: state(), e1=lambda t: (0.0, 0.0, 0.0, 0.0), sat=lambda t: False,
        t0=0.0):
    """Feed ``seconds`` of ticks; returns (time, trips) of the first tick that tripped, or None."""
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        trips = monitor.update(t, make_state(t), e1(t), sat(t))
        if trips:
            return t - t0, trips
    return None


def test_attitude_trips_after_its_duration_naming_the_angle():
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    assert run(mon, 2.0, lambda t: state(roll_rad=math.radians(30.0))) is None  # inside the limit
    hit = run(mon, 2.0, lambda t: state(pitch_rad=math.radians(-50.0)))
    assert hit is not None
    t, trips = hit
    assert t == pytest.approx(0.3, abs=DT + 1e-9)
    assert trips == [("attitude: pitch 50.0 deg beyond 35 deg for 0.30 s", "neutral")]


def test_a_short_excursion_does_not_trip():
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    tilt = lambda t: state(roll_rad=math.radians(40.0) if (t % 1.0) < 0.2 else 0.0)  # noqa: E731
    assert run(mon, 5.0, tilt) is None


def test_spin_and_depth():
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    t, trips = run(mon, 3.0, lambda t: state(r_rad_s=math.radians(-200.0)))
    assert t == pytest.approx(1.0, abs=DT + 1e-9)
    assert trips[0] == ("spin: heading rate 200 deg/s beyond 120 deg/s for 1.00 s", "neutral")
    mon = OutcomeMonitor(OutcomeSettings(depth=DepthLimit(max_m=5.0, floor_m=4.0, floor_margin_m=0.5)), DT)
    _, trips = run(mon, 1.0, lambda t: state(depth_m=3.6))
    assert trips[0] == ("depth: 3.60 m within 0.5 m of the floor at 4 m", "surface")
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    _, trips = run(mon, 1.0, lambda t: state(depth_m=6.5))
    assert trips[0] == ("depth: 6.50 m beyond the maximum 5 m", "surface")


def test_tracking_error_per_axis():
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    assert run(mon, 10.0, e1=lambda t: (2.9, -2.9, 0.9, math.radians(80))) is None
    t, trips = run(mon, 10.0, e1=lambda t: (0.0, 0.0, 0.0, math.radians(-100)))
    assert t == pytest.approx(5.0, abs=DT + 1e-9)
    assert trips == [("tracking: yaw error 100.0 deg beyond 90.0 deg for 5 s", "hold_depth")]


def test_the_incidents_limit_cycle_trips_within_a_few_seconds():
    """+-2.5 m surge limit cycle (issue 9, case 3) with a 4 s period: caught in under two periods."""
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    hit = run(mon, 20.0, e1=lambda t: (2.5 * math.sin(2 * math.pi * t / 4.0), 0.0, 0.0, 0.0))
    assert hit is not None
    t, trips = hit
    assert t < 8.0
    cause, action = trips[0]
    assert cause.startswith("oscillation: surge limit cycle, ") and "peak to peak" in cause and action == "neutral"
    ptp = float(cause.split("cycle, ")[1].split(" m")[0])
    assert 2.0 < ptp <= 5.0


def test_a_step_response_with_overshoot_is_not_a_limit_cycle():
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    # a 2 m step error decaying with a 30 % overshoot: crosses zero once or twice
    step = lambda t: (2.0 * math.exp(-t / 3.0) * math.cos(2 * math.pi * t / 8.0), 0, 0, 0)  # noqa: E731
    assert run(mon, 30.0, e1=step) is None
    # ... and a small sustained jitter (inside the peak-to-peak limit) neither
    assert run(mon, 30.0, e1=lambda t: (0.3 * math.sin(2 * math.pi * t), 0, 0, 0)) is None


def test_saturation_share_over_its_window():
    settings = OutcomeSettings(saturation=SaturationLimit(share=0.5, window_s=2.0))
    mon = OutcomeMonitor(settings, DT)
    assert run(mon, 10.0, sat=lambda t: (t % 1.0) < 0.4) is None  # 40 % of the time
    mon.reset()
    t, trips = run(mon, 10.0, sat=lambda t: True)
    assert t == pytest.approx(2.0, abs=2 * DT)  # the window must be full first
    assert trips[0][0] == "saturation: a thruster saturated in 100 % of the last 2 s (limit 50 %)"


def test_warn_is_given_once_and_off_never():
    settings = OutcomeSettings(oscillation=OscillationLimit(action="warn"), saturation=SaturationLimit(action="off"))
    mon = OutcomeMonitor(settings, DT)
    warnings = []
    for k in range(int(20.0 / DT)):
        t = k * DT
        warnings += mon.update(t, state(), (2.5 * math.sin(2 * math.pi * t / 4.0), 0, 0, 0), True)
    assert [a for _, a in warnings] == ["warn"]


def test_instant_problems_block_arming():
    mon = OutcomeMonitor(OutcomeSettings(), DT)
    assert mon.instant_problems(state()) == []
    assert mon.instant_problems(state(roll_rad=math.radians(-60.0), depth_m=7.0)) == [
        "roll -60.0 deg beyond the limit 35 deg", "depth 7.00 m beyond the maximum 5 m"]


def test_window_helpers_keep_their_figures_without_growing():
    w = WindowStats(100, hysteresis=0.1, n_blocks=10)
    for k in range(1000):
        w.add(1.0 if (k // 25) % 2 else -1.0)  # a square wave, period 50 samples
    assert w.peak_to_peak == 2.0 and 3 <= w.crossings <= 5 and w.full
    s = ShareWindow(10)
    for k in range(35):
        s.add(k % 5 == 0)
    assert s.full and s.share == pytest.approx(0.2)


def test_the_most_cautious_action_of_the_causes_wins():
    sup = Supervisor(SafetySettings(failsafe_action=FailsafeAction.HOLD_DEPTH))
    sup.arm(0.0)
    sup.trip(1.0, "tracking: surge error 3.2 m beyond 3.00 m for 5 s", FailsafeAction.HOLD_DEPTH)
    assert sup.state == SafetyState.FAILSAFE and sup.armed  # holding depth
    sup.trip(1.5, "attitude: roll 50.0 deg beyond 35 deg for 0.30 s", FailsafeAction.NEUTRAL)
    assert sup.effective_action == FailsafeAction.NEUTRAL and not sup.armed
    sup.clear_failsafe(2.0)
    assert sup.state == SafetyState.DISARMED
    sup.arm(3.0)
    sup.check(3.5, state(), Health(ok=False, faults=("leak",)), overrun=False)
    assert sup.effective_action == FailsafeAction.HOLD_DEPTH  # the configured action: outcome actions cleared
