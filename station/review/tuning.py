"""The gain-tuning procedure: the same seeded search, budget per tuned gain and cost for
every controller, over an ensemble of vehicles unlike their file.

Entry point for any vehicle and spread: :func:`tune_ensemble`; :func:`tune_controller` is the
same with the batch settings given; :func:`tune_cases` is the search over any given list of
vehicles (``rov-station tune`` flies it over an ensemble around an identified file).

Per controller and per tuned axis, over ``vehicles`` vehicles drawn from the ensemble
(station.review.ensemble: damping, mass and added mass scaled around the file, a current
from any direction, own sensor noise; the same vehicles for every candidate and controller,
other seeds than the comparison's) and, with ``corners`` (the default), the ensemble's
worst-case vehicles for that axis and its followers (station.review.ensemble.corners: the
axis's damping at the low end with mass and added mass at either end, no current or the
largest along it, plus every damping low with mass high and the largest current across the
north leg, and every damping high with mass low), flying the mission that exercises the axis (surge:
paper_northbound, heave: depth_step, yaw: paper_yaw; sway has no mission of its own: it
flies surge's candidate factors in the surge search, holding while surge moves, and keeps
them). The controller's model is always the nominal file.

1. candidates are the starting gains times a factor per gain, log-uniform in
   [1/range_factor, range_factor]; candidate 0 is the starting gains themselves;
2. round 1 flies candidate 0 and ``random_per_gain`` x (number of tuned gains) random ones;
3. round 2 flies ``refine_per_gain`` x (number of tuned gains) around the best so far
   (log-normal factors of spread ``refine_spread``, inside the box), as one batch;
4. widening: while the best candidate has a gain within ``edge_margin`` (in natural log) of
   its box's edge, that gain's box is widened by ``range_factor`` on that side and one more
   refine round is flown around the best (at most ``max_widenings`` times; each round costs
   ``refine_per_gain`` x gains more, so the budget stays the same per tuned gain for every
   controller); gains still on an edge at the end are reported (``AxisTuning.on_edge``);
5. the lowest cost wins.

Cost of a candidate on axis i (one number, lower is better), from each scored vehicle's

    J = IAE_i / |step_i| + chatter_weight_s2 * mean dead-band-free command TV per s
        + limit_cycle_weight_s * p2p_i / limit_i

the mean over the scored vehicles (random and corners) plus ``worst_weight`` times the worst
one (:func:`robust_cost`). Why the worst: the shipped gains of 2026-12 were tuned on the mean
over 8 random vehicles and limit-cycled on 1-3 % of a 1,000-vehicle Monte Carlo, every such
vehicle with surge or sway damping at most x0.66 of the file's; 8 random vehicles rarely hold
one, and in a mean of many a single cycling vehicle (about 30 s of cost for a 1.5 m surge
cycle) is outweighed by small gains elsewhere. With the worst vehicle in the cost a candidate
that cycles on any corner loses to one that holds them all unless it is better by as much on
the mean. The corners carry no extra measurement latency although the random vehicles do:
measured, at damping x0.5 with 0.15 s on top every controller's untuned axes (yaw, heave)
limit-cycle as well, so such a corner would cost every candidate alike and rank none; the
judged ensemble (issue 11's) has no extra latency.

(seconds of full-step error, plus seconds squared times reversals per second, plus a second
per limit-cycle bound of peak-to-peak error over the last 5 s; with ``cycle_all_axes``, the
default, p2p_i / limit_i is the largest over the four controlled axes, since a surge gain can
start a heading cycle on the north leg); a vehicle that diverged, tripped a failsafe or
tipped over (roll or pitch beyond ``tip_limit_deg``, 60 deg) costs BAD_RUN_COST_S (100 s)
instead, so any candidate with fewer such vehicles wins, and the search still ranks
candidates when every one loses some vehicle.

Tuned gains: SMC and FSMC share c, eps, phi, ki; SMC adds k; FSMC adds k_min, k_max, slope_e,
slope_de; PID tunes kp, ki, kd. Limits (force_limit, output_limit, integral_limit), filters and
the switching function are structure, not gains, and are kept, with one exception set by the
procedure itself, the same for every controller: ``horizontal_force_limit_n`` (the results
page's tuning of the BlueROV2 Heavy: 70 N; default None, the starting file's, since a limit
belongs to a vehicle's thrust) becomes the surge and sway force limit (force_limit, PID's
output_limit) before the surge search.
Measured on the vehicles of the 1,000-vehicle Monte Carlo that tipped over on
paper_northbound (surge damping x0.5..0.6, some in a head current), with the gains of a
first robust re-tune at 90 N (corners and worst case, before this limit), on nine such
vehicles: SMC pitched to 90 deg on one (diverged) and 59 deg on another, PID to 81-90 deg on
four (all diverged): the hull driven to the speed at which it pitches over. At 70 N none
diverged (largest pitch SMC 26 deg, PID 63 deg), at 55 N the largest pitch was 15 deg; FSMC
diverged on none at 90 N (largest pitch 26 deg) or 70 N. A gain at 0 stays 0 (a factor cannot move it): start integral
action from a small positive ki.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from station.config.controller import ControllerConfig, controller_from_data
from station.config.mission import MissionConfig, load_mission
from station.review.batch import BatchSettings, VehicleCase, run_batch
from station.review.ensemble import TUNING_SPREAD, EnsembleSpread, corner_cases, ensemble_cases
from station.review.ensemble import corners as ensemble_corners
from station.review.evaluate import Evaluation, MetricSettings, evaluate
from station.sweep.engine import Executor
from vehicle.params import VehicleParams

TUNED_GAINS: dict[str, tuple[str, ...]] = {
    "fsmc": ("c", "eps", "phi", "ki", "k_min", "k_max", "slope_e", "slope_de"),
    "smc": ("c", "eps", "phi", "ki", "k"),
    "pid": ("kp", "ki", "kd"),
}
AXIS_MISSIONS: dict[str, str] = {"surge": "paper_northbound", "heave": "depth_step", "yaw": "paper_yaw"}
AXIS_INDEX = {"surge": 0, "sway": 1, "heave": 2, "yaw": 3}
FOLLOWS = {"sway": "surge"}  # axes without their own mission take another axis's factors


@dataclass(frozen=True, slots=True)
class TuningSettings:
    """The search: candidates per tuned gain in round 1 (random) and in each refine round, the
    starting factor box, the refine spread (natural log of the factor's standard deviation),
    the widening rounds and the edge margin (natural log), the cost's weights (s^2 on the
    chattering, s on the limit cycle), the ensemble (size and spread), the seed."""

    random_per_gain: int = 3
    refine_per_gain: int = 3
    range_factor: float = 4.0
    refine_spread: float = 0.35
    max_widenings: int = 2
    edge_margin: float = 0.05
    chatter_weight_s2: float = 0.5
    limit_cycle_weight_s: float = 1.0
    vehicles: int = 8
    spread: EnsembleSpread = TUNING_SPREAD
    seed: int = 0
    corners: bool = True
    worst_weight: float = 1.0
    cycle_all_axes: bool = True
    tip_limit_deg: float | None = 60.0
    horizontal_force_limit_n: float | None = None

    def budget(self, kind: str) -> int:
        """Candidates per axis without widening rounds: 1 + (random + refine) x gains."""
        return 1 + (self.random_per_gain + self.refine_per_gain) * len(TUNED_GAINS[kind])


@dataclass(frozen=True, slots=True)
class AxisTuning:
    """What the search found on one axis: the winning factors and gains, the cost of the
    starting gains against the tuned ones, the candidates flown, the final factor box per
    gain (low, high), and the gains still on an edge of it."""

    axis: str
    mission: str
    factors: dict[str, float]
    gains: dict[str, float]
    shipped_cost: float
    tuned_cost: float
    evaluations: int
    box: dict[str, tuple[float, float]] = field(default_factory=dict)
    on_edge: tuple[str, ...] = ()
    widenings: int = 0
    failed_runs: int = 0  # vehicles of the ensemble the winner lost (diverged or tripped)
    vehicles: int = 0  # vehicles each candidate flew (random and corners)
    corners: tuple[str, ...] = ()  # labels of the corner vehicles among them
    mean_cost: float = float("nan")  # the winner's mean J over the scored vehicles
    worst_cost: float = float("nan")  # the winner's worst J
    worst_vehicle: str = ""  # which vehicle that was ("random 3" or a corner's label)


@dataclass(frozen=True, slots=True)
class TuningResult:
    kind: str
    config: ControllerConfig
    axes: dict[str, AxisTuning] = field(default_factory=dict)


COST_METRICS = MetricSettings()
BAD_RUN_COST_S = 100.0


def robust_cost(per_vehicle: np.ndarray, worst_weight: float) -> np.ndarray:
    """Cost per candidate from J per (candidate, vehicle): the mean over the vehicles plus
    ``worst_weight`` times the worst (module docstring); shape (n_candidates,)."""
    per = np.asarray(per_vehicle, dtype=float)
    return per.mean(axis=1) + worst_weight * per.max(axis=1)


def run_cost(
    ev: Evaluation,
    axis: int,
    chatter_weight_s2: float,
    limit_cycle_weight_s: float = 0.0,
    cycle_axes: Sequence[int] | None = None,
    tip_limit_rad: float | None = None,
) -> np.ndarray:
    """J per run (see the module docstring); shape (N,). The limit-cycle term is the largest
    p2p / limit over ``cycle_axes`` (default: ``axis`` alone); with ``tip_limit_rad`` a run
    whose roll or pitch went beyond it (it tipped over) is a bad run too."""
    amplitude = abs(float(ev.step_amplitude[axis]))
    if amplitude == 0.0:
        raise ValueError(f"axis {axis}: the tuning mission has no step on this axis")
    j = ev.axes["iae"][..., axis] / amplitude + chatter_weight_s2 * ev.run["chatter_free_tv_per_s"]
    if limit_cycle_weight_s:
        watched = list(cycle_axes) if cycle_axes is not None else [axis]
        limit = np.asarray(COST_METRICS.limit_cycle_limit)[watched]
        j = j + limit_cycle_weight_s * (ev.axes["limit_cycle_p2p"][..., watched] / limit).max(axis=-1)
    bad = (ev.run["diverged"] > 0) | (ev.run["failsafe_events"] > 0) | ~np.isfinite(j)
    if tip_limit_rad is not None and ev.attitude:
        bad = bad | (ev.attitude["max_abs"] > tip_limit_rad).any(axis=-1)
    return np.where(bad, BAD_RUN_COST_S, j)


Box = dict[str, tuple[float, float]]  # natural-log bounds of each gain's factor


def _sample(
    keys: tuple[str, ...],
    rng: np.random.Generator,
    n: int,
    box: Box,
    spread: float,
    centre: Mapping[str, float] | None = None,
) -> list[dict[str, float]]:
    """``n`` factor sets: log-uniform in the box, or log-normal around ``centre`` (clipped)."""
    lo = np.array([box[k][0] for k in keys])
    hi = np.array([box[k][1] for k in keys])
    out = []
    for _ in range(n):
        if centre is None:
            logs = rng.uniform(lo, hi)
        else:
            logs = np.clip(np.log([centre[k] for k in keys]) + spread * rng.standard_normal(len(keys)), lo, hi)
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


@dataclass(frozen=True, slots=True)
class CandidateGroup:
    """Some candidates of one search round, every one flying every case (one task)."""

    configs: tuple[ControllerConfig, ...]
    mission: MissionConfig
    cases: tuple[VehicleCase, ...]
    batch: BatchSettings
    index: int
    settings: TuningSettings
    nominal: VehicleParams


def fly_candidates(group: CandidateGroup) -> np.ndarray:
    """Cost (n_candidates, n_cases) of a group: all of it as one batch, one block of rows per
    candidate. A vehicle's run does not depend on its neighbours in the batch, so groups flown
    apart give the same costs as one batch."""
    configs, cases = list(group.configs), list(group.cases)
    result = run_batch(group.mission, configs, cases * len(configs), group.batch, nominal=group.nominal)
    s = group.settings
    cycle_axes = tuple(AXIS_INDEX.values()) if s.cycle_all_axes else None
    tip = math.radians(s.tip_limit_deg) if s.tip_limit_deg is not None else None
    cost = run_cost(evaluate(result.signals()), group.index, s.chatter_weight_s2, s.limit_cycle_weight_s, cycle_axes, tip)
    return cost.reshape(len(configs), len(cases))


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
    executor: Executor | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """J of each factor set (applied to ``axes``) on each case, shape (n_sets, n_cases):
    every candidate flies every case, all as one batch (one block of rows per candidate).
    Also returns, per candidate, how many cases diverged or tripped (cost BAD_RUN_COST_S). With an
    ``executor`` (station.sweep.engine) the candidates fly in groups as its tasks, with the
    same costs."""
    configs = tuple(controller_from_data(_apply(data, axes, f), "<tuning>") for f in factor_sets)
    if executor is None:
        per = fly_candidates(CandidateGroup(configs, mission, tuple(cases), batch, index, settings, nominal))
    else:
        size = max(1, math.ceil(len(configs) / (2 * executor.workers)))  # two tasks a worker: balance
        groups = {
            f"{i:05d}": CandidateGroup(configs[i : i + size], mission, tuple(cases), batch, index, settings, nominal)
            for i in range(0, len(configs), size)
        }
        done = dict(executor.map(fly_candidates, groups))
        per = np.concatenate([done[k] for k in sorted(done)], axis=0)
    return per, (per >= BAD_RUN_COST_S).sum(axis=1)


LIMIT_KEYS = {"fsmc": "force_limit", "smc": "force_limit", "pid": "output_limit"}


def with_horizontal_limit(data: dict[str, Any], limit_n: float) -> dict[str, Any]:
    """A copy of controller data with the surge and sway force limit (N) set to ``limit_n``."""
    new = json.loads(json.dumps(data))
    for axis in ("surge", "sway"):
        new[axis][LIMIT_KEYS[new["kind"]]] = float(limit_n)
    return new


def _edges(factors: Mapping[str, float], box: Box, margin: float) -> dict[str, int]:
    """Gains whose factor sits within ``margin`` (log) of a box edge: -1 low, +1 high."""
    out = {}
    for key, factor in factors.items():
        log = math.log(factor)
        lo, hi = box[key]
        if log <= lo + margin:
            out[key] = -1
        elif log >= hi - margin:
            out[key] = 1
    return out


def tune_controller(
    config: ControllerConfig,
    vehicle: VehicleParams,
    batch: BatchSettings,
    settings: TuningSettings = TuningSettings(),
    *,
    missions: Mapping[str, MissionConfig] | None = None,
    progress: Callable[[str], None] | None = None,
    executor: Executor | None = None,
) -> TuningResult:
    """Run the procedure on one controller (starting from ``config``'s gains) for the
    station's ``vehicle`` over the ensemble of ``settings`` (its random vehicles and, with
    ``settings.corners``, each axis's corner vehicles: :func:`corner_sets`); returns the
    tuned configuration."""
    cases = ensemble_cases(vehicle, settings.vehicles, settings.spread, seed=settings.seed)
    axes = tuple(missions) if missions is not None else tuple(AXIS_MISSIONS)
    extra = corner_sets(vehicle, settings, axes) if settings.corners else None
    return tune_cases(
        config, vehicle, cases, batch, settings, missions=missions, progress=progress, executor=executor, corners=extra
    )


def corner_sets(vehicle: VehicleParams, settings: TuningSettings, axes: Sequence[str]) -> dict[str, list[tuple[str, VehicleCase]]]:
    """Per tuned axis, the corner vehicles of ``settings.spread`` for it and its followers
    (sway with surge), labelled (station.review.ensemble.corners)."""
    out = {}
    for axis in axes:
        dofs = (axis, *(a for a, lead in FOLLOWS.items() if lead == axis))
        found = ensemble_corners(settings.spread, dofs)
        out[axis] = list(zip([k.label for k in found], corner_cases(vehicle, found, seed=settings.seed), strict=True))
    return out


def tune_cases(
    config: ControllerConfig,
    nominal: VehicleParams,
    cases: Sequence[VehicleCase],
    batch: BatchSettings,
    settings: TuningSettings = TuningSettings(),
    *,
    missions: Mapping[str, MissionConfig] | None = None,
    progress: Callable[[str], None] | None = None,
    executor: Executor | None = None,
    corners: Mapping[str, Sequence[tuple[str, VehicleCase]]] | None = None,
) -> TuningResult:
    """The search itself over any given vehicles ``cases`` (the station's model: ``nominal``),
    one axis at a time in the order of ``missions`` (default: AXIS_MISSIONS), each flying with
    the other axes at their starting gains; ``corners`` adds, per axis, labelled vehicles
    scored with them (:func:`corner_sets`); ``settings`` gives the search and the cost (its
    ``vehicles``, ``spread`` and ``corners`` are not used here)."""
    keys = tuple(k for k in TUNED_GAINS[config.kind])
    data = config.model_dump(mode="json")
    if settings.horizontal_force_limit_n is not None and "surge" in (missions or AXIS_MISSIONS):
        data = with_horizontal_limit(data, settings.horizontal_force_limit_n)
    missions = missions or {axis: load_mission(name) for axis, name in AXIS_MISSIONS.items()}
    rng = np.random.default_rng([settings.seed, list(TUNED_GAINS).index(config.kind)])
    random_cases = list(cases)
    n_random = settings.random_per_gain * len(keys)
    n_refine = settings.refine_per_gain * len(keys)
    results: dict[str, AxisTuning] = {}
    tuned = data
    for axis, mission in missions.items():
        followers = tuple(a for a, lead in FOLLOWS.items() if lead == axis)
        index = AXIS_INDEX[axis]
        lim = math.log(settings.range_factor)
        box: Box = dict.fromkeys(keys, (-lim, lim))
        start = data  # each axis flies with the other axes at their starting gains
        bad: list[int] = []
        labelled = list((corners or {}).get(axis, ()))
        case_list = random_cases + [case for _, case in labelled]
        names = [f"random {i}" for i in range(len(random_cases))] + [label for label, _ in labelled]
        rows: list[np.ndarray] = []

        def fly(
            factor_sets: list[dict[str, float]],
            what: str,
            start: dict[str, Any] = start,
            bad: list[int] = bad,
            case_list: list[VehicleCase] = case_list,
            rows: list[np.ndarray] = rows,
        ) -> list[float]:
            if progress is not None:
                progress(f"{config.kind} {axis}: {what} ({len(factor_sets)} candidates x {len(case_list)} vehicles)")
            per, failed = _fly(start, (axis, *followers), factor_sets, mission, case_list, batch, index, settings, nominal, executor)
            bad.extend(int(f) for f in failed)
            rows.extend(per)
            return [float(c) for c in robust_cost(per, settings.worst_weight)]

        candidates = [dict.fromkeys(keys, 1.0)] + _sample(keys, rng, n_random, box, settings.refine_spread)
        costs = fly(candidates, "round 1")
        if n_refine:
            best = int(np.argmin(costs))
            second = _sample(keys, rng, n_refine, box, settings.refine_spread, centre=candidates[best])
            costs += fly(second, "round 2")
            candidates += second
        widenings = 0
        while n_refine and widenings < settings.max_widenings:
            best = int(np.argmin(costs))
            edges = _edges(candidates[best], box, settings.edge_margin)
            if not edges:
                break
            for key, side in edges.items():
                lo, hi = box[key]
                box[key] = (lo - lim, hi) if side < 0 else (lo, hi + lim)
            widenings += 1
            extra = _sample(keys, rng, n_refine, box, 2.0 * settings.refine_spread, centre=candidates[best])
            costs += fly(extra, f"widening {widenings} ({', '.join(sorted(edges))})")
            candidates += extra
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
            box={k: (math.exp(lo), math.exp(hi)) for k, (lo, hi) in box.items()},
            on_edge=tuple(sorted(_edges(factors, box, settings.edge_margin))),
            widenings=widenings,
            failed_runs=bad[best],
            vehicles=len(case_list),
            corners=tuple(label for label, _ in labelled),
            mean_cost=float(rows[best].mean()),
            worst_cost=float(rows[best].max()),
            worst_vehicle=names[int(np.argmax(rows[best]))],
        )
    return TuningResult(config.kind, controller_from_data(tuned, "<tuned>"), results)


def tune_ensemble(
    config: ControllerConfig,
    vehicle: VehicleParams,
    spread: EnsembleSpread = TUNING_SPREAD,
    settings: TuningSettings = TuningSettings(),
    *,
    batch: BatchSettings | None = None,
    missions: Mapping[str, MissionConfig] | None = None,
    progress: Callable[[str], None] | None = None,
    executor: Executor | None = None,
) -> TuningResult:
    """Gains for ``vehicle`` (the station's file, any vehicle) that hold over ``spread``
    (station.review.ensemble), starting from ``config``: :func:`tune_controller` with the
    spread in the settings and the batch settings of the shipped sim station file by default.
    Write the result with :func:`write_tuned`."""
    from dataclasses import replace

    chosen = replace(settings, spread=spread)
    batch = batch or BatchSettings.from_station("sim")
    return tune_controller(config, vehicle, batch, chosen, missions=missions, progress=progress, executor=executor)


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


def write_tuned(result: TuningResult, path: Path, settings: TuningSettings, command: str, notes: Sequence[str] = ()) -> Path:
    """Write the tuned controller file with a header saying how it was made (``notes``: more
    header lines, e.g. the axes kept from an earlier tuning)."""
    per_gain = settings.random_per_gain + settings.refine_per_gain
    header = [
        f"Tuned {result.kind} gains: written by `{command}`; do not edit by hand.",
        f"Procedure: station/review/tuning.py (seed {settings.seed}, {per_gain} candidates per tuned gain and axis"
        f" + 1, up to {settings.max_widenings} widening rounds,",
        f"over {settings.vehicles} vehicles: {settings.spread.describe()}"
        + ("; and each axis's corner vehicles of that spread (station/review/ensemble.py corners)" if settings.corners else "")
        + ";",
        f"starting box [1/{settings.range_factor:g}, {settings.range_factor:g}] of the starting gains,"
        f" cost mean + {settings.worst_weight:g} x worst over the vehicles of IAE/|step| + {settings.chatter_weight_s2:g} s^2"
        f" x dead-band-free command TV/s + {settings.limit_cycle_weight_s:g} s x p2p/limit"
        + (" (largest over surge, sway, heave, yaw)" if settings.cycle_all_axes else "")
        + ("" if settings.tip_limit_deg is None else f"; 100 s for a run that diverged or tipped beyond {settings.tip_limit_deg:g} deg")
        + ")"
        + (
            f"; surge and sway force limit set to {settings.horizontal_force_limit_n:g} N before the surge search."
            if settings.horizontal_force_limit_n is not None and "surge" in result.axes
            else "."
        ),
    ]
    for tuning in result.axes.values():
        edge = f", on the box edge: {', '.join(tuning.on_edge)}" if tuning.on_edge else ""
        header.append(
            f"{tuning.axis} on {tuning.mission}: cost {tuning.shipped_cost:.4g} (start) -> {tuning.tuned_cost:.4g}"
            f" (tuned), {tuning.evaluations} candidates x {tuning.vehicles} vehicles ({len(tuning.corners)} corners),"
            f" worst {tuning.worst_cost:.4g} ({tuning.worst_vehicle}){edge}"
        )
    header.extend(notes)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(controller_toml(result.config, "\n".join(header)))
    return path
