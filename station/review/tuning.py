"""The gain-tuning procedure: the same seeded search, budget and cost for every controller.

Per controller and per tuned axis, on the nominal vehicle in ``vehicles`` realisations of
sensor noise and of a current up to ``current_m_s`` (random direction; the same
realisations for every candidate and controller, and other seeds than the comparison's),
over the mission that exercises the axis (surge: paper_northbound, heave:
depth_step, yaw: paper_yaw; sway has no mission of its own: it flies surge's candidate
factors in the surge search, holding its position while surge moves, and keeps them):

1. candidates are the shipped gains times a factor per gain, log-uniform in
   [1/range_factor, range_factor]; candidate 0 is the shipped gains themselves;
2. round 1 flies candidate 0 and ``random_candidates`` random ones as one batch;
3. round 2 flies ``refine_candidates`` around the best so far (log-normal factors of spread
   ``refine_spread``, kept inside the same box), as one batch;
4. the lowest cost wins.

Cost of a candidate on axis i (one number, lower is better): the mean over the realisations of

    J = IAE_i / |step_i| + chatter_weight_s2 * mean thruster command total variation per s

(seconds of full-step error, plus seconds squared times reversals per second); J = inf for a
run that diverged or tripped a failsafe, so one such run rules the candidate out.

Tuned gains: SMC and FSMC share c, eps, phi; SMC adds k; FSMC adds k_min, k_max, slope_e,
slope_de; PID tunes kp, ki, kd. Limits (force_limit, output_limit, integral_limit) and the
switching function are structure, not gains, and are kept. Every controller gets the same
budget: 1 + random + refine candidates per axis, each flown on the same ``vehicles``
realisations.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from station.config.controller import ControllerConfig, controller_from_data
from station.config.mission import MissionConfig, load_mission
from station.review.batch import BatchSettings, VehicleCase, monte_carlo_cases, run_batch
from station.review.evaluate import Evaluation, evaluate
from vehicle.params import VehicleParams

TUNED_GAINS: dict[str, tuple[str, ...]] = {
    "fsmc": ("c", "eps", "phi", "k_min", "k_max", "slope_e", "slope_de"),
    "smc": ("c", "eps", "phi", "k"),
    "pid": ("kp", "ki", "kd"),
}
AXIS_MISSIONS: dict[str, str] = {"surge": "paper_northbound", "heave": "depth_step", "yaw": "paper_yaw"}
AXIS_INDEX = {"surge": 0, "sway": 1, "heave": 2, "yaw": 3}
FOLLOWS = {"sway": "surge"}  # axes without their own mission take another axis's factors


@dataclass(frozen=True, slots=True)
class TuningSettings:
    """The search: sizes of the two rounds, the factor box, the round-2 spread (natural log
    of the factor's standard deviation), the cost's chattering weight (s^2), the number of
    noise/current realisations each candidate flies and their current (m/s), the seed."""

    random_candidates: int = 24
    refine_candidates: int = 24
    range_factor: float = 4.0
    refine_spread: float = 0.35
    chatter_weight_s2: float = 0.5
    vehicles: int = 8
    current_m_s: float = 0.1
    seed: int = 0

    @property
    def budget(self) -> int:
        return 1 + self.random_candidates + self.refine_candidates


@dataclass(frozen=True, slots=True)
class AxisTuning:
    """What the search found on one axis: the winning factors and gains, and the cost of
    the shipped gains against the tuned ones."""

    axis: str
    mission: str
    factors: dict[str, float]
    gains: dict[str, float]
    shipped_cost: float
    tuned_cost: float
    evaluations: int


@dataclass(frozen=True, slots=True)
class TuningResult:
    kind: str
    config: ControllerConfig
    axes: dict[str, AxisTuning] = field(default_factory=dict)


def run_cost(ev: Evaluation, axis: int, chatter_weight_s2: float) -> np.ndarray:
    """J per run (see the module docstring); shape (N,)."""
    amplitude = abs(float(ev.step_amplitude[axis]))
    if amplitude == 0.0:
        raise ValueError(f"axis {axis}: the tuning mission has no step on this axis")
    j = ev.axes["iae"][..., axis] / amplitude + chatter_weight_s2 * ev.run["chatter_tv_per_s"]
    bad = (ev.run["diverged"] > 0) | (ev.run["failsafe_events"] > 0) | ~np.isfinite(j)
    return np.where(bad, np.inf, j)


def _sample(
    keys: tuple[str, ...],
    rng: np.random.Generator,
    n: int,
    settings: TuningSettings,
    centre: Mapping[str, float] | None = None,
) -> list[dict[str, float]]:
    """``n`` factor sets: log-uniform in the box, or log-normal around ``centre`` (clipped)."""
    lim = math.log(settings.range_factor)
    out = []
    for _ in range(n):
        if centre is None:
            logs = rng.uniform(-lim, lim, len(keys))
        else:
            logs = np.clip(
                np.log([centre[k] for k in keys]) + settings.refine_spread * rng.standard_normal(len(keys)),
                -lim,
                lim,
            )
        out.append({k: float(math.exp(v)) for k, v in zip(keys, logs, strict=True)})
    return out


def _apply(data: dict[str, Any], axes: tuple[str, ...], factors: Mapping[str, float]) -> dict[str, Any]:
    """A copy of controller data with each named gain of ``axes`` scaled by its factor;
    FSMC's k_min and k_max are put in order if the factors crossed them."""
    new = json.loads(json.dumps(data))
    for axis in axes:
        table = new[axis]
        for key, factor in factors.items():
            if table.get(key) is not None:
                table[key] = float(f"{float(table[key]) * factor:.4g}")  # 4 significant digits, as written
        if "k_min" in table and table["k_min"] > table["k_max"]:
            table["k_min"], table["k_max"] = table["k_max"], table["k_min"]
    return new


def _fly(
    data: dict[str, Any],
    axes: tuple[str, ...],
    factor_sets: list[dict[str, float]],
    mission: MissionConfig,
    cases: list[VehicleCase],
    batch: BatchSettings,
    index: int,
    settings: TuningSettings,
    nominal: VehicleParams,
) -> np.ndarray:
    """The cost of each factor set (applied to ``axes``): every candidate flies every case,
    all as one batch (one block of rows per candidate); mean over the cases."""
    configs = [controller_from_data(_apply(data, axes, f), "<tuning>") for f in factor_sets]
    result = run_batch(mission, configs, cases * len(configs), batch, nominal=nominal)
    cost = run_cost(evaluate(result.signals()), index, settings.chatter_weight_s2)
    return cost.reshape(len(configs), len(cases)).mean(axis=1)


def tune_controller(
    config: ControllerConfig,
    vehicle: VehicleParams,
    batch: BatchSettings,
    settings: TuningSettings = TuningSettings(),
    *,
    missions: Mapping[str, MissionConfig] | None = None,
    progress: Callable[[str], None] | None = None,
) -> TuningResult:
    """Run the procedure on one controller; returns the tuned configuration."""
    keys = TUNED_GAINS[config.kind]
    data = config.model_dump(mode="json")
    missions = missions or {axis: load_mission(name) for axis, name in AXIS_MISSIONS.items()}
    rng = np.random.default_rng([settings.seed, list(TUNED_GAINS).index(config.kind)])
    cases = monte_carlo_cases(vehicle, settings.vehicles, perturb=0.0, current_m_s=settings.current_m_s, seed=settings.seed)
    results: dict[str, AxisTuning] = {}
    tuned = data
    for axis, mission in missions.items():
        followers = tuple(a for a, lead in FOLLOWS.items() if lead == axis)
        index = AXIS_INDEX[axis]

        if progress is not None:
            n_first = 1 + settings.random_candidates
            progress(f"{config.kind} {axis}: round 1 ({n_first} candidates x {settings.vehicles})")
        first = [dict.fromkeys(keys, 1.0)] + _sample(keys, rng, settings.random_candidates, settings)
        costs = list(_fly(data, (axis, *followers), first, mission, cases, batch, index, settings, vehicle))
        best = int(np.argmin(costs))
        second = _sample(keys, rng, settings.refine_candidates, settings, centre=first[best])
        if second:
            if progress is not None:
                progress(f"{config.kind} {axis}: round 2 ({len(second)} candidates x {settings.vehicles})")
            costs += list(_fly(data, (axis, *followers), second, mission, cases, batch, index, settings, vehicle))
        candidates = first + second
        best = int(np.argmin(costs))
        factors = candidates[best]
        tuned = _apply(tuned, (axis, *followers), factors)
        results[axis] = AxisTuning(
            axis=axis,
            mission=mission.name,
            factors=factors,
            gains={k: tuned[axis][k] for k in keys if tuned[axis].get(k) is not None},
            shipped_cost=float(costs[0]),
            tuned_cost=float(costs[best]),
            evaluations=len(candidates),
        )
    return TuningResult(config.kind, controller_from_data(tuned, "<tuned>"), results)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float | int):
        return repr(float(value))
    if isinstance(value, str):
        return json.dumps(value)
    raise TypeError(f"cannot write {type(value).__name__} to a controller file")


