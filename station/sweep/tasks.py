"""A study cut into tasks: design points, their vehicle ensembles, and the batch each task flies.

Every task is self-contained and picklable (it carries the resolved controller, mission,
vehicles and batch settings, never a path a remote worker might not have), has a key made
from its parameters and seed, and is flown by :func:`run_task`, a pure function of the task.

Seeds: the vehicles of a point come from a seed derived from the study seed and the point's
*non-controller* parameters (mission and factors), so every controller of the study flies the
same vehicles, currents and sensor noise (common random numbers), and a task's rows do not
depend on how the study is cut or on which worker runs it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sim.perturb import scale_vehicle
from station.config.controller import ControllerConfig, controller_from_data, load_controller
from station.config.mission import MissionConfig, load_mission
from station.config.vehicle import load_vehicle
from station.paths import shipped
from station.review.batch import BatchSettings, VehicleCase, monte_carlo_cases, run_batch
from station.review.evaluate import evaluate
from station.sweep.study import FACTOR_NAMES, StudyConfig
from vehicle.params import VehicleParams

AXES = ("surge", "sway", "heave", "yaw")


@dataclass(frozen=True, slots=True)
class Point:
    """One point of the design: the controller (entry name and gain overrides), the mission
    and one value per factor (see :mod:`station.sweep.study`)."""

    index: int
    controller: str
    gains: tuple[tuple[str, float], ...]
    mission: str
    factors: tuple[tuple[str, float], ...]

    def parameters(self) -> dict[str, Any]:
        """Flat columns for the results table."""
        out: dict[str, Any] = {"point": self.index, "controller": self.controller, "mission": self.mission}
        out.update({f"gain.{k}": v for k, v in self.gains})
        out.update(dict(self.factors))
        return out


@dataclass(frozen=True, slots=True)
class Task:
    """``count`` vehicles (``first`` .. ``first + count - 1`` of the point's ensemble) flying
    one point. ``key`` identifies the task across runs of the same study."""

    key: str
    point: Point
    first: int
    count: int
    ensemble_seed: int
    controller: ControllerConfig
    mission: MissionConfig
    station_vehicle: VehicleParams
    sim_vehicle: VehicleParams
    ensemble_size: int
    batch: BatchSettings
    duration_s: float | None
    metrics: tuple[str, ...] | None


def _digest(data: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def _with_gains(config: ControllerConfig, gains: Sequence[tuple[str, float]], source: str) -> ControllerConfig:
    if not gains:
        return config
    data = config.model_dump()
    for key, value in gains:
        axis, _, gain = key.partition(".")
        if gain not in data[axis]:
            raise ValueError(f"{source}: gains.{key}: {config.kind} has no gain {gain!r} on {axis} (has {', '.join(data[axis])})")
        data[axis][gain] = float(value)
    return controller_from_data(data, f"{source} with {dict(gains)}")


def _grid(values: Mapping[str, Sequence[float]]) -> list[tuple[tuple[str, float], ...]]:
    keys = sorted(values)
    return [tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(values[k] for k in keys))]


def _random(values: Mapping[str, Sequence[float]], samples: int, rng: np.random.Generator) -> list[tuple[tuple[str, float], ...]]:
    keys = sorted(values)
    out = []
    for _ in range(samples):
        out.append(tuple((k, float(rng.uniform(values[k][0], values[k][-1]))) for k in keys))
    return out


def design_points(study: StudyConfig) -> list[Point]:
    """Every point of the study, in a fixed order (controllers, missions, then the design)."""
    factors = {name: list(getattr(study.factors, name)) for name in FACTOR_NAMES}
    points: list[Point] = []
    for c_index, entry in enumerate(study.controllers):
        for mission in study.missions:
            if study.design.kind == "grid":
                combos = [(g, f) for g in _grid(entry.gains) for f in _grid(factors)]
            else:
                assert study.design.samples is not None
                rng = np.random.default_rng([study.seed, c_index, study.missions.index(mission)])
                gains = _random(entry.gains, study.design.samples, rng) if entry.gains else [()] * study.design.samples
                combos = list(zip(gains, _random(factors, study.design.samples, rng), strict=True))
            for g, f in combos:
                points.append(Point(len(points), entry.name, g, mission, f))
    return points


def build_tasks(study: StudyConfig) -> list[Task]:
    """Resolve every file once and cut each point's ensemble into tasks."""
    station_vehicle = load_vehicle(shipped("vehicles", study.vehicle)).to_params()
    sim_base = load_vehicle(shipped("vehicles", study.sim_vehicle)).to_params() if study.sim_vehicle else station_vehicle
    batch = BatchSettings.from_station(study.station, plant=study.plant)
    controllers = {e.name: load_controller(e.name) for e in study.controllers}
    missions = {m: load_mission(m) for m in study.missions}
    metrics = tuple(study.metrics) if study.metrics is not None else None
    common = {
        "vehicle": study.vehicle,
        "sim_vehicle": study.sim_vehicle,
        "station": study.station,
        "plant": study.plant,
        "duration_s": study.duration_s,
        "study_seed": study.seed,
        "ensemble": study.vehicles_per_point,
    }
    tasks: list[Task] = []
    for point in design_points(study):
        controller = _with_gains(controllers[point.controller], point.gains, point.controller)
        seed_data = {**common, "mission": point.mission, "factors": point.factors}
        ensemble_seed = int(_digest(seed_data)[:12], 16)
        for first in range(0, study.vehicles_per_point, study.vehicles_per_task):
            count = min(study.vehicles_per_task, study.vehicles_per_point - first)
            key_data = {**seed_data, "controller": point.controller, "gains": point.gains, "first": first, "count": count}
            tasks.append(
                Task(
                    key=_digest(key_data)[:20],
                    point=point,
                    first=first,
                    count=count,
                    ensemble_seed=ensemble_seed,
                    controller=controller,
                    mission=missions[point.mission],
                    station_vehicle=station_vehicle,
                    sim_vehicle=sim_base,
                    ensemble_size=study.vehicles_per_point,
                    batch=batch,
                    duration_s=study.duration_s,
                    metrics=metrics,
                )
            )
    return tasks


def ensemble(task: Task) -> list[VehicleCase]:
    """The point's whole ensemble (cheap: parameters only); the task flies a slice of it."""
    f = dict(task.point.factors)
    base = scale_vehicle(
        task.sim_vehicle,
        damping=f.get("damping_scale", 1.0),
        mass=f.get("mass_scale", 1.0),
        added_mass=f.get("added_mass_scale", 1.0),
    )
    return monte_carlo_cases(
        base, task.ensemble_size, perturb=f.get("perturb", 0.0), current_m_s=f.get("current_m_s", 0.0), seed=task.ensemble_seed
    )


def metric_columns(ev: Any) -> dict[str, np.ndarray]:
    """Every metric of an Evaluation as (N,) columns: ``axis.metric``, ``thruster.name.metric``
    is left out (per-thruster detail belongs to a run report), ``run.metric``."""
    cols: dict[str, np.ndarray] = {}
    for name, values in ev.axes.items():
        arr = np.atleast_2d(np.asarray(values, dtype=float))
        for i, axis in enumerate(AXES):
            cols[f"{axis}.{name}"] = arr[:, i]
    for name, values in ev.run.items():
        cols[f"run.{name}"] = np.atleast_1d(np.asarray(values, dtype=float))
    return cols


def run_task(task: Task) -> dict[str, list[Any]]:
    """Fly one task as one batch; one row per vehicle-run: the point's parameters, the
    vehicle's index and seed, the task key, and the metrics (NaN where undefined)."""
    cases = ensemble(task)[task.first : task.first + task.count]
    result = run_batch(task.mission, task.controller, cases, task.batch, nominal=task.station_vehicle, duration_s=task.duration_s)
    cols = metric_columns(evaluate(result.signals()))
    if task.metrics is not None:
        missing = [m for m in task.metrics if m not in cols]
        if missing:
            raise ValueError(f"metrics {missing}: not produced; known metrics: {', '.join(sorted(cols))}")
        cols = {m: cols[m] for m in task.metrics}
    rows: dict[str, list[Any]] = {k: [v] * task.count for k, v in task.point.parameters().items()}
    rows["vehicle"] = list(range(task.first, task.first + task.count))
    rows["noise_seed"] = [c.noise_seed for c in cases]
    rows["current_north_m_s"] = [c.current_ned_m_s[0] for c in cases]
    rows["current_east_m_s"] = [c.current_ned_m_s[1] for c in cases]
    rows["task"] = [task.key] * task.count
    for name, values in cols.items():
        rows[name] = [float(v) if math.isfinite(v) else math.nan for v in values]
    return rows
