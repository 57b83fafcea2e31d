"""Gains tuned over an ensemble around an identified vehicle.

The ensemble: every value the identified file marks ``identified +- H`` (its 95 %
interval, :func:`station.identify.vehicle_file.intervals`) is drawn uniformly in
value +- H; every hydrodynamic value it does not mark (not identified: the prior's) gets
the control issue's spread (damping x0.5..1.5, added mass x0.7..1.3); a horizontal current
of uniform speed in [0, current_m_s] and direction; each member its own sensor-noise seed.

The search is the project's tuning procedure (station/review/tuning.py: shipped gains times
log-uniform factors, a random round and a refining round, the same cost), flown over this
ensemble instead of the nominal vehicle; the controller's model is the identified file.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sim.params import VehicleParams
from station.config.base import validate_data
from station.config.controller import ControllerConfig, controller_from_data
from station.config.mission import load_mission
from station.config.vehicle import VehicleConfig
from station.review.batch import BatchSettings, VehicleCase
from station.review.tuning import (
    AXIS_INDEX,
    AXIS_MISSIONS,
    FOLLOWS,
    TUNED_GAINS,
    AxisTuning,
    TuningResult,
    TuningSettings,
    _apply,
    _fly,
    _sample,
)

UNIDENTIFIED_SPREAD = {"added_mass": 0.3, "linear_damping": 0.5, "quadratic_damping": 0.5}


@dataclass(frozen=True)
class EnsembleSettings:
    members: int = 8
    current_m_s: float = 0.1
    seed: int = 0


def ensemble(config: VehicleConfig, spread: Mapping[str, float], settings: EnsembleSettings) -> list[VehicleCase]:
    """``settings.members`` vehicles around ``config`` (see the module docstring)."""
    if settings.members < 1:
        raise ValueError(f"members = {settings.members}: expected at least 1")
    rng = np.random.default_rng(settings.seed)
    base = json.loads(config.model_dump_json())
    cases = []
    for i in range(settings.members):
        data = json.loads(json.dumps(base))
        for table, frac in UNIDENTIFIED_SPREAD.items():
            for key, value in data[table].items():
                half = spread.get(f"{table}.{key}")
                if half is not None:
                    data[table][key] = min(float(value + rng.uniform(-half, half)), 0.0)
                else:
                    data[table][key] = float(value * rng.uniform(1.0 - frac, 1.0 + frac))
        if "buoyancy_n" in spread:
            data["buoyancy_n"] = float(data["buoyancy_n"] + rng.uniform(-1, 1) * spread["buoyancy_n"])
        for j, thruster in enumerate(data["thrusters"]):
            half = spread.get(f"thrusters[{j}].time_constant_s")
            if half is not None:
                thruster["time_constant_s"] = max(float(thruster["time_constant_s"] + rng.uniform(-half, half)), 0.01)
        params = validate_data(VehicleConfig, data, "<ensemble>").to_params()
        speed = rng.uniform(0.0, settings.current_m_s)
        angle = rng.uniform(-math.pi, math.pi)
        cases.append(VehicleCase(dataclasses.replace(params, name=f"{params.name}#{i}"),
                                 (float(speed * math.cos(angle)), float(speed * math.sin(angle)), 0.0),
                                 int(rng.integers(0, 2**31 - 1))))
    return cases


def tune_over(
    config: ControllerConfig,
    nominal: VehicleParams,
    cases: Sequence[VehicleCase],
    batch: BatchSettings,
    settings: TuningSettings,
    axes: Sequence[str] = tuple(AXIS_MISSIONS),
    progress: Callable[[str], None] | None = None,
) -> TuningResult:
    """The tuning procedure of station/review/tuning.py over ``cases`` (one axis at a time,
    in the order given; sway follows surge)."""
    keys = TUNED_GAINS[config.kind]
    data = config.model_dump(mode="json")
    rng = np.random.default_rng([settings.seed, list(TUNED_GAINS).index(config.kind)])
    results: dict[str, AxisTuning] = {}
    tuned = data
    case_list = list(cases)
    for axis in axes:
        mission = load_mission(AXIS_MISSIONS[axis])
        followers = tuple(a for a, lead in FOLLOWS.items() if lead == axis)
        index = AXIS_INDEX[axis]
        if progress is not None:
            progress(f"{config.kind} {axis}: round 1 ({1 + settings.random_candidates} candidates x {len(case_list)})")
        first = [dict.fromkeys(keys, 1.0)] + _sample(keys, rng, settings.random_candidates, settings)
        costs = list(_fly(tuned, (axis, *followers), first, mission, case_list, batch, index, settings, nominal))
        best = int(np.argmin(costs))
        second = _sample(keys, rng, settings.refine_candidates, settings, centre=first[best])
        if second:
            if progress is not None:
                progress(f"{config.kind} {axis}: round 2 ({len(second)} candidates x {len(case_list)})")
            costs += list(_fly(tuned, (axis, *followers), second, mission, case_list, batch, index, settings, nominal))
        candidates = first + second
        best = int(np.argmin(costs))
        tuned = _apply(tuned, (axis, *followers), candidates[best])
        results[axis] = AxisTuning(
            axis=axis, mission=mission.name, factors=candidates[best],
            gains={k: tuned[axis][k] for k in keys if tuned[axis].get(k) is not None},
            shipped_cost=float(costs[0]), tuned_cost=float(costs[best]), evaluations=len(candidates),
        )
    return TuningResult(config.kind, controller_from_data(tuned, "<tuned>"), results)