def controller_toml(config: ControllerConfig, header: str = "") -> str:
    """A controller file (TOML) for ``config``; ``header`` lines become comments."""
    data = config.model_dump(mode="json")
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    tables = []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif value is not None:
            lines.append(f"{key} = {_toml_value(value)}")
    for name, table in tables:
        lines.append("")
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items() if v is not None)
    return "\n".join(lines) + "\n"


def write_tuned(result: TuningResult, path: Path, settings: TuningSettings, command: str) -> Path:
    """Write the tuned controller file with a header saying how it was made."""
    header = [
        f"Tuned {result.kind} gains: written by `{command}`; do not edit by hand.",
        f"Procedure: station/review/tuning.py (seed {settings.seed}, {settings.budget} candidates per axis"
        f" x {settings.vehicles} noise/current realisations,",
        f"factors in [1/{settings.range_factor:g}, {settings.range_factor:g}] of the shipped gains,"
        f" cost IAE/|step| + {settings.chatter_weight_s2:g} s^2 x command TV/s).",
    ]
    for tuning in result.axes.values():
        header.append(f"{tuning.axis} on {tuning.mission}: cost {tuning.shipped_cost:.4g} (shipped) -> {tuning.tuned_cost:.4g} (tuned)")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(controller_toml(result.config, "\n".join(header)))
    return path
