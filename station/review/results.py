"""``python -m station.review.results``: regenerate docs/results.md, its figures and the
tuned controller files, from nothing but the shipped configuration.

1. with ``--tune``: tune FSMC, SMC and PID over the ensemble by the same procedure
   (:mod:`station.review.tuning`), starting from and rewriting the shipped
   ``configs/controllers/<kind>.toml`` (``--tune-only``: that and stop); without it the page
   judges the shipped files as they are, with the record of their tuning
   (docs/figures/tuning.json);
2. fly paper_northbound, paper_yaw and depth_step with the tuned controllers on the nominal
   vehicle and as a Monte Carlo batch (``rov-station compare``'s code), writing each
   comparison's compare.json, compare.md and figures under ``docs/figures/<mission>/``;
3. sgn(s) against the boundary layer (chattering), on the nominal vehicle;
4. cross-check the batch against the station's own loop (``rov-station sim`` and
   ``rov-station report`` on paper_yaw);
5. off-design vehicle, the alternative vehicle files, the fuzzy adapter against a fixed k,
   the dead-band study;
6. write ``docs/results.md`` (station.review.results_page).
"""

from __future__ import annotations

import argparse
import json
import pickle
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from sim.perturb import VehicleScale, scale_vehicle
from station.config.controller import controller_from_data, load_controller
from station.config.mission import MissionConfig, load_mission
from station.config.shaping import ShapingSection
from station.config.vehicle import load_vehicle
from station.paths import REPO_ROOT, shipped
from station.plant import simulated_vehicle
from station.review.batch import BatchSettings, monte_carlo_cases, run_batch
from station.review.compare import CompareResult, CompareSettings, ControllerSpec, compare, write_compare
from station.review.evaluate import MetricSettings, evaluate
from station.review.observer import ObserverSettings, observer_study
from station.review.pitch import pitch_authority
from station.review.report import report
from station.review.results_model import (
    COMMAND,
    CROSSCHECK_MISSION,
    DEADBAND_VEHICLES,
    KINDS,
    MISSIONS,
    Results,
    ResultsConfig,
)
from station.review.results_page import write_page
from station.review.tuning import AXIS_MISSIONS, tune_controller, write_tuned
from station.sweep.engine import Executor, check_workers, open_executor


def _missions(cfg: ResultsConfig) -> dict[str, MissionConfig]:
    missions = {name: load_mission(name) for name in MISSIONS}
    if cfg.duration_s is not None:
        missions = {k: m.model_copy(update={"duration_s": cfg.duration_s}) for k, m in missions.items()}
    return missions


def tune_all(
    cfg: ResultsConfig,
    vehicle: Any,
    batch: BatchSettings,
    missions: dict[str, MissionConfig],
    log: Callable[[str], None],
    executor: Executor | None = None,
) -> dict[str, Any]:
    """Tune every controller, write its file and figures/tuning.json; returns that JSON.
    With an ``executor`` the candidates fly as its tasks (station.sweep). With
    ``cfg.tune_axes`` only those axes are tuned (sway follows surge); the others keep their
    gains and, in the record, their earlier tuning's entry, marked ``kept`` with the settings
    it was made with (``previous_settings``)."""
    axes = cfg.tune_axes or tuple(AXIS_MISSIONS)
    unknown = sorted(set(axes) - set(AXIS_MISSIONS))
    if unknown:
        raise ValueError(f"--tune-axes {','.join(unknown)}: expected some of {', '.join(AXIS_MISSIONS)}")
    by_axis = {axis: missions[name] for axis, name in AXIS_MISSIONS.items() if axis in axes}
    budget = {k: cfg.tuning.budget(k) for k in KINDS}
    record = cfg.figures / "tuning.json"
    before: dict[str, Any] = json.loads(record.read_text()) if record.is_file() and len(by_axis) < len(AXIS_MISSIONS) else {}
    doc: dict[str, Any] = {"settings": asdict(cfg.tuning), "budget_per_axis": budget, "controllers": {}}
    if before:
        doc["previous_settings"] = before.get("previous_settings", before["settings"])
        doc["tuned_axes"] = list(by_axis)
    for kind in KINDS:
        start = time.perf_counter()
        current = cfg.tuned_dir / f"{kind}.toml"
        start_from = load_controller(current if current.is_file() else kind)
        result = tune_controller(start_from, vehicle, batch, cfg.tuning, missions=by_axis, progress=log, executor=executor)
        kept = {
            axis: {**entry, "kept": True, "settings": entry.get("settings", before["settings"])}
            for axis, entry in before.get("controllers", {}).get(kind, {}).get("axes", {}).items()
            if axis not in result.axes
        }
        notes = [
            f"{axis} on {entry['mission']}: kept from the earlier tuning (cost {entry['shipped_cost']:.4g} -> "
            f"{entry['tuned_cost']:.4g}, {entry['evaluations']} candidates, random vehicles only, mean cost)"
            for axis, entry in kept.items()
        ]
        path = write_tuned(result, cfg.tuned_dir / f"{kind}.toml", cfg.tuning, COMMAND, notes)
        axes_doc = {axis: asdict(t) for axis, t in result.axes.items()}
        order = [a for a in AXIS_MISSIONS if a in axes_doc or a in kept]
        doc["controllers"][kind] = {
            "file": _rel(path),
            "wall_s": time.perf_counter() - start,
            "axes": {a: axes_doc.get(a, kept.get(a)) for a in order},
        }
        log(f"tuned {kind} -> {path}")
    cfg.figures.mkdir(parents=True, exist_ok=True)
    record.write_text(json.dumps(doc, indent=2) + "\n")
    return doc


