"""The sensor plausibility checks alone (station/sensor_checks.py): spikes and jumps rejected and
the last good sample held, a persistent rejection or a frozen value a cause naming the value; the
estimator's use of them; the [safety.sensors] section."""

from __future__ import annotations

import math

import pytest

from drivers.messages import Measurement
from station.config.base import ConfigError, validate_data
from station.config.station import SafetySection
from station.estimator import Estimator, EstimatorSettings
from station.safety import SafetySettings, SafetyState, Supervisor
from station.sensor_checks import SensorChecks, SensorCheckSettings, step_size


def test_step_size_wraps_angles_and_takes_the_largest_component():
    assert step_size((math.radians(179.0),), (math.radians(-179.0),), angle=True) == pytest.approx(math.radians(2.0))
    assert step_size((0.1, 0.0, 0.0), (0.1, -0.5, 0.2)) == pytest.approx(0.5)


def feed(check, values, t0=0.0, dt=0.05, driven=True):
    return [check.check((v,), t0 + i * dt, driven) for i, v in enumerate(values)]


@pytest.mark.parametrize(("dt", "step", "accepted"), [
    (0.05, 0.14, True), (0.05, 0.16, False),  # 2 m/s * 0.05 s + 0.05 m = 0.15 m
    (1.0, 2.04, True), (1.0, 2.06, False),  # after a gap the band grows with all of it: 2.05 m
])
def test_a_depth_step_is_judged_against_rate_times_time_plus_tolerance(dt, step, accepted):
    checks = SensorChecks()  # defaults: max_depth_rate_m_s 2.0, depth_tolerance_m 0.05
    assert checks.depth.check((1.0,), 0.0, True)
    assert checks.depth.check((1.0 + step,), dt, True) is accepted


def test_within_a_run_of_rejections_the_band_stops_growing_after_persist_s():
    """A lasting offset is not let in as time passes: the band's time is capped at the first
    rejection's plus persist_s (0.2 s): at most 2 m/s * 0.25 s + 0.05 m = 0.55 m, so a 0.6 m
    offset is still refused 10 s later (uncapped, the band would pass it after 0.28 s)."""
    checks = SensorChecks(SensorCheckSettings(persist_s=0.2))
    assert checks.depth.check((1.0,), 0.0, True)
    for i in range(1, 201):
        assert not checks.depth.check((1.6,), i * 0.05, True), i


def test_a_single_depth_spike_is_rejected_and_no_cause():
    checks = SensorChecks()
    accepted = feed(checks.depth, [1.00, 1.01, 6.0, 1.02, 1.03])
    assert accepted == [True, True, False, True, True]
    assert checks.causes() == ()
    events = checks.drain_events()
    assert len(events) == 1 and events[0][2].startswith("depth sample rejected: 6.000 m, a step of 4.99 m")
    assert "holding 1.010 m" in events[0][2]


def test_a_lasting_depth_spike_is_a_cause_with_the_measured_value_after_persist_s():
    checks = SensorChecks(SensorCheckSettings(persist_s=0.2))
    feed(checks.depth, [1.0, 1.0 + 1e-3])
    results = [checks.depth.check((4.0,), 0.05 + 0.05 * k, True) for k in range(1, 7)]
    assert results == [False] * 6
    (cause,) = checks.causes()
    assert cause.startswith("depth_spike: 4.000 m, a step of 3 m") and "rejected for 0.25 s (6 samples)" in cause
    assert checks.depth.check((1.01,), 0.4, True)  # back within limits: the cause clears
    assert checks.causes() == ()
    assert any("accepted again" in text for _, _, text in checks.drain_events())


