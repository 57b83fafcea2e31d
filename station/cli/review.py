"""``rov-station report`` and ``rov-station compare``: review a run log, compare controllers."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from station.cli.app import app
from station.cli.common import bad_input, check_out_folder, config_error, positive_seconds, stderr_is_tty
from station.config.base import ConfigError
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.logging.reader import RunLogError
from station.paths import shipped
from station.plant import simulated_vehicle
from station.review.batch import BatchSettings
from station.review.compare import CompareSettings, compare, resolve_controllers, write_compare
from station.review.report import ReportError, report
from station.sweep.engine import check_workers, open_executor

PLANTS = ("6dof", "4dof")


def parse_window(text: str) -> tuple[float | None, float | None]:
    """ "START:END" in seconds of run time; either side may be empty."""
    start, sep, end = text.partition(":")
    if not sep:
        raise ValueError(f"--window {text!r}: expected START:END in seconds, e.g. 5:60 or 5:")
    try:
        values = tuple(float(v) if v.strip() else None for v in (start, end))
    except ValueError:
        raise ValueError(f"--window {text!r}: expected numbers of seconds, e.g. 5:60") from None
    a, b = values
    if a is not None and b is not None and b <= a:
        raise ValueError(f"--window {text!r}: expected END > START")
    return a, b


@app.command("report")
def report_command(
    log: Annotated[Path, typer.Argument(help="Run log (MCAP) written by rov-station.")],
    out: Annotated[Path | None, typer.Option(help="Output folder (default: <log>-report beside the log).")] = None,
    window: Annotated[
        str | None, typer.Option(help="START:END in seconds of run time (default: from arming to the end).")
    ] = None,
    cutoff: Annotated[float, typer.Option(help="Chattering cutoff frequency, Hz.")] = 2.0,
) -> None:
    """Metrics (summary.json, summary.md) and plots of one run log."""
    if log.is_dir():
        raise bad_input(f"{log}: is a folder; expected a run log (.mcap) written by rov-station sim or run")
    target = out if out is not None else log.with_name(f"{log.stem}-report")
    check_out_folder(target)
    try:
        bounds = parse_window(window) if window is not None else (None, None)
        paths = report(log, target, window=bounds, chatter_cutoff_hz=cutoff)
    except FileNotFoundError:
        raise bad_input(f"{log}: no such run log") from None
    except (RunLogError, ReportError, ValueError) as exc:
        raise bad_input(str(exc)) from None
    for path in paths:
        typer.echo(str(path))


@app.command("compare")
def compare_command(
    mission: Annotated[str, typer.Option(help="Mission file or shipped name.")],
    controllers: Annotated[str, typer.Option(help="Comma-separated controller names or files.")] = "fsmc,smc,pid",
    vehicle: Annotated[str, typer.Option(help="Vehicle file or shipped name.")] = "bluerov2_heavy",
    runs: Annotated[int, typer.Option(help="1: the nominal vehicle; N > 1: Monte Carlo over N vehicles.")] = 1,
    perturb: Annotated[float, typer.Option(help="Mass, added mass and damping perturbed uniformly by +-this.")] = 0.3,
    current: Annotated[
        float, typer.Option(help="Current, m/s (Monte Carlo: magnitude up to this, random direction).")
    ] = 0.0,
    seed: Annotated[int, typer.Option(min=0, help="Seed of vehicles, currents and sensor noise.")] = 0,
    out: Annotated[Path | None, typer.Option(help="Output folder (default runs/compare-<mission>).")] = None,
    plant: Annotated[str | None, typer.Option(help="6dof | 4dof (default: the station file's).")] = None,
    station: Annotated[str, typer.Option(help="Station file for rate, limits and allocation.")] = "sim",
    sim_vehicle: Annotated[
        str | None,
        typer.Option(
            "--sim-vehicle",
            help="Vehicle file or shipped name the simulator flies (Monte Carlo: perturbed around it); "
            "the controllers' model and gains stay --vehicle's.",
        ),
    ] = None,
    sim_scale: Annotated[
        str | None,
        typer.Option("--sim-scale", help="Scale the simulated vehicle: damping=F,mass=F,added_mass=F."),
    ] = None,
    duration: Annotated[float | None, typer.Option(help="Seconds of mission time (default: the mission's).")] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    cluster: Annotated[str | None, typer.Option(help="Dask scheduler address (tcp://HOST:8786) for the Monte Carlo.")] = None,
    workers: Annotated[
        int | None, typer.Option(help="Run the Monte Carlo on a LocalCluster of this many worker processes (0: here).")
    ] = None,
) -> None:
    """The same scenario for each controller, nominal or as a vectorised Monte Carlo batch
    (on Dask with --workers or --cluster: chunks of vehicles as tasks, the same result)."""
    if plant is not None and plant not in PLANTS:
        raise bad_input(f"--plant {plant!r}: expected one of {', '.join(PLANTS)}")
    try:
        specs = resolve_controllers(controllers)
        mission_cfg = load_mission(mission)
        params = load_vehicle(shipped("vehicles", vehicle)).to_params()
        flown = simulated_vehicle(params, sim_vehicle, sim_scale)
        batch = BatchSettings.from_station(station, plant=plant)
        settings = CompareSettings(
            runs=runs,
            perturb=perturb,
            current_m_s=current,
            seed=seed,
            duration_s=duration,
            batch=batch,
        )
        check_workers(workers)
    except ConfigError as exc:
        raise config_error(exc) from None
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    positive_seconds("--duration", duration)
    target = out if out is not None else Path("runs") / f"compare-{mission_cfg.name}"
    check_out_folder(target)
    console = Console(stderr=True)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=console,
        disable=not (progress and stderr_is_tty()),
        transient=False,
    ) as bar:
        tasks = {s.label: bar.add_task(f"{s.label} x {runs}", total=None) for s in specs}

        def tick(label: str, done: int, total: int) -> None:
            if done % 25 == 0 or done == total:
                bar.update(tasks[label], completed=done, total=total)

        if cluster is None and workers is None:
            result = compare(specs, mission_cfg, params, settings, progress=tick, sim_vehicle=flown)
        else:
            with open_executor(cluster, workers) as executor:
                console.print(f"Monte Carlo on {executor.description}")
                if executor.dashboard:
                    console.print(f"Dask dashboard: {executor.dashboard}")
                result = compare(specs, mission_cfg, params, settings, sim_vehicle=flown, executor=executor)
    for path in write_compare(result, target):
        typer.echo(str(path))
    steps = result.vehicle_steps * len(specs)
    wall = sum(o.wall_s for o in result.outcomes)
    typer.echo(f"{steps:,} vehicle-steps in {wall:.1f} s ({steps / wall:,.0f} per second)", err=True)
