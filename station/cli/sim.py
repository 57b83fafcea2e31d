"""``rov-station sim``: run a mission against the simulator (lockstep by default) and log it."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

from station.cli.app import app
from station.cli.common import (
    EXIT_FAILURE,
    GamepadMapOption,
    GamepadOption,
    Interrupted,
    LiveOption,
    bad_input,
    check_out_file,
    config_error,
    could_not_start,
    live_address,
    log_problem,
    positive_seconds,
    print_whole,
    start_gamepad,
    start_live,
    stop_on_signals,
)
from station.config.base import ConfigError
from station.config.faults import load_faults
from station.config.station import load_station
from station.control.types import AXES
from station.logging.writer import LogWriteError
from station.loop import TickResult
from station.plant import parse_current, simulated_vehicle
from station.runtime import Station, build_station

AXIS_UNITS = ("m", "m", "m", "deg")


def default_log_path(mission: str | Path) -> Path:
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return Path("runs") / f"{Path(mission).stem}-{stamp}.mcap"


class RunSummary:
    """Per-axis error statistics over the armed ticks of a run."""

    def __init__(self) -> None:
        self.errors: list[np.ndarray] = []

    def add(self, result: TickResult) -> None:
        if result.output is not None:
            self.errors.append(result.output.e1)

    def rows(self) -> list[tuple[str, float, float, str]]:
        if not self.errors:
            return [(axis, math.nan, math.nan, unit) for axis, unit in zip(AXES, AXIS_UNITS)]
        e = np.array(self.errors)
        e[:, 3] = np.degrees(e[:, 3])
        final = e[-1]
        rms = np.sqrt(np.mean(e * e, axis=0))
        return [(axis, float(final[i]), float(rms[i]), AXIS_UNITS[i]) for i, axis in enumerate(AXES)]


def run_mission(station: Station, duration_s: float, show_progress: bool) -> tuple[RunSummary, Interrupted]:
    """Arm, start the mission, run ``duration_s`` of loop time; always ends neutral. Also
    returns which signal stopped it early (the bar then stays where the run stopped)."""
    loop = station.loop
    summary = RunSummary()
    mission = station.resolved.mission
    loop.arm()
    if mission is not None:
        loop.start_mission(mission)
    n_ticks = int(round(duration_s / loop.period_s))
    with stop_on_signals(loop.stop) as interrupted:
        if show_progress:
            with Progress(
                TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.fields[t]:>7.1f} s"),
                TimeRemainingColumn(), transient=False,
            ) as progress:
                task = progress.add_task(mission.name if mission else "sim", total=n_ticks, t=0.0)

                def on_tick(result: TickResult) -> None:
                    summary.add(result)
                    if result.tick % 25 == 0:
                        progress.update(task, completed=result.tick + 1, t=result.t_s)

                loop.run(duration_s, on_tick=on_tick)
                done = loop.stats.ticks
                progress.update(task, completed=done, t=done * loop.period_s)
        else:
            loop.run(duration_s, on_tick=summary.add)
    return summary, interrupted


def print_summary(console: Console, station: Station, summary: RunSummary, wall_s: float, duration_s: float) -> None:
    loop = station.loop
    table = Table(title="tracking error (measured - desired, body frame)")
    table.add_column("axis")
    table.add_column("final", justify="right")
    table.add_column("RMS", justify="right")
    for axis, final, rms, unit in summary.rows():
        table.add_row(axis, f"{final:+.3f} {unit}", f"{rms:.3f} {unit}")
    console.print(table)
    compute = np.array(loop.stats.compute_s) * 1e6
    console.print(
        f"ticks {loop.stats.ticks}, overruns {loop.stats.overruns}, "
        f"compute p50 {np.percentile(compute, 50):.0f} us / p99 {np.percentile(compute, 99):.0f} us, "
        f"{duration_s / wall_s:.0f}x real time"
    )
    console.print(f"safety: {loop.supervisor.state.name} ({loop.supervisor.cause})")
    if station.log_removed:
        print_whole(console, f"log: none (no tick ran; {station.log_path} removed)")
    elif station.log is not None:
        print_whole(console, f"log: {station.log_path}  ({station.log.written} messages, {station.log.dropped} dropped)")


@app.command("sim")
def sim_command(
    vehicle: Annotated[str | None, typer.Option(help="Vehicle file or shipped name.")] = None,
    controller: Annotated[str | None, typer.Option(help="fsmc | smc | pid | a controller file.")] = None,
    mission: Annotated[str, typer.Option(help="Mission file or shipped name.")] = "depth_step",
    duration: Annotated[float | None, typer.Option(help="Seconds of mission time (default: the mission's).")] = None,
    rate: Annotated[float | None, typer.Option(help="Loop rate, Hz (1..1000).")] = None,
    realtime: Annotated[bool, typer.Option("--realtime", help="Run on the wall clock instead of lockstep.")] = False,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the simulated sensors and current.")] = 0,
    out: Annotated[Path | None, typer.Option(help="MCAP log to write (default runs/<mission>-<time>.mcap).")] = None,
    config: Annotated[str, typer.Option(help="Station file (driver must be sim).")] = "sim",
    faults: Annotated[
        Path | None, typer.Option("--faults", help="Inject the [faults] of this file (docs/safety.md).")
    ] = None,
    plant: Annotated[str | None, typer.Option(help="6dof | 4dof (the paper's decoupled model).")] = None,
    sim_vehicle: Annotated[
        str | None,
        typer.Option(
            "--sim-vehicle",
            help="Vehicle file or shipped name the simulator flies; the station's model and gains stay --vehicle's.",
        ),
    ] = None,
    sim_scale: Annotated[
        str | None,
        typer.Option(
            "--sim-scale",
            help="Scale the simulated vehicle: damping=F,mass=F,added_mass=F (e.g. damping=0.6,mass=1.3).",
        ),
    ] = None,
    current: Annotated[
        str | None,
        typer.Option(help="Constant current SPEED[@FROM_DEG]: m/s, coming from FROM_DEG (default 270: flowing east)."),
    ] = None,
    floor_depth: Annotated[
        float | None,
        typer.Option(
            "--floor-depth",
            help="A flat floor at this depth (m): the hull rests on it (contact, friction), never passes through.",
        ),
    ] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
    live: LiveOption = None,
    gamepad: GamepadOption = None,
    gamepad_map: GamepadMapOption = "xbox",
) -> None:
    """Run a mission against the simulated vehicle and write its MCAP log."""
    console = Console()
    try:
        fault_plan = load_faults(faults) if faults is not None else None
        resolved = load_station(config, vehicle=vehicle, controller=controller, mission=mission, rate_hz=rate,
                                faults=fault_plan)
    except ConfigError as exc:
        raise config_error(exc) from None
    if resolved.driver_name != "sim":
        raise bad_input(f"{config}: driver = {resolved.driver_name!r}: `sim` needs a station file with the sim driver")
    positive_seconds("--duration", duration)
    assert resolved.mission is not None  # --mission always names one, and load_station resolved it
    duration_s = duration if duration is not None else resolved.mission.duration_s
    start = resolved.mission.start
    overrides = {
        "seed": seed,
        "start_north_m": start.north_m,
        "start_east_m": start.east_m,
        "start_depth_m": start.depth_m,
        "start_heading_deg": start.heading_deg,
    }
    if floor_depth is not None:
        if not (0.0 < floor_depth <= 11000.0):
            raise bad_input(f"--floor-depth {floor_depth!r}: expected a depth in (0, 11000] m")
        overrides["floor_depth_m"] = floor_depth
    if plant is not None:
        if plant not in ("6dof", "4dof"):
            raise bad_input(f"--plant {plant!r}: expected 6dof or 4dof")
        overrides["plant"] = plant
    try:
        if current is not None:
            overrides["current_ned_m_s"] = parse_current(current)
        flown = simulated_vehicle(resolved.vehicle.to_params(), sim_vehicle, sim_scale)
    except ConfigError as exc:
        raise config_error(exc) from None
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    log_path = out if out is not None else default_log_path(resolved.mission_path or "sim")
    check_out_file(log_path)
    if gamepad is not None and not realtime:
        raise bad_input(f"--gamepad {gamepad}: a gamepad flies in real time; add --realtime")
    address, sink = live_address(live, resolved)
    try:
        station = build_station(
            resolved, lockstep=not realtime, log_path=log_path, driver_overrides=overrides, sim_vehicle=flown,
            mirror=sink,
        )
    except LogWriteError as exc:  # a full disk at the start: not the user's input
        raise could_not_start(f"{exc}; nothing was armed") from None
    except (ValueError, OSError) as exc:
        raise bad_input(str(exc)) from None
    server = start_live(console, station, address, sink)
    pad = start_gamepad(console, station, gamepad, gamepad_map)
    wall0 = time.perf_counter()
    try:
        summary, interrupted = run_mission(station, duration_s, show_progress=progress)
    except Exception as exc:
        console.print(f"[red]run failed: {exc}[/red]")
        station.close()
        raise typer.Exit(EXIT_FAILURE) from exc
    finally:
        if server is not None:
            server.stop()
        if pad is not None:
            pad.stop()
    station.close()
    wall = time.perf_counter() - wall0
    print_summary(console, station, summary, wall, station.loop.stats.ticks * station.loop.period_s)
    problem = log_problem(station.log) if station.log is not None and not station.log_removed else None
    if problem is not None:
        typer.echo(f"rov-station: error: log {station.log_path}: {problem}", err=True)
    if interrupted.signum is not None:
        done_s = station.loop.stats.ticks * station.loop.period_s
        console.print(f"stopped by {interrupted.name} at {done_s:.1f} s of {duration_s:g} s")
        raise typer.Exit(interrupted.exit_code)
    if problem is not None:
        raise typer.Exit(EXIT_FAILURE)