def test_a_heading_jump_beyond_the_max_yaw_rate_is_a_cause_and_a_fast_turn_is_not():
    checks = SensorChecks(SensorCheckSettings(max_yaw_rate_deg_s=120.0, heading_tolerance_deg=3.0, persist_s=0.2))
    dt = 0.02
    # a turn at 100 deg/s across +-180: accepted all the way
    headings = [math.radians(170.0 + 100.0 * dt * k) for k in range(30)]
    assert all(checks.heading.check((math.remainder(h, 2 * math.pi),), k * dt, True) for k, h in enumerate(headings))
    assert checks.causes() == ()
    # then a 45 deg step that stays: rejected, a cause after 0.2 s
    base = math.remainder(headings[-1], 2 * math.pi)
    t = 30 * dt
    out = [checks.heading.check((math.remainder(base + math.radians(45.0), 2 * math.pi),), t + k * dt, True)
           for k in range(12)]
    assert not any(out)
    assert checks.causes()[0].startswith("heading_jump: ")
    assert "at most 29.4 deg at 120 deg/s" in checks.causes()[0]  # (0.02 s + persist_s) x 120 deg/s + 3 deg


def test_after_a_gap_the_vehicle_may_have_moved_that_far():
    """A link stall of 1 s during a 60 deg/s turn: the first sample after it is 60 deg on, and
    accepted (not locked out as a jump)."""
    checks = SensorChecks()
    rate = math.radians(60.0)
    for k in range(10):
        assert checks.heading.check((rate * 0.02 * k,), 0.02 * k, True)
    t = 0.18 + 1.0
    assert all(checks.heading.check((rate * (t + 0.02 * k),), t + 0.02 * k, True) for k in range(10))
    assert checks.causes() == () and checks.drain_events() == []


def test_dvl_velocity_step_beyond_max_acceleration():
    checks = SensorChecks(SensorCheckSettings(max_acceleration_m_s2=5.0, dvl_tolerance_m_s=0.1))
    assert checks.dvl.check((0.2, 0.0, 0.0), 0.0, True)
    assert checks.dvl.check((0.6, 0.0, 0.0), 0.1, True)  # 0.4 m/s in 0.1 s: within 0.6
    assert not checks.dvl.check((0.6, 3.0, 0.0), 0.2, True)  # sway jumps 3 m/s


def test_frozen_needs_the_time_the_samples_and_a_driven_vehicle():
    s = SensorCheckSettings(frozen_s=1.0, frozen_min_samples=5)
    checks = SensorChecks(s)
    feed(checks.depth, [2.0] * 40, dt=0.05, driven=False)  # on deck, not driven: never frozen
    assert checks.causes() == ()
    feed(checks.depth, [2.0] * 20, t0=2.0, dt=0.05)  # 0.95 s: not yet
    assert checks.causes() == ()
    checks.depth.check((2.0,), 3.0, True)
    (cause,) = checks.causes()
    assert cause == "depth_frozen: 2.000 m unchanged over 21 samples, 1.00 s of them commanded to move (limit 1 s)"
    checks.depth.check((2.001,), 3.05, True)  # it moves again
    assert checks.causes() == ()
    slow = SensorChecks(SensorCheckSettings(frozen_s=1.0, frozen_min_samples=5))
    feed(slow.depth, [2.0] * 4, dt=1.0)  # a slow sensor: four samples over 3 s are not enough
    assert slow.causes() == ()
    idle = SensorChecks(SensorCheckSettings(frozen_s=1.0))
    for k in range(100):  # driven, but no force on the axis (a quantised sensor at rest repeats)
        idle.depth.check((2.0,), k * 0.05, True, commanded=False)
    assert idle.causes() == ()
    for k in range(100, 121):  # now pushed to move: 1 s of it
        idle.depth.check((2.0,), k * 0.05, True, commanded=True)
    assert idle.causes() and "1.05 s of them commanded" in idle.causes()[0]


def test_noise_is_never_frozen_nor_rejected():
    import random

    rng = random.Random(1)
    checks = SensorChecks()
    for k in range(2000):
        t = k * 0.05
        assert checks.depth.check((2.0 + 0.003 * rng.gauss(0, 1),), t, True)
        assert checks.heading.check((0.5 + 0.01 * rng.gauss(0, 1),), t, True)
        assert checks.dvl.check((0.3 + 0.001 * rng.gauss(0, 1), 0.0, 0.0), t, True)
    assert checks.causes() == () and checks.drain_events() == []


