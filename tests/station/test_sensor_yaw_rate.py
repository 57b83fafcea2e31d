"""The heading band against what the vehicle can really do (station/sensor_checks.py,
docs/safety.md "max_yaw_rate_deg_s"): the simulated BlueROV2 Heavy at full yaw turns at about
275 deg/s, far beyond the 120 deg/s band; the gyro's own yaw rate widens the band (x 1.25, at
most max_spin_rate_deg_s = 360), so a full-stick spin is flown while a compass that jumps with
the gyro still is held to 120 deg/s."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.sensors import AttitudeSample
from sim.vehicle import SimVehicle
from station.config.vehicle import load_vehicle
from station.sensor_checks import SensorChecks, SensorCheckSettings


def full_yaw_samples(name: str, seconds: float = 3.0, damping_scale: float = 1.0) -> list[AttitudeSample]:
    import dataclasses

    p = load_vehicle(name).to_params()
    if damping_scale != 1.0:
        p = dataclasses.replace(p, linear_damping=tuple(d * damping_scale for d in p.linear_damping),
                                quadratic_damping=tuple(d * damping_scale for d in p.quadratic_damping))
    yaw_row = p.allocation_array()[5]
    v = SimVehicle(p, seed=3, initial_eta=[0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    v.set_commands(np.sign(yaw_row) * (np.abs(yaw_row) > 1e-6))  # every thruster full on the yaw moment
    out = []
    for _ in range(int(seconds / 0.005)):
        v.step(0.005)
        out.extend(s for s in v.poll_sensors() if isinstance(s, AttitudeSample))
    return out


@pytest.fixture(scope="module")
def heavy_spin() -> list[AttitudeSample]:
    return full_yaw_samples("bluerov2_heavy")


def fly(checks: SensorChecks, samples: list[AttitudeSample], gyro: bool = True, jump_at: int | None = None,
        jump_deg: float = 0.0) -> list[str]:
    """The samples through the heading check; every cause seen on the way."""
    seen = []
    for k, s in enumerate(samples):
        h = s.heading_rad + (math.radians(jump_deg) if jump_at is not None and k >= jump_at else 0.0)
        checks.heading.check((math.remainder(h, 2 * math.pi),), s.time_s, True,
                             rate=s.yaw_rate_rad_s if gyro else math.nan)
        seen.extend(checks.causes())
    return seen


def test_the_heavy_at_full_yaw_turns_at_about_275_deg_s(heavy_spin):
    peak = max(abs(s.yaw_rate_rad_s) for s in heavy_spin)
    assert 250.0 < math.degrees(peak) < 300.0
    assert 45 <= len(heavy_spin) / 3.0 <= 55  # the AHRS at 50 Hz


@pytest.mark.parametrize("every", [1, 2, 5])  # the AHRS at 50 Hz; ATTITUDE streamed at 25 and 10 Hz
def test_a_full_stick_spin_is_not_a_jump_with_the_gyro(heavy_spin, every):
    checks = SensorChecks()
    assert fly(checks, heavy_spin[::every]) == [] and checks.drain_events() == []


def test_without_the_gyro_a_full_stick_spin_was_a_jump(heavy_spin):
    """120 deg/s alone (what the station did before, and still does for a vehicle that sends
    no yaw rate): at 25 Hz the spin is a false heading_jump. (At 50 Hz the 3 deg tolerance per
    sample alone covers 270 deg/s, which is why it did not show in the 50 Hz tests.)"""
    seen = fly(SensorChecks(), heavy_spin[::2], gyro=False)
    assert seen and seen[0].startswith("heading_jump: ")


@pytest.mark.parametrize(("name", "damping"), [("bluerov2", 1.0), ("bluerov2_heavy", 0.8)])
def test_the_other_hull_and_a_less_damped_heavy_spin_clean(name, damping):
    """The 6-thruster BlueROV2 (269 deg/s), and the Heavy with damping x 0.8 as the closed-loop
    tests fly it (about 307 deg/s): within 1.25 x the gyro, under 360."""
    samples = full_yaw_samples(name, 2.0, damping)
    checks = SensorChecks()
    fly(checks, samples)
    assert checks.causes() == ()
    assert math.degrees(max(abs(s.yaw_rate_rad_s) for s in samples)) < 360.0 / 1.25 + 25.0


def test_a_compass_jump_is_caught_spinning_and_at_rest(heavy_spin):
    seen = fly(SensorChecks(), heavy_spin, jump_at=100, jump_deg=45.0)  # at full rate
    assert seen and seen[0].startswith("heading_jump: ")
    still = SensorChecks()
    for k in range(40):  # at rest, the gyro says so; a 45 deg step that stays
        h = 0.3 + (math.radians(45.0) if k >= 10 else 0.0)
        still.heading.check((h,), 0.02 * k, True, rate=0.001)
    (cause,) = still.causes()
    assert "at most 29.4 deg at 120 deg/s" in cause  # the band as before, not widened


def test_a_gyro_claiming_any_rate_widens_the_band_to_max_spin_at_most():
    checks = SensorChecks(SensorCheckSettings(persist_s=0.2))
    for k in range(10):
        assert checks.heading.check((0.0,), 0.02 * k, True, rate=50.0)  # 2,865 deg/s claimed
    out = [checks.heading.check((math.radians(100.0),), 0.2 + 0.02 * k, True, rate=50.0) for k in range(15)]
    assert not any(out)
    assert "at 360 deg/s" in checks.causes()[0]  # (0.02 + 0.2) s x 360 deg/s + 3 deg = 82 deg < 100


def test_max_spin_rate_is_a_station_file_key():
    from station.config.base import validate_data
    from station.config.station import SafetySection

    section = validate_data(SafetySection, {"sensors": {"max_spin_rate_deg_s": 300.0}}, "station.toml")
    assert section.sensors.settings().max_spin_rate_deg_s == 300.0