def load_tuning(cfg: ResultsConfig) -> dict[str, Any]:
    """The record of the last tuning (figures/tuning.json), when the page is made without --tune."""
    path = cfg.figures / "tuning.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no tuning record: run {COMMAND} --tune first")
    record: dict[str, Any] = json.loads(path.read_text())
    for kind in KINDS:
        if not (cfg.tuned_dir / f"{kind}.toml").is_file():
            raise FileNotFoundError(f"{cfg.tuned_dir / (kind + '.toml')}: no tuned {kind} file: run with --tune")
    return record


def _rel(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)


def chattering_study(
    specs: list[ControllerSpec],
    mission: MissionConfig,
    vehicle: Any,
    batch: BatchSettings,
    seed: int,
    sim_vehicle: Any = None,
) -> CompareResult:
    """The tuned FSMC with its boundary layer against the same gains with sgn(s)."""
    fsmc = next(s for s in specs if s.label == "fsmc")
    data = fsmc.config.model_dump(mode="json")
    for axis in ("surge", "sway", "heave", "yaw"):
        data[axis]["switching"] = "sign"
    sign = ControllerSpec("fsmc-sgn", controller_from_data(data, "<fsmc with sgn(s)>"), fsmc.source + " (switching = sign)")
    return compare([fsmc, sign], mission, vehicle, CompareSettings(runs=1, seed=seed, batch=batch), sim_vehicle=sim_vehicle)


def crosscheck(cfg: ResultsConfig, fsmc_file: str, log: Callable[[str], None]) -> dict[str, Any]:
    """Fly the crosscheck mission through the station's own loop (``rov-station sim``) and
    report it (``rov-station report``), as a user would type them."""
    out = cfg.figures / "crosscheck"
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / f"{CROSSCHECK_MISSION}.mcap"
        args = [
            "sim",
            "--mission",
            CROSSCHECK_MISSION,
            "--controller",
            fsmc_file,
            "--seed",
            str(cfg.seed),
            "--out",
            str(log_path),
            "--no-progress",
        ]
        if cfg.duration_s is not None:
            args += ["--duration", str(cfg.duration_s)]
        if cfg.sim_vehicle is not None:
            args += ["--sim-vehicle", cfg.sim_vehicle]
        cmd = [sys.executable, "-c", "from station.cli.app import main; main()", *args]
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO_ROOT, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"rov-station {' '.join(args)} failed ({done.returncode}): {done.stderr.strip()}")
        report(log_path, out)
    log(f"crosscheck -> {out}")
    doc: dict[str, Any] = json.loads((out / "summary.json").read_text())
    doc["command"] = "rov-station " + " ".join(a if a != str(log_path) else f"runs/{CROSSCHECK_MISSION}.mcap" for a in args)
    return doc


