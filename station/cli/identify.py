"""``rov-station identify``: a vehicle file fitted to logs; ``rov-station tune``: gains for it."""

from __future__ import annotations

import math
import shlex
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from station.cli.app import app
from station.cli.common import EXIT_FAILURE, bad_input, config_error, print_whole
from station.config.base import ConfigError
from station.config.vehicle import load_vehicle
from station.identify.data import IdentDataError
from station.identify.prepare import AXES, ROTATION
from station.sweep.engine import Executor, check_workers, open_executor

CLUSTER_HELP = "Dask scheduler address (tcp://HOST:8786) to run on."
WORKERS_HELP = "Run on a LocalCluster of this many worker processes (0: in this process). Default: in this process."


@contextmanager
def engine(cluster: str | None, workers: int | None, console: Console) -> Iterator[Executor | None]:
    """No executor unless --cluster or --workers asks for one (the work then runs as tasks)."""
    if cluster is None and workers is None:
        yield None
        return
    with open_executor(cluster, workers) as executor:
        console.print(f"running on {executor.description}" + (f"; dashboard {executor.dashboard}" if executor.dashboard else ""))
        yield executor


@app.command("identify")
def identify_command(
    logs: Annotated[list[Path], typer.Argument(help="Run logs (.mcap) or MAVLink telemetry logs (.tlog).")],
    vehicle: Annotated[str, typer.Option(help="Prior vehicle file or shipped name (what is not fitted is copied).")],
    out: Annotated[Path, typer.Option(help="Identified vehicle file to write.")],
    report: Annotated[Path | None, typer.Option(help="Directory for identify.md and its figures (default: out's).")] = None,
    cluster: Annotated[str | None, typer.Option(help=CLUSTER_HELP + " (the validation replays)")] = None,
    workers: Annotated[int | None, typer.Option(help=WORKERS_HELP)] = None,
) -> None:
    """Fit added mass, damping, net buoyancy and thruster lag per axis; validate by replay."""
    from station.identify.pipeline import identify
    from station.identify.report import write_report
    from station.identify.vehicle_file import write_vehicle

    console = Console()
    try:
        prior = load_vehicle(vehicle)
    except ConfigError as exc:
        raise config_error(exc) from None
    try:
        check_workers(workers)
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    try:
        with engine(cluster, workers, console) as executor:
            result = identify(logs, prior, executor=executor)
    except IdentDataError as exc:
        raise bad_input(str(exc)) from None
    command = "rov-station identify " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    for axis in (*AXES, *ROTATION):
        fit = result.ident.axes.get(axis)
        if fit is None:
            why = next((p.missing[axis] for p in result.preps if axis in p.missing), "no data")
            console.print(f"{axis}: not identified: {why}")
        elif not fit.excited:
            console.print(f"{axis}: not identified: {fit.reason}")
        else:
            terms = ", ".join(
                f"{t} {e.value:.4g} +- {e.half_ci:.2g}" for t, e in fit.terms.items() if e.fitted
            )
            console.print(f"{axis}: {terms}")
    tc = result.ident.time_constant
    console.print(f"thruster time constant: {tc.value_s:.3g} s" + ("" if tc.identified else f" (kept: {tc.reason})"))
    cn, ce = result.ident.current_ne_m_s
    console.print(f"current: north {cn:+.3f} east {ce:+.3f} m/s")
    for axis in AXES:
        g, f = result.nrmse_identified[axis], result.nrmse_prior[axis]
        if math.isfinite(f):
            console.print(f"replay NRMSE {axis}: identified {g:.3f}  prior {f:.3f}")
    console.print(result.verdict())
    directory = report if report is not None else out.parent
    written = None
    if result.better:
        header = [
            f"Identified vehicle: written by `{command}` on {time.strftime('%Y-%m-%d %H:%M:%SZ', time.gmtime())}.",
            f"Prior: {prior.name}; every value not marked 'identified' is the prior's.",
            "Fitted per axis by least squares on the decoupled equation of motion (station/identify/fit.py);",
            "not identified: " + (", ".join(a for a in AXES if a not in result.changed_axes) or "nothing")
            + "; roll and pitch are never written (report only: no replay validates them).",
            f"Estimated current during the logs: north {cn:+.3f}, east {ce:+.3f} m/s.",
            result.verdict() + ".",
        ]
        sources = ", ".join(Path(s).name for s in result.ident.sources)
        written = write_vehicle(out, result.identified, result.changes, header, sources)
    page = write_report(result, directory, written=written, command=command)
    print_whole(console, f"report: {page}")
    if written is None:
        typer.echo(
            f"rov-station: error: {out} not written: {result.verdict()}", err=True
        )
        raise typer.Exit(EXIT_FAILURE)
    print_whole(console, f"vehicle file: {written}")


