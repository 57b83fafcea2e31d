"""Conversions from ArduSub fields to SI signals, checked by hand."""

from __future__ import annotations

import math

import pytest

from drivers.mavlink import telemetry as tm


def test_depth_from_each_source() -> None:
    assert tm.depth_from_vfr_hud(-3.27) == pytest.approx(3.27)
    assert tm.depth_from_relative_alt(-1500) == pytest.approx(1.5)
    # 1 m of fresh water (997 kg/m^3) adds 9777 Pa to 101325 Pa
    hpa = (101325.0 + 997.0 * 9.80665) / 100.0
    assert tm.depth_from_pressure(hpa, 101325.0, 997.0) == pytest.approx(1.0)


def test_ned_velocity_into_the_body_frame() -> None:
    # heading 90 deg (east): moving east is moving forward
    assert tm.ned_to_body((0.0, 1.0, 0.0), 0.0, 0.0, math.pi / 2) == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    # heading 180 deg: moving north is moving backward; down stays down
    assert tm.ned_to_body((0.5, 0.0, 0.2), 0.0, 0.0, math.pi) == pytest.approx((-0.5, 0.0, 0.2), abs=1e-12)
    # rolled 90 deg to starboard: earth down is body +y
    assert tm.ned_to_body((0.0, 0.0, 1.0), math.pi / 2, 0.0, 0.0) == pytest.approx((0.0, 1.0, 0.0), abs=1e-12)


def test_modes_heading_wrap_battery() -> None:
    assert tm.mode_name(19) == "MANUAL" and tm.mode_name(2) == "ALT_HOLD" and tm.mode_name(21) == "SURFTRAK"
    assert tm.mode_name(99) == "MODE(99)"
    assert tm.wrap_pi(math.radians(350)) == pytest.approx(math.radians(-10))
    assert tm.wrap_pi(-math.pi) == pytest.approx(math.pi)
    assert tm.battery_volts(12600) == 12.6 and math.isnan(tm.battery_volts(65535))
