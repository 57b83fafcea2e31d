"""``rov-station run --config FILE``: the real-time loop with the configured driver.

In a terminal: the status panel and single keys (station/operator/panel.py; space is the
emergency stop). Piped stdin: line commands (station/operator/console.py), one printed line
per outcome. Either way every command's outcome, every safety transition and every new
fault cause is printed. Ctrl-C or SIGTERM: neutral thrust, disarm, log closed. ``--arm``
and ``--mission`` script a run without typing.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from station.cli.app import app
from station.cli.common import (
    EXIT_FAILURE,
    GamepadMapOption,
    GamepadOption,
    LiveOption,
    bad_input,
    check_out_file,
    config_error,
    could_not_start,
    live_address,
    log_problem,
    positive_seconds,
    start_gamepad,
    start_live,
    stop_on_signals,
)
from station.config.base import ConfigError
from station.config.faults import load_faults
from station.config.station import load_station
from station.logging.writer import LogWriteError
from station.operator.commands import Ticket
from station.operator.console import HELP, LinePrinter, line_console
from station.runtime import build_station


@app.command("run")
def run_command(
    config: Annotated[str, typer.Option("--config", help="Station file (configs/station/*.toml).")],
    faults: Annotated[
        Path | None, typer.Option("--faults", help="Inject the [faults] of this file (docs/safety.md).")
    ] = None,
    mission: Annotated[str | None, typer.Option(help="Start this mission once armed.")] = None,
    arm: Annotated[bool, typer.Option("--arm", help="Arm at start (otherwise type 'arm').")] = False,
    duration: Annotated[float | None, typer.Option(help="Stop after this many seconds.")] = None,
    out: Annotated[Path | None, typer.Option(help="MCAP log (default runs/run-<time>.mcap).")] = None,
    console_input: Annotated[bool, typer.Option("--console/--no-console", help="Read operator commands from stdin.")] = True,
    panel: Annotated[bool | None, typer.Option("--panel/--no-panel",
                                               help="Status panel and single keys (default: when stdin is a terminal).")] = None,
    live: LiveOption = None,
    gamepad: GamepadOption = None,
    gamepad_map: GamepadMapOption = "xbox",
) -> None:
    """Run the station in real time against the vehicle its config names."""
    console = Console(stderr=True)
    try:
        fault_plan = load_faults(faults) if faults is not None else None
        resolved = load_station(config, mission=mission, faults=fault_plan)
    except ConfigError as exc:
        raise config_error(exc) from None
    positive_seconds("--duration", duration)
    log_path = out or Path(resolved.config.log.dir) / f"run-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
    check_out_file(log_path, "--out" if out is not None else f"{resolved.path}: log.dir")
    address, sink = live_address(live, resolved)
    try:
        station = build_station(resolved, lockstep=False, log_path=log_path, mirror=sink)
    except LogWriteError as exc:  # a full disk at the start: not the user's input
        raise could_not_start(f"{exc}; nothing was armed") from None
    except (ValueError, OSError) as exc:
        raise bad_input(str(exc)) from None
    except Exception as exc:  # the driver could not open its link
        raise could_not_start(str(exc)) from None
    server = start_live(console, station, address, sink)
    pad = start_gamepad(console, station, gamepad, gamepad_map)
    loop = station.loop
    stop = threading.Event()
    refused_arm: list[str] = []

    def arm_answered(ticket: Ticket) -> None:
        """A refused or failed --arm ends the scripted run (exit code 1)."""
        if ticket.outcome is not None and not ticket.outcome.ok:
            refused_arm.append(ticket.line())
            loop.stop()

    if arm:
        loop.arm("script").on_done(arm_answered)
    if resolved.mission is not None and arm:
        loop.start_mission(resolved.mission, "script")
    reading = console_input and sys.stdin is not None and not sys.stdin.closed
    use_panel = reading and (panel if panel is not None else sys.stdin.isatty())
    with contextlib.ExitStack() as stack:
        if use_panel:
            from station.operator.panel import TerminalConsole

            stack.enter_context(TerminalConsole(loop, sys.stdin.fileno(), console, stop))
        else:
            def say(text: str) -> None:
                console.print(text, markup=False, highlight=False, soft_wrap=True)

            printer = LinePrinter(loop.feed, say).start()
            stack.callback(printer.stop)
            if reading:
                say(HELP)
                line_console(sys.stdin, loop.submit, say, stop)
        try:
            with stop_on_signals(loop.stop) as interrupted:
                loop.run(duration)
        except Exception as exc:
            console.print(f"[red]loop failed: {exc}[/red]")
            station.close()
            raise typer.Exit(EXIT_FAILURE) from exc
        finally:
            stop.set()
            if server is not None:
                server.stop()
            if pad is not None:
                pad.stop()
        station.close()  # its last transitions and outcomes still reach the printer
    where = f"no log (no tick ran; {log_path} removed)" if station.log_removed else f"log {log_path}"
    by = f" by {interrupted.name}" if interrupted.signum is not None else ""
    console.print(f"stopped{by}: {loop.stats.ticks} ticks, {loop.stats.overruns} overruns; {where}")
    problem = log_problem(station.log) if station.log is not None and not station.log_removed else None
    if problem is not None:
        typer.echo(f"rov-station: error: log {log_path}: {problem}", err=True)
    if interrupted.signum is not None:
        raise typer.Exit(interrupted.exit_code)
    if problem is not None:
        raise typer.Exit(EXIT_FAILURE)
    if refused_arm:
        console.print(f"--arm: {refused_arm[0]}", markup=False, highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_FAILURE)