@app.command("tune")
def tune_command(
    vehicle: Annotated[str, typer.Option(help="Identified vehicle file (its intervals set the ensemble's spread).")],
    out: Annotated[Path, typer.Option(help="Controller file to write.")],
    controller: Annotated[str, typer.Option(help="Controller to start from: fsmc | smc | pid | a file.")] = "fsmc",
    axes: Annotated[str, typer.Option(help="Axes to tune, comma-separated (surge,heave,yaw; sway follows surge).")] = "surge,heave,yaw",
    members: Annotated[int, typer.Option(help="Vehicles in the ensemble.")] = 8,
    random: Annotated[int, typer.Option(help="Random candidates per axis (round 1), spread over the tuned gains.")] = 24,
    refine: Annotated[int, typer.Option(help="Refining candidates per axis (round 2, each widening round).")] = 24,
    current: Annotated[float, typer.Option(help="Largest current of the ensemble (m/s).")] = 0.1,
    seed: Annotated[int, typer.Option(help="Seed of the ensemble and the search.")] = 0,
    cluster: Annotated[str | None, typer.Option(help=CLUSTER_HELP)] = None,
    workers: Annotated[int | None, typer.Option(help=WORKERS_HELP)] = None,
) -> None:
    """Tune a controller over an ensemble around an identified vehicle (its intervals); the
    candidates fly as tasks on Dask with --workers or --cluster (the same result)."""
    from station.config.controller import load_controller
    from station.identify.tune import EnsembleSettings, ensemble, tune_over
    from station.identify.vehicle_file import intervals
    from station.review.batch import BatchSettings
    from station.review.tuning import AXIS_MISSIONS, TUNED_GAINS, TuningSettings, write_tuned

    console = Console()
    try:
        g = load_vehicle(vehicle)
        base = load_controller(controller)
    except ConfigError as exc:
        raise config_error(exc) from None
    chosen = [a.strip() for a in axes.split(",") if a.strip()]
    unknown = [a for a in chosen if a not in AXIS_MISSIONS]
    if not chosen or unknown:
        raise bad_input(f"--axes {axes!r}: expected a comma-separated subset of {', '.join(AXIS_MISSIONS)}")
    if members < 1 or random < 0 or refine < 0:
        raise bad_input("--members must be >= 1 and --random/--refine >= 0")
    if not (math.isfinite(current) and current >= 0):
        raise bad_input(f"--current {current}: expected a speed >= 0 m/s")
    try:
        check_workers(workers)
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    spread = intervals(vehicle)
    if not spread:
        console.print(f"{vehicle}: no 'identified +- H' interval in the file: the ensemble uses the default spread only")
    cases = ensemble(g, spread, EnsembleSettings(members=members, current_m_s=current, seed=seed))
    # the same budget per tuned gain for every controller (station/review/tuning.py)
    n_gains = len(TUNED_GAINS[base.kind])
    settings = TuningSettings(random_per_gain=math.ceil(random / n_gains), refine_per_gain=math.ceil(refine / n_gains),
                              vehicles=members, seed=seed)
    with engine(cluster, workers, console) as executor:
        result = tune_over(base, g.to_params(), cases, BatchSettings.from_station("sim"), settings, chosen,
                           progress=console.print, executor=executor)
    for t in result.axes.values():
        console.print(f"{t.axis}: cost {t.shipped_cost:.4g} (start) -> {t.tuned_cost:.4g} (tuned)  {t.gains}")
    command = "rov-station tune " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    write_tuned(result, out, settings, command + f" (ensemble of {members} around {g.name}, {len(spread)} intervals)")
    print_whole(console, f"controller file: {out}")
    if any(t.failed_runs or not math.isfinite(t.tuned_cost) for t in result.axes.values()):
        typer.echo(f"rov-station: error: {out}: some axis has no candidate that held on every ensemble member", err=True)
        raise typer.Exit(EXIT_FAILURE)
