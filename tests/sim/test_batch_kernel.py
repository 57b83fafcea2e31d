"""sim.batch_kernel: the compiled 6-DOF batch step gives the numpy path's bits.

Perturbed vehicles, each with its own current, started at the surface, deep, rolled,
pitched and near the yaw wrap, under commands that swing past the thrusters' limits
(saturated): after 150 ticks of 0.02 s (300 RK4 steps) the compiled and the numpy states
are equal to the last bit. The vehicles cover every branch of the kernel: the centre of
gravity at the origin (diagonal M^-1) and off it on all three axes (a full M^-1 and all
three moment arms), the free surface, still water and currents.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim import batch_kernel
from sim.batch import BatchPlant, perturbed
from sim.floor import FloorParams
from vehicle.params import VehicleParams

pytestmark = pytest.mark.skipif(not batch_kernel.AVAILABLE, reason="numba is not installed")

N = 24


def offset(params: VehicleParams) -> VehicleParams:
    """The vehicle with its centres of gravity and buoyancy off the origin on every axis."""
    return dataclasses.replace(params, r_g_m=(0.01, -0.015, 0.02), r_b_m=(-0.005, 0.01, -0.01))


def fly_both(vehicles: list[VehicleParams], currents: np.ndarray | None, ticks: int = 150) -> tuple[BatchPlant, BatchPlant]:
    rng = np.random.default_rng(7)
    n = len(vehicles)
    eta0 = np.zeros((n, 6))
    eta0[:, 2] = rng.uniform(-0.3, 3.0, n)  # some start above the surface: partial buoyancy
    eta0[:, 3:5] = rng.uniform(-0.4, 0.4, (n, 2))
    eta0[:, 5] = rng.choice([np.pi - 1e-3, -np.pi + 1e-3, 0.5], n)  # at the yaw wrap, both sides
    plants = [
        BatchPlant(vehicles, currents_ned_m_s=currents, initial_eta=eta0, physics_dt_s=0.01, compiled=c)
        for c in (True, False)
    ]
    phase = rng.uniform(0.0, 2.0 * np.pi, (n, vehicles[0].n_thrusters))
    for k in range(ticks):
        commands = 1.5 * np.sin(0.07 * k + phase)  # beyond +-1: clipped, the thrusters saturate
        for plant in plants:
            plant.set_commands(commands)
            plant.step(0.02)
    return plants[0], plants[1]


@pytest.mark.parametrize("layout", ["origin", "offset"])
@pytest.mark.parametrize("water", ["current", "still"])
def test_the_compiled_step_gives_the_numpy_bits(heavy: VehicleParams, wu: VehicleParams, layout: str, water: str) -> None:
    rng = np.random.default_rng(3)
    base = heavy if layout == "origin" else offset(wu)
    vehicles = [base] + [perturbed(base, rng, 0.3) for _ in range(N - 1)]
    currents = rng.uniform(-0.4, 0.4, (N, 3)) if water == "current" else None
    compiled, numpy_path = fly_both(vehicles, currents)
    assert compiled.compiled and not numpy_path.compiled
    np.testing.assert_array_equal(compiled.eta, numpy_path.eta)
    np.testing.assert_array_equal(compiled.nu, numpy_path.nu)
    assert compiled.time_s == numpy_path.time_s
    # the runs went where the branches are: surfaced and submerged vehicles, yaw across the
    # wrap, and real motion (not a plant at rest that any kernel would match)
    assert np.abs(numpy_path.nu).max() > 0.3
    assert np.all(np.abs(numpy_path.eta[:, 5]) <= np.pi)


def test_the_kernel_reads_every_branch_it_is_given(heavy: VehicleParams, wu: VehicleParams) -> None:
    """The flags the tests above rely on: which kernel branches each vehicle set takes."""
    origin = BatchPlant([heavy, heavy], currents_ned_m_s=[[0.1, 0.0, 0.0]] * 2)
    off = BatchPlant([offset(wu), offset(wu)])
    r_g, arm_x, arm_y, arm_z, surface, current, diagonal = origin._kernel.flags  # type: ignore[union-attr]
    assert (r_g, arm_x, arm_y, arm_z, surface, current, diagonal) == (0, 0, 0, 1, 1, 1, 1)
    r_g, arm_x, arm_y, arm_z, surface, current, diagonal = off._kernel.flags  # type: ignore[union-attr]
    assert (r_g, arm_x, arm_y, arm_z, surface, current, diagonal) == (1, 1, 1, 1, 1, 0, 0)


def test_compiled_is_the_default_for_6dof_and_refused_where_it_does_not_fit(heavy: VehicleParams) -> None:
    assert BatchPlant([heavy]).compiled
    assert not BatchPlant([heavy], compiled=False).compiled
    assert not BatchPlant([heavy], model="4dof").compiled
    floor = FloorParams(depth_m=10.0)
    assert not BatchPlant([heavy], floor=floor).compiled
    with pytest.raises(ValueError, match="6-DOF model without a floor"):
        BatchPlant([heavy], model="4dof", compiled=True)
    with pytest.raises(ValueError, match="6-DOF model without a floor"):
        BatchPlant([heavy], floor=floor, compiled=True)
