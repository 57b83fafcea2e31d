"""Gains tuned over an ensemble around an identified vehicle.

The ensemble: every value the identified file marks ``identified +- H`` (its 95 %
interval, :func:`station.identify.vehicle_file.intervals`) is drawn uniformly in
value +- H; every hydrodynamic value it does not mark (not identified: the prior's) gets
the control issue's spread (damping x0.5..1.5, added mass x0.7..1.3); a horizontal current
of uniform speed in [0, current_m_s] and direction; each member its own sensor-noise seed.

The search is the project's tuning procedure (station/review/tuning.py, ``tune_cases``: the
starting gains times log-uniform factors, a random round, a refining round and widening
rounds with the same budget per tuned gain, the same cost), flown over this ensemble; the
controller's model is the identified file.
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
from station.config.controller import ControllerConfig
from station.config.mission import load_mission
from station.config.vehicle import VehicleConfig
from station.review.batch import BatchSettings, VehicleCase
from station.review.tuning import AXIS_MISSIONS, TuningResult, TuningSettings, tune_cases
from station.sweep.engine import Executor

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
    executor: Executor | None = None,
) -> TuningResult:
    """The tuning procedure of station/review/tuning.py (:func:`tune_cases`: the same budget
    per tuned gain, widening, cost) over ``cases``, one axis at a time in the order given;
    sway follows surge."""
    missions = {axis: load_mission(AXIS_MISSIONS[axis]) for axis in axes}
    return tune_cases(config, nominal, cases, batch, settings, missions=missions, progress=progress, executor=executor)
