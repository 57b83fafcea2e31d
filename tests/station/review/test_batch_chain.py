"""station.review.batch_chain: the compiled latch, leveller, allocator and thruster map give
the station's array forms' bits (run_batch's own numpy steps), row by row.

Random wrenches from gentle to far beyond the thrusters (the allocator scales those group by
group), tilted vehicles (the leveller clips), a row whose force is NaN (it trips and stays
tripped), exact zeros (neutral commands), for the station's chain and its variants: no
priority, other weights, no null-space bias, no leveller.
"""

from __future__ import annotations

import numpy as np
import pytest

from sim import batch_kernel
from station.config.vehicle import load_vehicle
from station.control.level import LevelGains, level_moments
from station.review.batch_chain import CompiledChain, fits
from station.runtime import thruster_chain

pytestmark = pytest.mark.skipif(not batch_kernel.AVAILABLE, reason="numba is not installed")

ROWS = 64


def station_steps(allocator, thruster_map, level, force, attitude, tripped):  # type: ignore[no-untyped-def]
    """run_batch's numpy steps from the controller's force to the plant's commands."""
    tripped |= ~np.isfinite(force).all(axis=-1)
    force = np.where(tripped[:, None], 0.0, force)
    tau = np.zeros((force.shape[0], 6))
    tau[:, 0], tau[:, 1], tau[:, 2], tau[:, 5] = force[:, 0], force[:, 1], force[:, 2], force[:, 3]
    if level is not None:
        k_level, m_level = level_moments(level, *attitude.T)
        tau[:, 3] = np.where(tripped, 0.0, k_level)
        tau[:, 4] = np.where(tripped, 0.0, m_level)
    alloc = allocator.allocate(tau)
    commands = thruster_map.normalised(alloc.thrust_n)
    if tripped.any():
        commands = np.where(tripped[:, None], 0.0, commands)
    return force, commands, alloc.saturated


@pytest.mark.parametrize(
    ("options", "level"),
    [
        ({}, LevelGains()),
        ({"priority": False}, LevelGains()),
        ({"weights": [1.0, 2.0, 1.0, 0.5, 1.0, 1.0, 3.0, 1.0], "null_bias_n": 0.0}, LevelGains()),
        ({}, None),
    ],
)
def test_the_compiled_chain_gives_the_station_steps_bits(options: dict, level: LevelGains | None) -> None:  # type: ignore[type-arg]
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    thruster_map, allocator = thruster_chain(vehicle, **options)
    assert fits(allocator, thruster_map)
    chain = CompiledChain(allocator, thruster_map, level)
    rng = np.random.default_rng(9)
    tripped_station, tripped_compiled = np.zeros(ROWS, dtype=bool), np.zeros(ROWS, dtype=bool)
    scaled_rows = 0
    for tick in range(30):
        scale = np.array([60.0, 60.0, 120.0, 20.0]) * rng.uniform(0.01, 4.0, (ROWS, 1))
        force = rng.normal(0.0, 1.0, (ROWS, 4)) * scale
        force[2] = 0.0  # no demand: neutral commands, exactly 0
        if tick == 3:
            force[5, 1] = np.nan  # a failed controller: row 5 trips for good
        attitude = rng.normal(0.0, [1.0, 1.0, 4.0, 4.0], (ROWS, 4))  # moments of ~10 N m: often clipped at 15
        want = station_steps(allocator, thruster_map, level, force, attitude, tripped_station)
        got = chain.step(force, attitude, tripped_compiled)
        for name, a, b in zip(("force", "commands", "saturated"), got, want, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"{name} at tick {tick}")
        np.testing.assert_array_equal(tripped_compiled, tripped_station)
        scaled_rows += int(want[2].any(axis=-1).sum())
    # teeth: rows tripped, rows saturated and rows within the limits all met
    assert tripped_compiled[5] and tripped_compiled.sum() == 1
    assert 0 < scaled_rows < 30 * ROWS


def test_hysteresis_stays_with_the_station_map() -> None:
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    thruster_map, allocator = thruster_chain(vehicle, hysteresis_n=0.5)
    assert not fits(allocator, thruster_map)
    with pytest.raises(ValueError, match="hysteresis"):
        CompiledChain(allocator, thruster_map, None)
