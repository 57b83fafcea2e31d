"""Pitch authority of the shipped vehicle files (station.review.pitch)."""

from __future__ import annotations

import math

import pytest

from station.config.mission import load_mission
from station.config.shaping import ShapingSection
from station.config.vehicle import load_vehicle
from station.review.pitch import pitch_authority
from station.review.results import slow_mission


def test_the_six_thruster_bluerov2_has_no_pitch_authority_and_a_critical_speed() -> None:
    six = pitch_authority(load_vehicle("bluerov2").to_params())
    assert six.rank == 5 and not six.pitch_independent
    assert six.surge_pitch_arm_m == pytest.approx(0.085)  # horizontals 8.5 cm below the centre
    assert six.restoring_n_m_rad == pytest.approx(0.02 * 112.8)
    assert six.munk_n_m_rad_per_m2s2 == pytest.approx(14.57 - 5.5)
    assert six.critical_speed_m_s == pytest.approx(math.sqrt(0.02 * 112.8 / (14.57 - 5.5)))
    assert "rank 5" in six.describe("bluerov2")


@pytest.mark.parametrize("name", ["bluerov2_heavy", "bluerov2_heavy_wu2018"])
def test_the_heavy_files_have_pitch_authority(name: str) -> None:
    heavy = pitch_authority(load_vehicle(name).to_params())
    assert heavy.rank == 6 and heavy.pitch_independent


def test_slow_mission_limits_the_horizontal_reference_speed() -> None:
    slow = slow_mission(load_mission("paper_northbound"), 0.3)
    assert slow.shaping is not None
    assert slow.shaping.north.max_velocity == 0.3 and slow.shaping.east.max_velocity == 0.3


def test_slow_mission_of_a_mission_without_its_own_limits() -> None:
    """A mission with no [shaping] (the station's limits) gets the default limits, the speed
    capped: not a TypeError on the missing table."""
    plain = load_mission("paper_northbound").model_copy(update={"shaping": None})
    slow = slow_mission(plain, 0.2)
    assert slow.shaping is not None
    assert slow.shaping.north.max_velocity == 0.2 and slow.shaping.east.max_velocity == 0.2
    assert slow.shaping.depth == ShapingSection().depth and slow.shaping.heading == ShapingSection().heading
