"""What the commands share: exit codes, one-line errors, signal handling."""

from __future__ import annotations

import math
import os
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from station.config.base import ConfigError

if TYPE_CHECKING:  # imported when called: a command that does not fly one does not pay for it
    from rich.console import Console

    from vehicle.params import VehicleParams

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2

# The options `run` and `sim` share, declared once.
LiveOption = Annotated[str | None, typer.Option(
    "--live", metavar="[HOST:]PORT",
    help="Serve the run live to Foxglove on a WebSocket (host 127.0.0.1 unless named; port 0 = any free).")]
GamepadOption = Annotated[int | None, typer.Option(
    "--gamepad", metavar="INDEX", help="Fly with the gamepad at this joystick index (0 = the first).")]
SimScaleOption = Annotated[str | None, typer.Option(
    "--sim-scale", metavar="SPEC",
    help="Fly the vehicle file scaled: damping=F,mass=F,added_mass=F (e.g. damping=0.6,mass=1.3): a hull unlike its file.")]
GamepadMapOption = Annotated[str, typer.Option(
    "--gamepad-map", metavar="MAP", help="Gamepad mapping: xbox | playstation | logitech_f310 | a file (configs/gamepads).")]


def print_whole(console: Console, text: str) -> None:
    """A line that names a file, printed as it is: never wrapped at the console's width (80
    columns in a pipe put a newline inside the path) nor read as markup (rich would drop a
    "[run]" in the path as a style tag)."""
    console.print(text, soft_wrap=True, markup=False)


def bad_input(message: str) -> typer.Exit:
    """Print a one-line reason on stderr and return the exit to raise (code 2)."""
    typer.echo(f"rov-station: error: {message}", err=True)
    return typer.Exit(EXIT_BAD_INPUT)


def could_not_start(reason: str) -> typer.Exit:
    """Print why a run could not start (its log's disk, its driver's link) and return the exit
    to raise (code 1): nothing moved."""
    typer.echo(f"rov-station: error: could not start: {reason}", err=True)
    return typer.Exit(EXIT_FAILURE)


def config_error(exc: ConfigError) -> typer.Exit:
    for line in str(exc).splitlines()[1:]:
        typer.echo(f"  {line}", err=True)
    return bad_input(exc.first_line)


class Interrupted:
    """Which signal stopped a command (None: it ran to its end)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process killed by it (SIGINT 130,
        SIGTERM 143); 0 when no signal came."""
        return 0 if self.signum is None else 128 + self.signum

    @property
    def name(self) -> str:
        return "" if self.signum is None else signal.Signals(self.signum).name