def test_many_rejections_are_reported_once_a_second_not_one_event_each():
    checks = SensorChecks(SensorCheckSettings(persist_s=100.0, frozen_s=0.0))
    checks.depth.check((1.0,), 0.0, True)
    for k in range(1, 61):  # 3 s of a spiking depth at 20 Hz
        checks.depth.check((9.0,), 0.05 * k, True)
    texts = [text for _, _, text in checks.drain_events()]
    assert len(texts) == 3 and all(t.startswith("depth sample rejected") for t in texts)
    assert "(19 more since the last report)" in texts[1]


def test_the_estimator_holds_the_last_good_depth_and_its_age_grows():
    est = Estimator(EstimatorSettings())
    est.driven = True
    for k in range(10):
        t = 0.05 * k
        s = est.update(Measurement(depth_m=1.0, depth_time_s=t, heading_rad=0.0, attitude_time_s=t,
                                   yaw_rate_rad_s=0.0), t)
    spiked = est.update(Measurement(depth_m=5.0, depth_time_s=0.5, heading_rad=0.0, attitude_time_s=0.5,
                                    yaw_rate_rad_s=0.0), 0.5)
    assert spiked.depth_m == 1.0 and spiked.depth_age_s == pytest.approx(0.05)
    later = est.update(Measurement(depth_m=5.0, depth_time_s=0.5, heading_rad=0.0, attitude_time_s=0.5,
                                   yaw_rate_rad_s=0.0), 0.52)  # no new sample: still held
    assert later.depth_m == 1.0 and s.depth_m == 1.0
    for k in range(11, 20):
        t = 0.05 * k
        st = est.update(Measurement(depth_m=5.0, depth_time_s=t, heading_rad=0.0, attitude_time_s=t,
                                    yaw_rate_rad_s=0.0), t)
    assert st.depth_m == 1.0 and st.depth_age_s > 0.4
    assert st.sensor_causes and st.sensor_causes[0].startswith("depth_spike: 5.000 m")
    sup = Supervisor(SafetySettings())
    sup.arm(0.0)
    causes = sup.check(1.0, st, _healthy(), overrun=False)
    assert any(c.startswith("depth_spike") for c in causes)
    assert sup.state == SafetyState.FAILSAFE and sup.effective_action.value == "neutral"


def test_dvl_causes_are_a_failsafe_only_with_require_dvl():
    from dataclasses import replace

    from station.estimator import EstimatedState

    state = EstimatedState(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, False, False, "dvl")
    state = replace(state, sensor_causes=("dvl_spike: (0.2, 3.0, 0.0) m/s ...",))
    plain, strict = Supervisor(SafetySettings()), Supervisor(SafetySettings(require_dvl=True))
    for sup in (plain, strict):
        sup.arm(0.0)
    assert plain.check(1.0, state, _healthy(), overrun=False) == ()
    assert strict.check(1.0, state, _healthy(), overrun=False)[0].startswith("dvl_spike")
    assert strict.effective_action.value == "hold_depth"  # depth and heading are still good


def _healthy():
    from drivers.messages import Health

    return Health()


def test_the_safety_section_takes_the_sensor_limits_with_units_in_their_names():
    section = validate_data(SafetySection, {"sensors": {"max_depth_rate_m_s": 1.0, "frozen_s": 0.0}}, "s.toml")
    assert section.sensors.settings().max_depth_rate_m_s == 1.0
    with pytest.raises(ConfigError) as err:
        validate_data(SafetySection, {"sensors": {"max_yaw_rate": 90}}, "s.toml")
    assert "sensors.max_yaw_rate" in str(err.value)
    with pytest.raises(ConfigError):
        validate_data(SafetySection, {"sensors": {"persist_s": 0}}, "s.toml")