def run_all(cfg: ResultsConfig, log: Callable[[str], None] = print, executor: Executor | None = None) -> Results:
    """Every step above; returns what the page needs (the page itself: write_page). With an
    ``executor`` (station.sweep.engine) the tuning and the Monte Carlo comparisons, the
    heavy parts, run as its tasks with the same numbers."""
    vehicle = load_vehicle(shipped("vehicles", cfg.vehicle)).to_params()
    flown = simulated_vehicle(vehicle, cfg.sim_vehicle, None)
    batch = BatchSettings.from_station(cfg.station)
    missions = _missions(cfg)
    wall: dict[str, float] = {}
    start = time.perf_counter()
    tuning = tune_all(cfg, vehicle, batch, missions, log, executor) if cfg.tune else load_tuning(cfg)
    wall["tuning"] = time.perf_counter() - start
    specs = []
    for kind in KINDS:
        path = cfg.tuned_dir / f"{kind}.toml"
        specs.append(ControllerSpec(kind, load_controller(path), _rel(path)))
    comparisons: dict[str, dict[str, CompareResult]] = {}
    start = time.perf_counter()
    wall["nominal"] = wall["monte_carlo"] = 0.0
    for name, mission in missions.items():
        scenarios = {
            "nominal": CompareSettings(runs=1, seed=cfg.seed, batch=batch),
            "monte_carlo": CompareSettings(runs=cfg.runs, seed=cfg.seed, batch=batch, spread=cfg.spread),
        }
        comparisons[name] = {}
        for label, settings in scenarios.items():
            plural = "s" if settings.runs > 1 else ""
            log(f"{name}: {label} ({settings.runs} vehicle{plural} x {len(specs)} controllers)")
            on = executor if settings.runs > 1 else None  # one vehicle is not worth a task
            began = time.perf_counter()
            result = compare(specs, mission, vehicle, settings, sim_vehicle=flown, executor=on)
            wall[label] += time.perf_counter() - began
            comparisons[name][label] = result
    wall["comparisons"] = time.perf_counter() - start

    def timed(section: str, work: Callable[[], Any]) -> Any:
        began = time.perf_counter()
        done = work()
        wall[section] = time.perf_counter() - began
        return done

    chatter = timed(
        "chattering", lambda: chattering_study(specs, missions["paper_northbound"], vehicle, batch, cfg.seed, flown)
    )
    check = timed("crosscheck", lambda: crosscheck(cfg, specs[0].source, log)) if cfg.crosscheck else None
    start = time.perf_counter()
    off = timed("off_design", lambda: off_design(cfg, specs, missions, vehicle, batch, log))
    alternatives = timed("vehicles", lambda: alternative_vehicles(cfg, specs, missions, batch, log))
    fixed = timed("fixed_k", lambda: fixed_k_study(cfg, specs, missions, vehicle, batch, flown, log, executor))
    deadband = timed("deadband", lambda: deadband_study(cfg, specs, missions["depth_step"], vehicle, batch, log))
    observed = ObserverSettings(cfg.observer_runs, cfg.seed + 3, cfg.observer_bandwidths)
    observer = timed(
        "observer", lambda: observer_study(specs, missions, vehicle, batch, cfg.tuning, cfg.spread, observed, log)
    )
    wall["studies"] = time.perf_counter() - start
    results = Results(cfg, batch, tuning, specs, comparisons, chatter, check, wall, off, alternatives, fixed, deadband, observer)
    write_tables(results, with_figures=True)
    return results


def off_design(
    cfg: ResultsConfig,
    specs: list[ControllerSpec],
    missions: dict[str, MissionConfig],
    vehicle: Any,
    batch: BatchSettings,
    log: Callable[[str], None],
) -> dict[str, CompareResult]:
    """Every controller and mission on one vehicle unlike its file: damping and mass scaled
    (cfg.off_design), a current across the north leg (flowing east); the station's model is
    the file's."""
    damping, mass, current = cfg.off_design
    plant = scale_vehicle(vehicle, VehicleScale(damping=damping, mass=mass))
    out = {}
    for name, mission in missions.items():
        log(f"off-design {name}")
        settings = CompareSettings(runs=1, current_m_s=current, seed=cfg.seed, batch=batch)
        out[name] = compare(specs, mission, vehicle, settings, sim_vehicle=plant)
    return out


