"""The results page's failed-runs list: vehicles as flown, bounds from the settings, shapes."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from station.review.compare import CompareSettings
from station.review.ensemble import EnsembleSpread
from station.review.evaluate import Evaluation, MetricSettings
from station.review.results_page import _failures


def _outcome(label: str, p2p: np.ndarray, swings: np.ndarray, diverged: np.ndarray, limits: np.ndarray) -> SimpleNamespace:
    ev = Evaluation(
        axes={"limit_cycle_p2p": p2p},
        thrusters={},
        run={"diverged": diverged, "limit_cycle": (p2p > limits).any(axis=-1).astype(float)},
        step_amplitude=np.zeros(4),
        step_time_s=np.full(4, np.nan),
        window=(0.0, 60.0),
    )
    return SimpleNamespace(spec=SimpleNamespace(label=label), evaluation=ev, limit_cycle_swings=swings)


def _results() -> SimpleNamespace:
    metrics = MetricSettings(limit_cycle_limit=(0.04, 0.04, 0.04, math.radians(3.0)), steady_window_s=6.0)
    limits = np.asarray(metrics.limit_cycle_limit)
    settings = CompareSettings(runs=4, seed=7, metrics=metrics, spread=EnsembleSpread())
    quiet = np.zeros((4, 4))
    p2p = quiet.copy()
    p2p[1, 2] = 0.05  # run 1: heave just beyond 4 cm
    p2p[3, 0] = 0.06  # run 3: surge
    swings = np.zeros((4, 4))
    swings[1, 2] = 1.0  # one way: a creep
    swings[3, 0] = 3.0  # back and forth: an oscillation
    swings[0, 1] = 9.0  # run 0 swings a lot below the bound: not listed
    drawn = np.array(
        [
            [1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0],
            [0.61, 0.83, 1.2, 0.9, 1.11, 0.0, 0.1],  # flows towards east at 0.1 m/s
            [1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0],
            [0.97, 0.58, 1.0, 1.0, 0.72, -0.2, 0.0],  # towards south at 0.2 m/s
        ]
    )
    outcomes = (
        _outcome("fsmc", quiet, np.zeros((4, 4)), np.zeros(4), limits),
        _outcome("pid", p2p, swings, np.zeros(4), limits),
    )
    mc = SimpleNamespace(settings=settings, outcomes=outcomes, drawn=drawn)
    specs = [SimpleNamespace(label=k, config=SimpleNamespace(model_dump=lambda mode="json": {})) for k in ("fsmc", "pid")]
    config = SimpleNamespace(vehicle="bluerov2_heavy", sim_vehicle=None)
    return SimpleNamespace(comparisons={"depth_step": {"monte_carlo": mc}}, specs=specs, config=config)


def test_failed_runs_show_the_flown_vehicles_the_settings_bound_and_each_shape() -> None:
    text = "\n".join(_failures(_results()))  # type: ignore[arg-type]
    rows = [line for line in text.splitlines() if line.startswith("| depth_step")]
    assert rows == [
        "| depth_step | pid | 1 | limit cycle | creeping | heave 0.05 m | 0.61, 0.83, 1.20, 0.90 | 1.11 | 0.10 towards 90 | - |",
        "| depth_step | pid | 3 | limit cycle | oscillating | surge 0.06 m | 0.97, 0.58, 1.00, 1.00 | 0.72 | 0.20 towards 180 | - |",
    ]
    assert "last 6 s beyond 4 cm / 3 deg" in text  # from the settings, not typed in
    assert "4-vehicle draw of seed 7" in text
    assert "Runs per controller: fsmc 0; pid 2 (1 creeping, 1 oscillating)." in text
    assert "x0.61 of the file's (2 of the 4 drawn vehicles are)" in text
