"""station.plant and build_station(sim_vehicle=...): the simulator flies one vehicle, the
station's model and gains come from another."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.perturb import VehicleScale
from station.config.station import load_station
from station.config.vehicle import load_vehicle
from station.plant import check_flyable, current_ned, parse_current, simulated_vehicle
from station.runtime import build_station


def test_parse_current_from_direction() -> None:
    # 0.2 m/s coming from the north flows south
    n, e, d = parse_current("0.2@0")
    assert (n, e, d) == pytest.approx((-0.2, 0.0, 0.0))
    # from 90 (east) flows west
    assert parse_current("0.1@90") == pytest.approx((0.0, -0.1, 0.0))
    # default: flows east, across a north leg
    assert parse_current("0.25") == pytest.approx((0.0, 0.25, 0.0))
    assert math.hypot(*current_ned(0.3, 33.0)[:2]) == pytest.approx(0.3)


@pytest.mark.parametrize("text", ["fast", "0.2@north", "-0.1", "0.1@nan", "inf"])
def test_parse_current_errors_name_the_option(text: str) -> None:
    with pytest.raises(ValueError, match="--current"):
        parse_current(text)


def test_simulated_vehicle() -> None:
    heavy = load_vehicle("bluerov2_heavy").to_params()
    assert simulated_vehicle(heavy, None, None) is None
    wu = simulated_vehicle(heavy, "bluerov2_heavy_wu2018", None)
    assert wu is not None and wu.name == "bluerov2_heavy_wu2018"
    soft = simulated_vehicle(heavy, None, "damping=0.6")
    assert soft is not None and soft.linear_damping[0] == pytest.approx(0.6 * heavy.linear_damping[0])
    with pytest.raises(ValueError, match="--sim-scale"):
        simulated_vehicle(heavy, None, "damping=zero")


def test_thruster_count_must_match() -> None:
    heavy = load_vehicle("bluerov2_heavy").to_params()
    six = load_vehicle("bluerov2").to_params()
    with pytest.raises(ValueError, match="6 thrusters.*commands 8"):
        check_flyable(heavy, six)


def _fly(sim_vehicle, seconds: float = 6.0):  # type: ignore[no-untyped-def]
    resolved = load_station("sim", mission="paper_northbound", controller="smc")
    overrides = {"seed": 3, "start_depth_m": 1.0}
    station = build_station(resolved, lockstep=True, driver_overrides=overrides, sim_vehicle=sim_vehicle)
    try:
        loop = station.loop
        loop.arm()
        loop.start_mission(resolved.mission)
        loop.run(seconds)
        sim = loop.driver.sim  # type: ignore[attr-defined]
        return station, np.array(sim.eta)
    finally:
        station.close()


def test_build_station_flies_the_sim_vehicle_with_the_station_model() -> None:
    heavy = load_vehicle("bluerov2_heavy").to_params()
    soft = simulated_vehicle(heavy, None, VehicleScale(damping=0.5, mass=1.3))
    station, eta_soft = _fly(soft)
    assert station.loop.driver.vehicle_params is soft  # type: ignore[attr-defined]
    # the controller's nominal model is still the file's
    model = station.loop.controller.model  # type: ignore[attr-defined]
    assert model.inertia[0] == pytest.approx(heavy.mass_kg - heavy.added_mass[0])
    _, eta_nominal = _fly(None)
    assert not np.allclose(eta_soft[:3], eta_nominal[:3], atol=1e-3)


def test_the_station_dives_onto_a_floor_and_rests_on_it() -> None:
    """A 2 m dive over a floor at 1.5 m: the hull stops on the floor (sim.floor), the station
    sees its depth sensor stop short of the setpoint; without the floor it reaches 2 m."""
    resolved = load_station("sim", mission="depth_step", controller="fsmc")
    heavy = load_vehicle("bluerov2_heavy").to_params()
    floors = {}
    for floor in (1.5, None):
        overrides = {"seed": 3} if floor is None else {"seed": 3, "floor_depth_m": floor}
        station = build_station(resolved, lockstep=True, driver_overrides=overrides)
        try:
            loop = station.loop
            loop.arm()
            loop.start_mission(resolved.mission)
            depths = []
            for _ in range(15):
                loop.run(1.0)
                depths.append(loop.driver.sim.eta[2])  # type: ignore[attr-defined]
            floors[floor] = np.array(depths)
        finally:
            station.close()
    bottom = floors[1.5] + 0.5 * heavy.hull_height_m
    assert bottom.max() < 1.5 + 0.03  # a few cm into the spring at full heave thrust at most
    assert bottom[-1] > 1.5 - 0.01  # resting on it
    assert floors[None][-1] > 1.95
