"""The optional floor (sim.floor): contact, not a pass-through; off by default changes nothing."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim.batch import BatchPlant
from sim.floor import FloorParams
from sim.vehicle import SimVehicle
from vehicle.params import VehicleParams

FLOOR_M = 4.0


def down_commands(params: VehicleParams, level: float = 0.8) -> np.ndarray:
    """Normalised commands that push the vehicle straight down (a pure heave column)."""
    col = np.linalg.pinv(params.allocation_array())[:, 2]
    return level * col / np.abs(col).max()


def fly(vehicle: SimVehicle, commands: np.ndarray, seconds: float, dt: float = 0.02) -> list[np.ndarray]:
    vehicle.set_commands(commands)
    states = []
    for _ in range(round(seconds / dt)):
        vehicle.step(dt)
        states.append(np.concatenate((vehicle.eta, vehicle.nu)))
    return states


def half_height(params: VehicleParams) -> float:
    return 0.5 * params.hull_height_m


@pytest.mark.parametrize("model", ["6dof", "4dof"])
def test_a_vehicle_driven_down_stops_at_the_floor(heavy: VehicleParams, model: str) -> None:
    floor = FloorParams(depth_m=FLOOR_M)
    v = SimVehicle(heavy, model=model, physics_dt_s=0.01, initial_eta=[0, 0, 3.0, 0, 0, 0], floor=floor)
    states = np.array(fly(v, down_commands(heavy), 20.0))
    bottom = states[:, 2] + half_height(heavy)  # the hull's lowest point (level hull)
    assert states[40, 2] > 3.3  # it was going down
    # it stops: sinks into the floor by k pen = thrust, a few mm, never passes through
    assert bottom.max() < FLOOR_M + 0.02
    assert bottom[-1] > FLOOR_M - 1e-3
    assert abs(states[-1, 8]) < 1e-3  # heave speed ~0 resting on it
    # the same without a floor passes the floor's depth
    free = SimVehicle(heavy, model=model, physics_dt_s=0.01, initial_eta=[0, 0, 3.0, 0, 0, 0])
    assert np.array(fly(free, down_commands(heavy), 20.0))[-1, 2] > FLOOR_M + 1.0


def test_energy_does_not_blow_up_on_impact_and_friction_stops_sliding(heavy: VehicleParams) -> None:
    """Dropped onto the floor fast and sliding: no bounce above the impact speed, the kinetic
    energy only decays once thrust is off, friction brings the slide to rest."""
    floor = FloorParams(depth_m=FLOOR_M)
    start = FLOOR_M - half_height(heavy) - 0.05
    v = SimVehicle(heavy, physics_dt_s=0.01, initial_eta=[0, 0, start, 0, 0, 0], initial_nu=[0.6, 0, 1.0, 0, 0, 0], floor=floor)
    states = np.array(fly(v, np.zeros(heavy.n_thrusters), 10.0))
    assert np.all(np.isfinite(states))
    w = states[:, 8]
    assert w.min() > -0.3  # critically damped: no rebound faster than a fraction of the 1 m/s impact
    m = heavy.mass_kg
    kinetic = 0.5 * m * (states[:, 6] ** 2 + states[:, 7] ** 2 + states[:, 8] ** 2)
    assert kinetic[-1] < 1e-3 and kinetic.max() <= 0.5 * m * (0.6**2 + 1.0**2) + 1e-9
    assert states[:, 2].max() + half_height(heavy) < FLOOR_M + 0.05
    assert np.abs(states[:, 3:5]).max() < np.radians(20)  # friction trips it a little, not over
    # with friction it comes to rest sooner than in open water
    free = SimVehicle(heavy, physics_dt_s=0.01, initial_eta=[0, 0, 1.0, 0, 0, 0], initial_nu=[0.6, 0, 0, 0, 0, 0])
    slide = np.array(fly(free, np.zeros(heavy.n_thrusters), 10.0))
    assert states[-1, 0] < slide[-1, 0]


def test_off_by_default_is_bit_for_bit_the_plain_plant(heavy: VehicleParams) -> None:
    eta0 = [0, 0, 1.0, 0, 0, 0.3]
    plain = SimVehicle(heavy, physics_dt_s=0.01, initial_eta=eta0)
    deep = SimVehicle(heavy, physics_dt_s=0.01, initial_eta=eta0, floor=FloorParams(depth_m=100.0))  # never touched
    cmd = np.sin(np.arange(heavy.n_thrusters))
    a, b = np.array(fly(plain, 0.5 * cmd, 5.0)), np.array(fly(deep, 0.5 * cmd, 5.0))
    np.testing.assert_array_equal(a, b)
    assert plain.floor is None


def test_batch_floor_equals_single_vehicles(heavy: VehicleParams) -> None:
    floor = FloorParams(depth_m=FLOOR_M)
    light = dataclasses.replace(heavy, mass_kg=heavy.mass_kg * 0.8)
    eta0 = np.array([[0, 0, 3.0, 0, 0, 0], [0, 0, 1.0, 0, 0, 1.0]])
    batch = BatchPlant([heavy, light], physics_dt_s=0.01, initial_eta=eta0, floor=floor)
    singles = [SimVehicle(p, physics_dt_s=0.01, initial_eta=e, floor=floor) for p, e in zip((heavy, light), eta0)]
    cmd = down_commands(heavy)
    batch.set_commands(np.stack([cmd, cmd]))
    for v in singles:
        v.set_commands(cmd)
    for _ in range(400):
        batch.step(0.02)
        for v in singles:
            v.step(0.02)
    for i, v in enumerate(singles):
        np.testing.assert_allclose(batch.eta[i], v.eta, atol=1e-9)
    assert batch.eta[0, 2] + half_height(heavy) < FLOOR_M + 0.02 and batch.eta[0, 2] > 3.5


def test_floor_parameters_are_checked(heavy: VehicleParams) -> None:
    with pytest.raises(ValueError, match="depth_m"):
        FloorParams(depth_m=-1.0)
    with pytest.raises(ValueError, match="friction"):
        FloorParams(depth_m=4.0, friction=-0.1)
    with pytest.raises(ValueError, match="too stiff"):
        SimVehicle(heavy, physics_dt_s=0.1, floor=FloorParams(depth_m=4.0, stiffness_n_m=1e6))