def alternative_vehicles(
    cfg: ResultsConfig,
    specs: list[ControllerSpec],
    missions: dict[str, MissionConfig],
    batch: BatchSettings,
    log: Callable[[str], None],
) -> dict[str, dict[str, CompareResult]]:
    """The shipped gains on the other shipped vehicle files (station model = plant = that file)."""
    out: dict[str, dict[str, CompareResult]] = {}
    for name in cfg.alternatives:
        params = load_vehicle(shipped("vehicles", name)).to_params()
        out[name] = {}
        flights = dict(missions)
        authority = pitch_authority(params)
        if not authority.pitch_independent and "paper_northbound" in missions:
            # no pitch authority: the same north step, slow enough for the hull to stay upright
            speed = float(f"{0.6 * authority.critical_speed_m_s:.2g}")
            flights[f"paper_northbound at {speed:g} m/s"] = slow_mission(missions["paper_northbound"], speed)
        for mission_name, mission in flights.items():
            log(f"vehicle {name}: {mission_name}")
            out[name][mission_name] = compare(specs, mission, params, CompareSettings(runs=1, seed=cfg.seed, batch=batch))
    return out


def slow_mission(mission: MissionConfig, max_velocity_m_s: float) -> MissionConfig:
    """``mission`` with its north and east reference speed limited to ``max_velocity_m_s``."""
    data = mission.model_dump(mode="json")
    if data["shaping"] is None:  # the mission keeps the station's limits: start from the defaults the batch flies
        data["shaping"] = ShapingSection().model_dump(mode="json")
    for axis in ("north", "east"):
        data["shaping"][axis]["max_velocity"] = max_velocity_m_s
    return type(mission).model_validate(data)


def fixed_k_spec(fsmc: ControllerSpec) -> ControllerSpec:
    """The shipped FSMC's surface, reaching rate, boundary layer and integral with a fixed k =
    sqrt(k_min k_max) per axis: what the fuzzy adapter is judged against."""
    data = fsmc.config.model_dump(mode="json")
    data["kind"] = "smc"
    for axis in ("surge", "sway", "heave", "yaw"):
        table = data[axis]
        table["k"] = float(f"{(table.pop('k_min') * table.pop('k_max')) ** 0.5:.4g}")
        table.pop("slope_e")
        table.pop("slope_de")
    return ControllerSpec("fixed-k", controller_from_data(data, "<fsmc with fixed k>"), fsmc.source + " (k fixed)")


def fixed_k_study(
    cfg: ResultsConfig,
    specs: list[ControllerSpec],
    missions: dict[str, MissionConfig],
    vehicle: Any,
    batch: BatchSettings,
    flown: Any,
    log: Callable[[str], None],
    executor: Executor | None = None,
) -> dict[str, CompareResult]:
    """FSMC against the same surface with a fixed k, Monte Carlo over the ensemble."""
    fsmc = next(s for s in specs if s.label == "fsmc")
    pair = [fsmc, fixed_k_spec(fsmc)]
    out = {}
    for name, mission in missions.items():
        log(f"fuzzy vs fixed k {name} ({cfg.fixed_k_runs} vehicles)")
        settings = CompareSettings(runs=cfg.fixed_k_runs, seed=cfg.seed + 1, batch=batch, spread=cfg.spread)
        out[name] = compare(pair, mission, vehicle, settings, sim_vehicle=flown, executor=executor)
    return out


DEADBAND_VARIANTS = ((0.0, 0.0), (0.0, 0.5), (0.0, 1.5), (2.0, 0.5))  # (null bias N, hysteresis N); + shipped


