"""The same scenario for several controllers: one nominal vehicle, or a Monte Carlo batch.

``compare`` flies the mission with each controller through :mod:`station.review.batch`
(the same vehicles, currents and noise for every controller) and keeps, per controller,
the per-run metrics and the error envelopes over time; ``write_compare`` turns that into
``compare.json``, ``compare.md`` and the figures.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from station.config.controller import ControllerConfig, load_controller
from station.config.mission import MissionConfig
from station.control.types import AXES
from station.paths import shipped
from station.review import plots
from station.review.batch import BatchSettings, monte_carlo_cases, nominal_case, run_batch
from station.review.ensemble import EnsembleSpread, ensemble_cases
from station.review.evaluate import (
    AXIS_METRICS,
    RUN_METRICS,
    Evaluation,
    MetricSettings,
    evaluate,
    tracking_error,
    window_mask,
)
from station.review.metrics import steady_state_error, swings
from station.sweep.batches import run_batch_on
from station.sweep.engine import Executor
from vehicle.params import VehicleParams

Progress = Callable[[str, int, int], None]
QUANTILES = (5.0, 50.0, 95.0)


@dataclass(frozen=True, slots=True)
class ControllerSpec:
    """A controller to compare: its label in tables and plots, its configuration, its file."""

    label: str
    config: ControllerConfig
    source: str


def resolve_controllers(names: str | Sequence[str]) -> list[ControllerSpec]:
    """Shipped names (``fsmc``) or controller file paths, comma-separated or as a list.
    Labels are the file stems; a repeated stem gets its position appended."""
    items = [n.strip() for n in names.split(",")] if isinstance(names, str) else [str(n) for n in names]
    items = [n for n in items if n]
    if not items:
        raise ValueError("controllers: expected at least one name or file, e.g. fsmc,smc,pid")
    specs: list[ControllerSpec] = []
    seen: set[str] = set()
    for i, item in enumerate(items):
        path = shipped("controllers", item)
        label = path.stem if path.stem not in seen else f"{path.stem}-{i + 1}"
        seen.add(label)
        specs.append(ControllerSpec(label, load_controller(path), str(path)))
    return specs


@dataclass(frozen=True, slots=True)
class CompareSettings:
    """runs: 1 flies the nominal vehicle; more is a Monte Carlo over perturbed vehicles
    (mass, added mass, damping uniform in +-perturb, current magnitude uniform in
    [0, current_m_s] with a random direction, own sensor noise). With runs = 1 the current
    flows east at current_m_s. seed fixes vehicles, currents and noise."""

    runs: int = 1
    perturb: float = 0.3
    current_m_s: float = 0.0
    seed: int = 0
    duration_s: float | None = None
    batch: BatchSettings = field(default_factory=BatchSettings)
    metrics: MetricSettings = field(default_factory=MetricSettings)
    spread: EnsembleSpread | None = None  # Monte Carlo over this ensemble instead of +-perturb

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError(f"runs = {self.runs}: expected at least 1")
        if not (0.0 <= self.perturb < 1.0):
            raise ValueError(f"perturb = {self.perturb}: expected a fraction in [0, 1)")
        if not (math.isfinite(self.current_m_s) and self.current_m_s >= 0.0):
            raise ValueError(f"current = {self.current_m_s} m/s: expected a finite speed >= 0")


@dataclass(frozen=True, slots=True)
class ControllerOutcome:
    """One controller's runs: per-run metrics, and over time (T, 4) the median error, the
    5/50/95 % error band (3, T, 4), the median position and the median reaching gain k;
    per run, the horizontal distance (m) between the true and the estimated position at the
    end (the dead-reckoning error the controller cannot see), and (N, 4) the steady-state
    error of the estimate against the reference (the controller's own error: what it acts on;
    the true error, in ``evaluation``, adds the estimator's drift to it)."""

    spec: ControllerSpec
    evaluation: Evaluation
    band: np.ndarray
    median_position: np.ndarray
    median_k: np.ndarray
    wall_s: float
    final_estimate_error_m: np.ndarray
    estimate_steady_state: np.ndarray | None = None
    limit_cycle_swings: np.ndarray | None = None  # (N, 4) station.review.metrics.swings of the true error


def drawn_vehicles(file: VehicleParams, cases: Sequence[Any]) -> np.ndarray:
    """(N, 7) what each flown vehicle was, as drawn: quadratic damping of surge, sway, heave
    and yaw and the mass as multiples of ``file``'s (NaN where the file's is 0), and the
    current north and east (m/s). Kept in the result so a page shows the vehicles that flew,
    not a re-draw from a later checkout."""
    q0 = np.asarray(file.quadratic_damping, dtype=float)[[0, 1, 2, 5]]
    out = np.empty((len(cases), 7))
    for i, case in enumerate(cases):
        q = np.asarray(case.params.quadratic_damping, dtype=float)[[0, 1, 2, 5]]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[i, :4] = np.where(q0 != 0.0, q / np.where(q0 != 0.0, q0, 1.0), np.nan)
        out[i, 4] = case.params.mass_kg / file.mass_kg
        out[i, 5:] = case.current_ned_m_s[:2]
    return out


@dataclass(frozen=True, slots=True)
class CompareResult:
    mission: MissionConfig
    vehicle_name: str
    settings: CompareSettings
    t_s: np.ndarray
    reference: np.ndarray
    outcomes: tuple[ControllerOutcome, ...]
    sim_vehicle_name: str = ""  # what the plant flew (the station's vehicle when equal to vehicle_name)
    drawn: np.ndarray | None = None  # (N, 7) drawn_vehicles of a Monte Carlo (None: the nominal vehicle)

    @property
    def vehicle_steps(self) -> int:
        return int(self.t_s.size * self.settings.runs)


def estimate_steady_state(t_s: np.ndarray, reference: np.ndarray, estimate: np.ndarray, settings: MetricSettings) -> np.ndarray:
    """(N, 4) steady-state error (as the metrics take it, same window) of what the controller
    saw against the reference."""
    mask = window_mask(t_s, settings)
    e = tracking_error(np.asarray(reference, dtype=float)[mask], np.asarray(estimate, dtype=float)[mask])
    return steady_state_error(t_s[mask], e, settings.steady_window_s)


def error_swings(t_s: np.ndarray, reference: np.ndarray, position: np.ndarray, settings: MetricSettings) -> np.ndarray:
    """(N, 4) swings (station.review.metrics.swings) of the true error over the metrics'
    steady-state window: tells an oscillation (2 or more) from a monotone creep (0 or 1)."""
    mask = window_mask(t_s, settings)
    e = tracking_error(np.asarray(reference, dtype=float)[mask], np.asarray(position, dtype=float)[mask])
    return swings(t_s[mask], np.where(np.isfinite(e), e, 0.0), settings.steady_window_s)


def compare(
    specs: Sequence[ControllerSpec],
    mission: MissionConfig,
    vehicle: VehicleParams,
    settings: CompareSettings = CompareSettings(),
    *,
    progress: Progress | None = None,
    sim_vehicle: VehicleParams | None = None,
    executor: Executor | None = None,
) -> CompareResult:
    """Fly ``mission`` with every controller of ``specs`` on the same vehicle(s).

    ``vehicle`` is the station's file (nominal model, gains, allocation, thruster map);
    ``sim_vehicle`` (default: ``vehicle``) is what the plant flies, nominal or perturbed
    around it for the Monte Carlo (``--sim-vehicle``, station.plant). With an ``executor``
    (station.sweep.engine) the vehicles fly in chunks as tasks on it, with the same result."""
    flown = vehicle if sim_vehicle is None else sim_vehicle
    if settings.runs == 1:
        cases = [nominal_case(flown, current_m_s=settings.current_m_s, seed=settings.seed)]
    elif settings.spread is not None:
        cases = ensemble_cases(flown, settings.runs, settings.spread, seed=settings.seed)
    else:
        cases = monte_carlo_cases(
            flown, settings.runs, perturb=settings.perturb, current_m_s=settings.current_m_s, seed=settings.seed
        )
    outcomes = []
    t_s = reference = None
    for spec in specs:
        start = time.perf_counter()
        tick = None if progress is None else (lambda done, total, label=spec.label: progress(label, done, total))
        duration = settings.duration_s
        if executor is None:
            result = run_batch(mission, spec.config, cases, settings.batch, nominal=vehicle, duration_s=duration, progress=tick)
        else:
            result = run_batch_on(executor, mission, spec.config, cases, settings.batch, nominal=vehicle, duration_s=duration)
        wall = time.perf_counter() - start
        t_s, reference = result.t_s, result.reference.position
        ev = evaluate(result.signals(), settings.metrics)
        error = tracking_error(reference, result.position.astype(float))
        band = np.percentile(error, QUANTILES, axis=1)
        drift = result.position[-1, :, :2].astype(float) - result.estimate[-1, :, :2]
        own = estimate_steady_state(t_s, reference, result.estimate, settings.metrics)
        swung = error_swings(t_s, reference, result.position, settings.metrics)
        outcomes.append(
            ControllerOutcome(
                spec,
                ev,
                band,
                np.median(result.position, axis=1),
                np.median(result.k, axis=1),
                wall,
                np.hypot(drift[:, 0], drift[:, 1]),
                own,
                swung,
            )
        )
    assert t_s is not None and reference is not None
    return CompareResult(
        mission,
        vehicle.name,
        settings,
        t_s,
        reference,
        tuple(outcomes),
        sim_vehicle_name=flown.name,
        drawn=drawn_vehicles(flown, cases) if settings.runs > 1 else None,
    )


def _stats(values: np.ndarray) -> dict[str, float | None]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return {"mean": None, "median": None, "p95": None}
    return {
        "mean": float(finite.mean()),
        "median": float(np.median(finite)),
        "p95": float(np.percentile(finite, 95.0)),
    }


def summarise(outcome: ControllerOutcome) -> dict[str, Any]:
    """Per axis and per run metric: mean, median, p95 over the runs; and the counts."""
    ev = outcome.evaluation
    axes: dict[str, Any] = {}
    stepped = ev.step_amplitude != 0
    for i, axis in enumerate(AXES):
        axes[axis] = {name: _stats(np.atleast_1d(ev.axes[name][..., i])) for name in AXIS_METRICS}
        if outcome.estimate_steady_state is not None:
            axes[axis]["estimate_steady_state_error"] = _stats(np.atleast_2d(outcome.estimate_steady_state)[:, i])
    run = {name: _stats(np.atleast_1d(ev.run[name])) for name in RUN_METRICS}
    run["final_estimate_error_m"] = _stats(outcome.final_estimate_error_m)
    settling = np.atleast_2d(ev.axes["settling_time_s"])
    runs = int(settling.shape[0])
    return {
        "source": outcome.spec.source,
        "kind": outcome.spec.config.kind,
        "axes": axes,
        "run": run,
        "counts": {
            "runs": runs,
            "diverged": int(np.sum(np.atleast_1d(ev.run["diverged"]) > 0)),
            "saturated": int(np.sum(np.atleast_1d(ev.run["saturation_s"]) > 0)),
            "failsafe": int(np.sum(np.atleast_1d(ev.run["failsafe_events"]) > 0)),
            "not_settled": {axis: int(np.sum(~np.isfinite(settling[:, i]))) for i, axis in enumerate(AXES) if stepped[i]},
        },
        "wall_s": outcome.wall_s,
    }


def scenario(result: CompareResult) -> dict[str, Any]:
    s = result.settings
    ev = result.outcomes[0].evaluation
    return {
        "mission": result.mission.name,
        "vehicle": result.vehicle_name,
        "sim_vehicle": result.sim_vehicle_name or result.vehicle_name,
        "runs": s.runs,
        "perturb": s.perturb if s.runs > 1 and s.spread is None else 0.0,
        "ensemble": s.spread.describe() if s.runs > 1 and s.spread is not None else None,
        "current_m_s": s.current_m_s,
        "seed": s.seed,
        "rate_hz": s.batch.rate_hz,
        "plant": s.batch.plant,
        "physics_dt_s": s.batch.physics_dt_s,
        "duration_s": float(result.t_s[-1] + (result.t_s[1] - result.t_s[0])),
        "window_s": list(ev.window),
        "step_amplitude": dict(zip(AXES, ev.step_amplitude.tolist(), strict=True)),
        "step_time_s": {a: (None if math.isnan(v) else v) for a, v in zip(AXES, ev.step_time_s.tolist(), strict=True)},
        "estimator": "vehicle-file sensors and the station estimator rules, vectorised (station/review/sensing.py)",
        "judged_on": "true simulated position",
        "metrics": s.metrics.as_dict(),
    }


def _cell(stats: dict[str, float | None], runs: int) -> str:
    def fmt(v: float | None) -> str:
        if v is None:
            return "-"
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"

    if runs == 1:
        return fmt(stats["mean"])
    return f"{fmt(stats['mean'])} / {fmt(stats['median'])} / {fmt(stats['p95'])}"


AXIS_UNITS = ("m", "m", "m", "rad")


def markdown(result: CompareResult, summaries: dict[str, dict[str, Any]]) -> str:
    """The comparison tables as Markdown."""
    sc = scenario(result)
    runs = sc["runs"]
    flew = "" if sc["sim_vehicle"] == sc["vehicle"] else f" (simulator flies {sc['sim_vehicle']})"
    lines = [
        f"# {sc['mission']} on {sc['vehicle']}{flew}: {', '.join(summaries)}",
        "",
        (
            (
                f"{runs} vehicles of the ensemble ({sc['ensemble']})"
                if sc["ensemble"] is not None
                else f"{runs} vehicles, mass/added mass/damping +-{sc['perturb'] * 100:g} %,"
                f" current 0..{sc['current_m_s']:g} m/s in a random direction"
            )
            if runs > 1
            else f"nominal vehicle, current {sc['current_m_s']:g} m/s flowing east"
        )
        + f", seed {sc['seed']}, {sc['plant']} plant, {sc['rate_hz']:g} Hz, window "
        f"{sc['window_s'][0]:g}..{sc['window_s'][1]:g} s. Judged on the true position; the controllers"
        " see the vehicle file's sensors through the station estimator's rules.",
        "",
    ]
    if runs > 1:
        lines += ["Cells: mean / median / p95 over the runs.", ""]
    order = [i for i in range(4) if sc["step_amplitude"][AXES[i]] != 0] + [i for i in range(4) if sc["step_amplitude"][AXES[i]] == 0]
    for i in order:
        axis = AXES[i]
        amp = sc["step_amplitude"][axis]
        title = f"step of {amp:g} {AXIS_UNITS[i]}" if amp else "hold"
        lines += [f"## {axis} ({title})", ""]
        names = list(AXIS_METRICS)
        lines.append("| controller | " + " | ".join(names) + " |")
        lines.append("|---|" + "---|" * len(names))
        for label, summary in summaries.items():
            cells = [_cell(summary["axes"][axis][n], runs) for n in names]
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    names = list(RUN_METRICS)
    lines += ["## whole run", ""]
    lines.append("| controller | " + " | ".join(names) + " | runs diverged | runs saturated | runs not settled |")
    lines.append("|---|" + "---|" * (len(names) + 3))
    for label, summary in summaries.items():
        c = summary["counts"]
        not_settled = ", ".join(f"{a} {n}" for a, n in c["not_settled"].items()) or "-"
        cells = [_cell(summary["run"][n], runs) for n in names]
        lines.append(
            f"| {label} | " + " | ".join(cells) + f" | {c['diverged']}/{c['runs']} | {c['saturated']}/{c['runs']} | {not_settled} |"
        )
    lines.append("")
    return "\n".join(lines)


def figures(result: CompareResult, out: Path) -> list[Path]:
    """Error envelopes, the paper Fig. 4 and Fig. 5 analogues and the reaching gain k."""
    t = result.t_s
    name = result.mission.name
    runs = result.settings.runs
    what = f"{runs} perturbed vehicles" if runs > 1 else "nominal vehicle"
    by = {o.spec.label: o for o in result.outcomes}
    paths = [
        plots.envelopes(
            out / "envelopes.png",
            t,
            {k: o.band for k, o in by.items()},
            f"{name}: tracking error, median and 5-95 % band ({what})",
        ),
        plots.axis_comparison(
            out / "fig4_north_error.png",
            t,
            {k: o.band[1, :, 0] for k, o in by.items()},
            0,
            f"{name}: northbound error (paper Fig. 4 analogue, {'median of ' if runs > 1 else ''}{what})",
        ),
        plots.axis_comparison(
            out / "fig5_yaw.png",
            t,
            {k: o.median_position[:, 3] for k, o in by.items()},
            3,
            f"{name}: heading (paper Fig. 5 analogue, {'median of ' if runs > 1 else ''}{what})",
            reference=result.reference[:, 3],
            error=False,
        ),
    ]
    with_k = {k: o.median_k for k, o in by.items() if o.spec.config.kind in ("fsmc", "smc")}
    if with_k:
        paths.append(plots.gains(out / "gain_k.png", t, with_k, f"{name}: reaching-law gain k ({what})"))
    return paths


def write_compare(result: CompareResult, out: Path, *, with_figures: bool = True) -> list[Path]:
    """Write compare.json, compare.md and (unless ``with_figures`` is False) the figures into
    ``out``; returns the paths."""
    out.mkdir(parents=True, exist_ok=True)
    summaries = {o.spec.label: summarise(o) for o in result.outcomes}
    doc = {"scenario": scenario(result), "controllers": summaries}
    (out / "compare.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    (out / "compare.md").write_text(markdown(result, summaries))
    return [out / "compare.json", out / "compare.md", *(figures(result, out) if with_figures else [])]
