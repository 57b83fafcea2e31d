"""``rov-station``: entry point. Exit codes: 0 success, 1 failure at run time, 2 bad input."""

from __future__ import annotations

import importlib
import sys
from typing import Annotated

import typer

import station

app = typer.Typer(
    name="rov-station",
    help="Topside control station for tethered ROVs: simulate, run, check and review.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: no "<bool>" type column beside flags, one-line usage errors
)

# Each module registers its commands on `app` when imported (one job per module).
COMMAND_MODULES: tuple[str, ...] = (
    "station.cli.check_config",
    "station.cli.sim",
    "station.cli.run",
    "station.cli.bench",
    "station.cli.recover",
    "station.cli.sim_vehicle",
    "station.cli.sim_vehicle_can",
    "station.cli.review",
    "station.cli.motor_test",
    "station.cli.vehicle_params",
    "station.cli.sweep",
    "station.cli.identify",
    "station.cli.gamepad",
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"rov-station {station.__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version.")
    ] = False,
) -> None:
    """Topside control station for tethered ROVs."""


# The modules that register each command: a call imports only its command's modules (a
# check-config does not pay for scipy.signal and matplotlib); help, no command or an unknown
# one imports them all. tests/station/test_cli.py checks this table against the modules.
COMMANDS: dict[str, tuple[str, ...]] = {
    "check-config": ("station.cli.check_config",),
    "sim": ("station.cli.sim",),
    "run": ("station.cli.run",),
    "bench": ("station.cli.bench",),
    "recover": ("station.cli.recover",),
    "sim-vehicle": ("station.cli.sim_vehicle", "station.cli.sim_vehicle_can"),
    "report": ("station.cli.review",),
    "compare": ("station.cli.review",),
    "motor-test": ("station.cli.motor_test",),
    "vehicle-params": ("station.cli.vehicle_params",),
    "sweep": ("station.cli.sweep",),
    "identify": ("station.cli.identify",),
    "tune": ("station.cli.identify",),
    "gamepad": ("station.cli.gamepad",),
}


def _register(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    command = next((a for a in args if not a.startswith("-")), None)
    for name in COMMANDS.get(command or "", COMMAND_MODULES):
        importlib.import_module(name)


def main() -> None:
    _register()
    app()
