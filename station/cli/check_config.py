"""``rov-station check-config FILE...``: validate configuration files without running anything.

The kind of each file is told by its folder (configs/vehicles, controllers, missions,
station) or, failing that, by its keys. Exit 0 when all are valid, 2 otherwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from station.cli.app import app
from station.cli.common import EXIT_BAD_INPUT
from station.config.base import ConfigError, read_toml

KINDS = ("vehicles", "controllers", "missions", "station", "studies")


def kind_of(path: Path) -> str:
    for part in reversed(path.resolve().parts[:-1]):
        if part in KINDS:
            return part
    data = read_toml(path)
    if "thrusters" in data or "mass_kg" in data:
        return "vehicles"
    if "missions" in data and "controllers" in data:
        return "studies"
    if "kind" in data:
        return "controllers"
    if "steps" in data or "duration_s" in data:
        return "missions"
    return "station"


def check_file(path: Path) -> str:
    """Validate one file; returns a description of what it is. Raises ConfigError."""
    kind = kind_of(path)
    if kind == "vehicles":
        from station.config.vehicle import load_vehicle

        v = load_vehicle(path)
        return f"vehicle {v.name}: {len(v.to_params().thrusters)} thrusters"
    if kind == "controllers":
        from station.config.controller import load_controller

        return f"controller {load_controller(path).kind}"
    if kind == "missions":
        from station.config.mission import load_mission

        m = load_mission(path)
        return f"mission {m.name}: {len(m.steps)} steps, {m.duration_s:g} s"
    if kind == "studies":
        from station.sweep.study import load_study

        study = load_study(path)
        return f"study {study.name}: {len(study.controllers)} controllers, {len(study.missions)} missions"
    from station.config.station import load_station

    s = load_station(path)
    return f"station: driver {s.driver_name}, {s.config.rate_hz:g} Hz, controller {s.controller.kind}"


@app.command("check-config")
def check_config_command(
    files: Annotated[list[Path], typer.Argument(help="TOML files: vehicles, controllers, missions, station.")],
) -> None:
    """Validate configuration files; print each problem with file, key, value and what was expected."""
    failed = False
    for path in files:
        try:
            typer.echo(f"ok: {path}: {check_file(path)}")
        except ConfigError as exc:
            failed = True
            typer.echo(str(exc), err=True)
    if failed:
        raise typer.Exit(EXIT_BAD_INPUT)