def deadband_study(
    cfg: ResultsConfig,
    specs: list[ControllerSpec],
    mission: MissionConfig,
    vehicle: Any,
    batch: BatchSettings,
    log: Callable[[str], None],
) -> list[dict[str, Any]]:
    """Holding depth (after the step, from 20 s) in a 0.1 m/s current, DEADBAND_VEHICLES vehicles of the
    nominal file: neutral flips, chattering split and the depth error, for each controller
    without dead-band handling, with the hysteresis alone, the bias alone and the shipped pair."""
    cases = monte_carlo_cases(vehicle, DEADBAND_VEHICLES, perturb=0.0, current_m_s=0.1, seed=cfg.seed + 2)
    variants = [*DEADBAND_VARIANTS, (batch.null_bias_n, batch.deadband_hysteresis_n)]
    rows = []
    for spec in specs:
        for bias, hysteresis in variants:
            log(f"dead band: {spec.label} bias {bias:g} N, hysteresis {hysteresis:g} N")
            settings = replace(batch, null_bias_n=bias, deadband_hysteresis_n=hysteresis)
            result = run_batch(mission, spec.config, cases, settings, nominal=vehicle)
            ev = evaluate(result.signals(), MetricSettings(start_s=min(20.0, mission.duration_s / 2)))
            rows.append(
                {
                    "controller": spec.label,
                    "vehicles": len(cases),
                    "null_bias_n": bias,
                    "hysteresis_n": hysteresis,
                    "shipped": (bias, hysteresis) == (batch.null_bias_n, batch.deadband_hysteresis_n),
                    "crossings_max_per_s": float(ev.run["neutral_crossings_max_per_s"].max()),
                    "chatter_tv_per_s": float(ev.run["chatter_tv_per_s"].mean()),
                    "chatter_deadband_tv_per_s": float(ev.run["chatter_deadband_tv_per_s"].mean()),
                    "chatter_free_tv_per_s": float(ev.run["chatter_free_tv_per_s"].mean()),
                    "depth_iae": float(ev.axes["iae"][:, 2].mean()),
                    "heading_iae": float(ev.axes["iae"][:, 3].mean()),
                }
            )
    return rows


def compare_folders(results: Results) -> list[tuple[CompareResult, Path]]:
    """Every comparison of ``results`` and the folder under its docs' figures it is written to:
    the one table run_all writes by and rewrite_tables rewrites by."""
    figures = results.config.figures
    out = [(r, figures / name / label) for name, pair in results.comparisons.items() for label, r in pair.items()]
    if results.chattering is not None:
        out.append((results.chattering, figures / "chattering"))
    out += [(r, figures / "off_design" / name) for name, r in results.off_design.items()]
    out += [
        (r, figures / "vehicles" / vehicle / mission.replace(" ", "_").replace("/", ""))
        for vehicle, flights in results.alternatives.items()
        for mission, r in flights.items()
    ]
    out += [(r, figures / "fixed_k" / name) for name, r in results.fixed_k.items()]
    return out


def write_tables(results: Results, *, with_figures: bool) -> None:
    """compare.json and compare.md (and, ``with_figures``, the plots) of every comparison, and
    the dead-band and observer studies' JSON, under ``results.config.figures``."""
    for result, folder in compare_folders(results):
        write_compare(result, folder, with_figures=with_figures)
    figures = results.config.figures
    figures.mkdir(parents=True, exist_ok=True)
    if results.deadband:
        (figures / "deadband.json").write_text(json.dumps(results.deadband, indent=2) + "\n")
    if results.observer:
        (figures / "observer.json").write_text(json.dumps(results.observer, indent=1) + "\n")