@contextmanager
def stop_on_signals(stop: Callable[[], None]) -> Iterator[Interrupted]:
    """SIGINT and SIGTERM call ``stop`` (the loop then leaves neutral and closes the log)
    instead of killing the process mid-tick. Yields which signal arrived, for the exit code."""
    previous = {}
    interrupted = Interrupted()

    def handler(signum: int, frame: object) -> None:
        if interrupted.signum is None:
            interrupted.signum = signum
        stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield interrupted
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def check_out_file(path: Path, option: str = "--out", suffix: str = ".mcap") -> None:
    """An output file the command will write: not a folder, its folder writable. Raises the
    bad-input exit naming the option and the path."""
    if path.is_dir():
        raise bad_input(f"{option} {path}: is a folder; expected the path of a {suffix} file to write")
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise bad_input(f"{option} {path}: {parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise bad_input(f"{option} {path}: cannot write in {parent} (permission denied)")


def check_out_folder(path: Path, option: str = "--out") -> None:
    """An output folder: a folder or nothing yet, never an existing file."""
    if path.exists() and not path.is_dir():
        raise bad_input(f"{option} {path}: is a file; expected a folder to write into (it is made if missing)")
    check_out_file(path / "x", option=option)


def positive_seconds(option: str, value: float | None) -> None:
    """Refuse a duration that is not a finite number > 0 (None: not given)."""
    if value is not None and not (math.isfinite(value) and value > 0):
        raise bad_input(f"{option} {value:g}: expected a positive number of seconds")


def stderr_is_tty() -> bool:
    return sys.stderr.isatty()


def live_address(live: str | None, resolved: Any) -> tuple[tuple[str, int] | None, Any]:
    """``--live [HOST:]PORT`` -> ((host, port), the LiveSink for the run log), or (None, None).
    Bad input exits 2 naming the option; the live view rides on the run log, so a station
    file with ``[log] enabled = false`` cannot serve it."""
    if live is None:
        return None, None
    from station.live.params import parse_address
    from station.live.server import LiveSink

    try:
        address = parse_address(live)
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    if not resolved.config.log.enabled:
        raise bad_input(f"--live {live}: the live view is served from the run log; the station file has [log] enabled = false")
    return address, LiveSink()


def start_live(console: Any, station: Any, address: tuple[str, int] | None, sink: Any) -> Any:
    """Start the live server (or None without ``--live``) and print where to point Foxglove.
    A port that cannot be bound closes the station (neutral, log kept) and exits 1."""
    if address is None:
        return None
    from station.live.server import serve

    try:
        server = serve(sink, station, *address)
    except Exception as exc:
        station.close()
        console.print(f"[red]--live {address[0]}:{address[1]}: could not start the live server: {exc}[/red]")
        raise typer.Exit(EXIT_FAILURE) from exc
    console.print(f"live: ws://{address[0]}:{server.port}  Foxglove: {server.app_url()}", markup=False, highlight=False,
                  soft_wrap=True)
    return server


def start_gamepad(console: Any, station: Any, index: int | None, map_name: str) -> Any:
    """``--gamepad INDEX`` (with ``--gamepad-map``): open the pad and start its reader
    thread, publishing its sticks to the loop; None without ``--gamepad``. A bad map exits 2
    naming the file and key; no pad at the index closes the station and exits 1."""
    if index is None:
        return None
    from station.gamepad.input import GamepadError, PygameSource
    from station.gamepad.mapping import load_gamepad
    from station.gamepad.pilot import Gamepad

    if index < 0:
        station.close()
        raise bad_input(f"--gamepad {index}: expected a joystick index >= 0")
    try:
        mapping = load_gamepad(map_name)
    except ConfigError as exc:
        station.close()
        raise config_error(exc) from None
    try:
        source = PygameSource(index)
    except (GamepadError, ImportError) as exc:
        station.close()
        typer.echo(f"rov-station: error: --gamepad {index}: {exc}", err=True)
        raise typer.Exit(EXIT_FAILURE) from None
    loop = station.loop
    pad = Gamepad(mapping, loop.submit, source)

    def publish(manual: Any) -> None:
        loop.manual_input = manual

    pad.start(publish, loop.clock.now)
    console.print(f"gamepad {index}: {source.name} with the {mapping.name} map; hold button {mapping.buttons.deadman} "
                  f"(deadman) for the sticks", markup=False, highlight=False, soft_wrap=True)
    return pad


def log_problem(log: object) -> str | None:
    """Why a closed run log is incomplete (disk full, unwritable), or None when it is whole.
    Control never waits for the log, so a failing disk shows here, after the run."""
    fatal = getattr(log, "fatal_error", None)
    if fatal:
        return (f"writing stopped at the first write error: {fatal}; control went on; the chunks written "
                "before it may be rescued with rov-station recover IN OUT")
    errors = int(getattr(log, "errors", 0) or 0)
    if errors == 0:
        return None
    return f"{errors} write errors, the log is incomplete (last: {getattr(log, 'last_error', '')})"


def flown_vehicle(vehicle: str, sim_scale: str | None) -> VehicleParams:
    """The VehicleParams a simulated wire vehicle flies: the ``--vehicle`` file (or shipped
    name), scaled by ``--sim-scale`` when given. A bad file or scale exits 2 naming it."""
    from sim.perturb import parse_scale, scale_vehicle
    from station.config.vehicle import load_vehicle
    from station.paths import shipped

    try:
        params = load_vehicle(shipped("vehicles", vehicle)).to_params()
    except ConfigError as exc:
        raise config_error(exc) from None
    if sim_scale is None:
        return params
    try:
        return scale_vehicle(params, parse_scale(sim_scale))
    except ValueError as exc:
        raise bad_input(f"--sim-scale {sim_scale!r}: {exc}") from None
