"""sim.perturb: scaled vehicles (off-design plants) and the scale spec parser."""

from __future__ import annotations

import pytest

from sim.perturb import VehicleScale, parse_scale, scale_vehicle
from station.config.vehicle import load_vehicle


@pytest.fixture(scope="module")
def heavy():  # type: ignore[no-untyped-def]
    return load_vehicle("bluerov2_heavy").to_params()


def test_scale_multiplies_damping_mass_and_added_mass_only(heavy) -> None:  # type: ignore[no-untyped-def]
    out = scale_vehicle(heavy, VehicleScale(damping=0.6, mass=1.3, added_mass=0.8))
    assert out.mass_kg == pytest.approx(1.3 * heavy.mass_kg)
    assert out.linear_damping == pytest.approx([0.6 * v for v in heavy.linear_damping])
    assert out.quadratic_damping == pytest.approx([0.6 * v for v in heavy.quadratic_damping])
    assert out.added_mass == pytest.approx([0.8 * v for v in heavy.added_mass])
    # trim, inertia, thrusters and sensors are untouched
    assert (out.weight_n, out.buoyancy_n, out.inertia_kg_m2) == (heavy.weight_n, heavy.buoyancy_n, heavy.inertia_kg_m2)
    assert out.thrusters == heavy.thrusters and out.sensors == heavy.sensors
    assert out.name != heavy.name


def test_identity_scale_returns_the_vehicle_itself(heavy) -> None:  # type: ignore[no-untyped-def]
    assert scale_vehicle(heavy, VehicleScale()) is heavy


def test_per_dof_factors(heavy) -> None:  # type: ignore[no-untyped-def]
    out = scale_vehicle(heavy, damping=(0.5, 1, 1, 1, 1, 2))
    assert out.linear_damping[0] == pytest.approx(0.5 * heavy.linear_damping[0])
    assert out.linear_damping[5] == pytest.approx(2 * heavy.linear_damping[5])
    assert out.linear_damping[1] == heavy.linear_damping[1]


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_factor_is_refused(heavy, bad: float) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="damping"):
        VehicleScale(damping=bad)
    with pytest.raises(ValueError, match="mass"):
        scale_vehicle(heavy, mass=bad)


def test_parse_scale() -> None:
    assert parse_scale("damping=0.6,mass=1.3") == VehicleScale(damping=0.6, mass=1.3)
    assert parse_scale("added-mass=0.7") == VehicleScale(added_mass=0.7)
    assert parse_scale(VehicleScale(0.6, 1.3, 0.9).describe()) == VehicleScale(0.6, 1.3, 0.9)


@pytest.mark.parametrize(("text", "needle"), [("drag=0.5", "KEY=FACTOR"), ("damping=x", "'x'"), ("mass=0", "mass")])
def test_parse_scale_errors(text: str, needle: str) -> None:
    with pytest.raises(ValueError, match=needle):
        parse_scale(text)