def rewrite_tables(results: Results) -> None:
    """The tables of every comparison of a kept run, from this checkout's code (the plots
    stay as the run drew them)."""
    write_tables(results, with_figures=False)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog=COMMAND, description=__doc__.splitlines()[0])
    parser.add_argument("--docs", type=Path, default=ResultsConfig.docs, help="docs folder to write (default docs/)")
    parser.add_argument("--tuned-dir", type=Path, default=None, help="where the tuned controller files go")
    parser.add_argument("--runs", type=int, default=ResultsConfig.runs, help="Monte Carlo vehicles per controller")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--sim-vehicle",
        default=None,
        help="vehicle file or shipped name the simulator flies (the station's model and gains stay the Heavy's)",
    )
    parser.add_argument(
        "--tune",
        action="store_true",
        help="re-tune every controller over the ensemble first, starting from and rewriting configs/controllers/*.toml",
    )
    parser.add_argument("--tune-only", action="store_true", help="tune (as --tune) and stop: no page")
    parser.add_argument(
        "--tune-axes",
        default=None,
        help="with --tune/--tune-only: only these axes, comma-separated (surge, heave, yaw; sway follows surge);"
        " the others keep their gains and their record",
    )
    parser.add_argument("--duration", type=float, default=None, help="truncate every mission (quick look)")
    parser.add_argument("--no-crosscheck", action="store_true", help="skip the station-loop cross-check")
    parser.add_argument("--fixed-k-runs", type=int, default=ResultsConfig.fixed_k_runs, help="vehicles of the fixed-k study")
    parser.add_argument("--observer-runs", type=int, default=ResultsConfig.observer_runs, help="vehicles of the observer study")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a smoke run: 10 vehicles, 7 flights per axis, missions cut to 15 s (not for the page)",
    )
    parser.add_argument("--cluster", default=None, help="Dask scheduler address (tcp://HOST:8786) for tuning and Monte Carlo")
    parser.add_argument("--workers", type=int, default=None, help="a LocalCluster of this many worker processes (0: here)")
    parser.add_argument(
        "--keep",
        type=Path,
        default=None,
        help="also pickle what the page is made of to this file (the page can then be re-rendered with --render;"
        " keep it where only you can write: --render unpickles it)",
    )
    parser.add_argument(
        "--render",
        type=Path,
        default=None,
        help="write the page and every comparison's tables into --docs from a run kept with --keep, flying nothing"
        " (the text from this checkout, the plots as the run drew them). The file is unpickled (pickle.load), which"
        " runs whatever code it names: render only a file you made yourself",
    )
    args = parser.parse_args(argv)
    if args.render is not None:
        with args.render.open("rb") as fh:
            kept: Results = pickle.load(fh)  # trusted: the --help says so
        kept = replace(kept, config=replace(kept.config, docs=args.docs))  # into --docs, not the kept run's checkout
        rewrite_tables(kept)
        print(write_page(kept))
        return 0
    try:
        check_workers(args.workers)
    except ValueError as exc:
        parser.error(str(exc))
    cfg = ResultsConfig(
        docs=args.docs,
        runs=args.runs,
        seed=args.seed,
        tune=args.tune or args.tune_only,
        duration_s=args.duration,
        crosscheck=not args.no_crosscheck,
        sim_vehicle=args.sim_vehicle,
        fixed_k_runs=args.fixed_k_runs,
        observer_runs=args.observer_runs,
        tune_axes=None if args.tune_axes is None else tuple(a.strip() for a in args.tune_axes.split(",") if a.strip()),
    )
    if args.quick:
        cfg = replace(
            cfg,
            runs=min(args.runs, 10),
            fixed_k_runs=4,
            observer_runs=4,
            duration_s=args.duration or 15.0,
            tuning=replace(cfg.tuning, random_per_gain=1, refine_per_gain=1, max_widenings=0, vehicles=2),
        )
    if args.tuned_dir is not None:
        cfg = replace(cfg, tuned_dir=args.tuned_dir)

    start = time.perf_counter()

    def log(text: str) -> None:
        print(f"[{time.perf_counter() - start:6.1f} s] {text}", file=sys.stderr, flush=True)

    with ExitStack() as stack:
        executor = None
        if args.cluster is not None or args.workers is not None:
            executor = stack.enter_context(open_executor(args.cluster, args.workers))
            log(f"running on {executor.description}" + (f"; dashboard {executor.dashboard}" if executor.dashboard else ""))
        if args.tune_only:
            vehicle = load_vehicle(shipped("vehicles", cfg.vehicle)).to_params()
            batch = BatchSettings.from_station(cfg.station)
            doc = tune_all(cfg, vehicle, batch, _missions(replace(cfg, duration_s=None)), log, executor)
            doc["wall_s"] = time.perf_counter() - start
            (cfg.figures / "tuning.json").write_text(json.dumps(doc, indent=2) + "\n")
            return 0
        results = run_all(cfg, log=log, executor=executor)
    results.wall_s["total"] = time.perf_counter() - start
    if args.keep is not None:
        with args.keep.open("wb") as fh:
            pickle.dump(results, fh)
    path = write_page(results)
    print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
