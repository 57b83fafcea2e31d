"""Batch benchmark: vehicle-steps per second of the whole closed loop, vectorised.

One vehicle-step is one 50 Hz control tick of one vehicle: noisy sensors and the estimator,
the controller (FSMC), the leveller, allocation, the thruster map and the plant
(``station.review.batch.run_batch``). Measured at 1, 100 and 1,000 vehicles; the baseline
is the 1-vehicle rate measured in the same run (the ratio is the gain from stepping the
vehicles as one array), and the plant alone at 1,000 vehicles shows where the time goes.
The 6-DOF plant, the controller and the thrust chain step with their compiled kernels
(sim.batch_kernel, station.review.batch_law, batch_chain) where numba is installed; the
1,000-vehicle loop and the plant are measured on the numpy path too, in the same run.
Target (docs/design.md section 7): >= 1,000,000 vehicle-steps per second at 1,000 vehicles.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from sim import batch_kernel
from sim.batch import BatchPlant
from station.bench import BenchRow
from station.config.controller import load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.review.batch import TICK_STEPS, BatchSettings, monte_carlo_cases, run_batch

SECTION = "batch"
TARGET = 1_000_000.0
SIZES = (1, 100, 1000)


def closed_loop_split(n: int, ticks: int, settings: BatchSettings) -> tuple[float, dict[str, float]]:
    """Vehicle-steps per second of ``run_batch`` over ``ticks`` ticks of ``n`` vehicles (the
    batch's set-up included), and the wall time of each step of a tick (ms, the mean over
    the run; keys TICK_STEPS, then "setup": everything outside the ticks)."""
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    cases = monte_carlo_cases(vehicle, n, perturb=0.3, current_m_s=0.1, seed=0)
    mission = load_mission("paper_northbound")
    config = load_controller("fsmc")
    # every compiled kernel this configuration uses (plant, sensing, law, chain) loaded or
    # compiled first, by a 2-tick run of 1 vehicle: a one-off cost (~15 s to compile in a fresh
    # checkout, ~1 s to load from numba's cache), not a tick's time
    run_batch(mission, config, cases[:1], settings, nominal=vehicle, duration_s=2 * settings.dt_s)
    timings: dict[str, float] = {}
    start = time.perf_counter()
    result = run_batch(mission, config, cases, settings, nominal=vehicle, duration_s=ticks * settings.dt_s,
                       timings=timings)
    elapsed = time.perf_counter() - start
    steps = result.t_s.size
    split = {step: timings[step] / steps * 1e3 for step in TICK_STEPS}
    split["setup"] = (elapsed - sum(timings.values())) / steps * 1e3
    return n * steps / elapsed, split


def _closed_loop_rate(n: int, ticks: int, settings: BatchSettings) -> float:
    return closed_loop_split(n, ticks, settings)[0]


def split_text(split: dict[str, float]) -> str:
    """The split of a tick as text: 'sense 0.57, control 0.56, ... ms'."""
    return ", ".join(f"{step} {ms:.2f}" for step, ms in split.items()) + " ms"


def _plant_rate(n: int, ticks: int, settings: BatchSettings) -> float:
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    cases = monte_carlo_cases(vehicle, n, perturb=0.3, current_m_s=0.1, seed=0)
    plant = BatchPlant(
        [c.params for c in cases],
        physics_dt_s=settings.physics_dt_s,
        model=settings.plant,  # type: ignore[arg-type]
        initial_eta=[0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        currents_ned_m_s=np.array([c.current_ned_m_s for c in cases]),
        compiled=settings.compiled_plant,
    )
    batch_kernel.warm_up()
    plant.set_commands(np.full((n, vehicle.n_thrusters), 0.1))
    start = time.perf_counter()
    for _ in range(ticks):
        plant.step(settings.dt_s)
    return n * ticks / (time.perf_counter() - start)


def run(quick: bool) -> list[BenchRow]:
    settings = BatchSettings.from_station()
    ticks = {1: 250 if quick else 1000, 100: 100 if quick else 500, 1000: 50 if quick else 300}
    rates = {n: _closed_loop_rate(n, ticks[n], settings) for n in SIZES}
    base = rates[1]
    rows = [
        BenchRow(
            SECTION,
            f"closed loop, {n:,} vehicle{'s' if n > 1 else ''} ({settings.plant})",
            rate,
            "vehicle-steps/s",
            ("baseline (1 vehicle)" if n == 1 else f"{rate / base:.0f}x the 1-vehicle rate")
            + (f"; target >= {TARGET:,.0f}" if n == 1000 else ""),
        )
        for n, rate in rates.items()
    ]
    plant_rate = _plant_rate(1000, ticks[1000], settings)
    rows.append(
        BenchRow(
            SECTION,
            f"plant alone, 1,000 vehicles ({settings.plant})",
            plant_rate,
            "vehicle-steps/s",
            f"the plant takes {rates[1000] / plant_rate:.0%} of a closed-loop tick",
        )
    )
    numpy_path = dataclasses.replace(settings, compiled_plant=False, compiled_control=False)
    numpy_rate = _closed_loop_rate(1000, ticks[1000], numpy_path)
    numpy_plant_rate = _plant_rate(1000, ticks[1000], numpy_path)
    rows.append(
        BenchRow(
            SECTION,
            f"closed loop, 1,000 vehicles ({settings.plant}, numpy path)",
            numpy_rate,
            "vehicle-steps/s",
            f"no compiled kernel (the same bits): the compiled loop is {rates[1000] / numpy_rate:.2f}x this; "
            f"the numpy plant alone {numpy_plant_rate:,.0f}/s, the compiled {plant_rate / numpy_plant_rate:.2f}x that",
        )
    )
    four = dataclasses.replace(settings, plant="4dof")
    rate4 = _closed_loop_rate(1000, ticks[1000], four)
    rows.append(
        BenchRow(
            SECTION,
            "closed loop, 1,000 vehicles (4dof)",
            rate4,
            "vehicle-steps/s",
            f"{rate4 / base:.0f}x the 1-vehicle ({settings.plant}) rate",
        )
    )
    rows.append(
        BenchRow(
            SECTION,
            "Monte Carlo 1,000 x 60 s at 50 Hz",
            1000 * 3000 / rates[1000],
            "s",
            f"projected from the 1,000-vehicle rate ({settings.plant}); issue target: seconds",
        )
    )
    return rows
