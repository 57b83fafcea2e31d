"""The closed-loop batch with the compiled 6-DOF plant (sim.batch_kernel) and the compiled law
(station.review.batch_law): the numpy plant's and the station controller's run to the last
bit, each vehicle the same alone as in the batch, and the tick's split."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim import batch_kernel
from station.config.controller import load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.review.batch import TICK_STEPS, BatchSettings, monte_carlo_cases, run_batch

pytestmark = pytest.mark.skipif(not batch_kernel.AVAILABLE, reason="numba is not installed")

SETTINGS = BatchSettings.from_station()  # 6-DOF, 10 ms physics steps: the bench's settings
FIELDS = ("position", "estimate", "s", "k", "force", "commands", "saturated", "attitude", "failsafe_events")


@pytest.fixture(scope="module")
def flown():  # type: ignore[no-untyped-def]
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    cases = monte_carlo_cases(vehicle, 5, perturb=0.3, current_m_s=0.3, seed=4)
    mission = load_mission("paper_northbound")

    def fly(chosen, compiled, control=None, kind="fsmc"):  # type: ignore[no-untyped-def]
        settings = dataclasses.replace(SETTINGS, compiled_plant=compiled, compiled_control=compiled if control is None else control)
        return run_batch(mission, load_controller(kind), chosen, settings, nominal=vehicle, duration_s=6.0)

    return cases, fly


@pytest.mark.parametrize(("kind", "plant", "control"), [("fsmc", True, True), ("smc", True, True), ("fsmc", True, False),
                                                          ("fsmc", False, True)])
def test_the_compiled_batch_flies_the_numpy_run_to_the_last_bit(flown, kind, plant, control) -> None:  # type: ignore[no-untyped-def]
    cases, fly = flown
    compiled, numpy_path = fly(cases, plant, control, kind), fly(cases, False, False, kind)
    for name in FIELDS:
        assert np.array_equal(getattr(compiled, name), getattr(numpy_path, name)), name
    # a run with teeth: the vehicles moved north after the step at 5 s and differ from each other
    assert compiled.position[-1, :, 0].min() > 0.05
    assert np.abs(compiled.position[:, 0] - compiled.position[:, 3]).max() > 1e-4


def test_a_vehicle_flies_the_same_alone_as_in_the_compiled_batch(flown) -> None:  # type: ignore[no-untyped-def]
    cases, fly = flown
    together, alone = fly(cases, True), fly([cases[2]], True)
    for name in FIELDS[:-1]:
        assert np.array_equal(getattr(alone, name)[:, 0], getattr(together, name)[:, 2]), name


def test_timings_split_the_tick_without_changing_the_run() -> None:
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    cases = monte_carlo_cases(vehicle, 3, perturb=0.3, current_m_s=0.1, seed=0)
    mission, config = load_mission("paper_northbound"), load_controller("fsmc")
    timings: dict[str, float] = {}
    timed = run_batch(mission, config, cases, SETTINGS, nominal=vehicle, duration_s=0.5, timings=timings)
    plain = run_batch(mission, config, cases, SETTINGS, nominal=vehicle, duration_s=0.5)
    assert tuple(timings) == TICK_STEPS and all(v >= 0.0 for v in timings.values())
    assert timings["plant"] > 0.0 and timings["control"] > 0.0 and timings["allocate"] > 0.0
    assert np.array_equal(timed.position, plain.position) and np.array_equal(timed.commands, plain.commands)
