"""Sweep scaling: one study of 1,000 vehicles x 60 s flown on a LocalCluster of 1 and of 2
worker processes, measured one after the other in the same run; the ratio is the scaling
(target >= 1.7x on 2 cores). A busy machine lowers the ratio: the figure is what it is."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from station.bench import BenchRow
from station.sweep.engine import open_executor
from station.sweep.runner import run_study
from station.sweep.study import ControllerEntry, FactorsConfig, StudyConfig
from station.sweep.tasks import build_tasks

SCALING_TARGET = 1.7


def bench_study(vehicles: int, duration_s: float) -> StudyConfig:
    return StudyConfig(
        name="bench",
        missions=["depth_step"],
        duration_s=duration_s,
        seed=0,
        vehicles_per_point=vehicles,
        vehicles_per_task=max(1, vehicles // 10),
        metrics=["heave.iae", "run.diverged"],
        factors=FactorsConfig(perturb=[0.3], current_m_s=[0.2]),
        controllers=[ControllerEntry(name="fsmc")],
    )


def _rate(study: StudyConfig, workers: int) -> tuple[float, float]:
    tasks = build_tasks(study)
    with tempfile.TemporaryDirectory() as tmp, open_executor(workers=workers) as ex:
        start = time.perf_counter()
        outcome = run_study(study, Path(tmp), ex, tasks=tasks)
        wall = time.perf_counter() - start
    return outcome.vehicle_runs / wall, wall


def run(quick: bool = False) -> list[BenchRow]:
    vehicles, duration = (200, 20.0) if quick else (1000, 60.0)
    study = bench_study(vehicles, duration)
    what = f"{vehicles} vehicles x {duration:g} s, depth_step, fsmc, 6-DOF"
    one, wall_one = _rate(study, 1)
    two, wall_two = _rate(study, 2)
    ratio = two / one
    verdict = "met" if ratio >= SCALING_TARGET else "missed"
    return [
        BenchRow("sweep", "vehicle-runs/s, 1 local worker", one, "runs/s", f"{what}; {wall_one:.1f} s wall"),
        BenchRow("sweep", "vehicle-runs/s, 2 local workers", two, "runs/s", f"{wall_two:.1f} s wall"),
        BenchRow("sweep", "scaling 2 workers / 1", ratio, "x", f"target >= {SCALING_TARGET}x: {verdict}"),
    ]
