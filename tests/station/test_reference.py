import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.config.mission import MissionConfig
from station.reference import MissionPlayer, ReferenceShaper, ShapingLimits, reference_trajectory

DT = 0.02
LIMITS = ShapingLimits(max_velocity=(0.3, 0.3, 0.25, math.radians(30)),
                       max_acceleration=(0.1, 0.1, 0.1, math.radians(20)))


def run(shaper: ReferenceShaper, seconds: float):
    refs = [shaper.update(DT) for _ in range(int(seconds / DT))]
    return (np.array([r.position for r in refs]), np.array([r.velocity for r in refs]),
            np.array([r.acceleration for r in refs]))


def test_depth_step_respects_limits_and_lands_without_overshoot():
    shaper = ReferenceShaper([0, 0, 0, 0], LIMITS)
    shaper.set_target(depth_m=2.0)
    pos, vel, acc = run(shaper, 30)
    assert pos[-1, 2] == pytest.approx(2.0, abs=1e-9)
    assert vel[-1, 2] == 0.0
    assert np.max(pos[:, 2]) <= 2.0 + 1e-6
    assert np.max(np.abs(vel[:, 2])) <= 0.25 + 1e-12
    assert np.max(np.abs(acc[:, 2])) <= 0.1 + 1e-12
    # A trapezoid: 2.5 s ramp, cruise at 0.25 m/s, 2.5 s ramp down: 2 m in about 10.5 s.
    reached = np.argmax(pos[:, 2] >= 2.0 - 1e-9) * DT
    assert 10.0 <= reached <= 11.5


def test_heading_goes_the_short_way_round():
    shaper = ReferenceShaper([0, 0, 0, math.radians(179)], LIMITS)
    shaper.set_target(heading_rad=math.radians(-179))
    pos, _, _ = run(shaper, 10)
    assert pos[-1, 3] == pytest.approx(math.radians(-179), abs=1e-9)
    # never passes through 0: every sample stays within 2 degrees of +-180
    assert np.min(np.abs(pos[:, 3])) >= math.radians(178) - 1e-9
    assert np.all(pos[:, 3] > -math.pi) and np.all(pos[:, 3] <= math.pi)


def test_hold_stops_where_it_can_without_reversing():
    shaper = ReferenceShaper([0, 0, 0, 0], LIMITS)
    shaper.set_target(north_m=10.0)
    run(shaper, 5)
    v_before = shaper._v[0]
    assert v_before > 0.2
    shaper.hold()
    pos, vel, _ = run(shaper, 10)
    assert np.all(vel[:, 0] >= -1e-12)  # decelerates, never comes back
    assert vel[-1, 0] == 0.0
    assert pos[-1, 0] < 10.0


@settings(max_examples=60, deadline=None)
@given(start=st.floats(-50, 50), target=st.floats(-50, 50))
def test_any_step_converges_within_limits(start, target):
    shaper = ReferenceShaper([start, 0, 0, 0], LIMITS)
    shaper.set_target(north_m=target)
    seconds = abs(target - start) / 0.3 + 10
    pos, vel, acc = run(shaper, seconds)
    assert pos[-1, 0] == pytest.approx(target, abs=1e-6)
    assert np.max(np.abs(acc[:, 0])) <= 0.1 + 1e-9
    lo, hi = min(start, target), max(start, target)
    assert np.all(pos[:, 0] >= lo - 1e-3) and np.all(pos[:, 0] <= hi + 1e-3)


def test_mission_applies_steps_at_their_times():
    mission = MissionConfig.model_validate({
        "name": "t", "duration_s": 40, "start": {"depth_m": 1.0},
        "steps": [{"t_s": 0, "depth_m": 1.0}, {"t_s": 5, "north_m": 2.0}, {"t_s": 20, "hold": True}],
    })
    times, ref = reference_trajectory(mission, DT, limits=LIMITS)
    assert ref.position.shape == (len(times), 4)
    assert np.all(ref.position[times < 5.0, 0] == 0.0)
    assert ref.position[-1, 0] == pytest.approx(2.0, abs=1e-9)
    assert np.all(ref.position[:, 2] == 1.0)


def test_mission_player_reports_finished():
    mission = MissionConfig.model_validate({"name": "t", "duration_s": 10,
                                            "steps": [{"t_s": 1, "depth_m": 1.0}]})
    player = MissionPlayer(mission, ReferenceShaper([0, 0, 0, 0], LIMITS))
    player.update(0.0, DT)
    assert not player.finished
    player.update(1.0, DT)
    assert player.finished


def test_hold_at_an_unknown_axis_keeps_its_reference_and_a_later_hold_recovers():
    """A hold taken while the heading is NaN (a clear during a heading fault) must not poison
    the shaper: the heading was unwrapped against the stored one, so one NaN stayed for good."""
    shaper = ReferenceShaper([0.0, 0.0, 1.0, 1.0], LIMITS)
    shaper.hold_at([1.0, 2.0, 3.0, math.nan])
    ref = shaper.update(0.02)
    assert ref.position.tolist() == [1.0, 2.0, 3.0, 1.0]
    shaper.hold_at([1.0, 2.0, 3.0, 0.5])
    assert shaper.update(0.02).position[3] == 0.5
