"""``rov-station check-config FILE...``: validate configuration files without running anything.

The kind of each file is told by its folder (configs/vehicles, controllers, missions,
station, studies, gamepads) or, failing that, by its keys. Exit 0 when all are valid, 2 otherwise.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from station.cli.app import app
from station.cli.common import EXIT_BAD_INPUT
from station.config.base import ConfigError, read_toml
from station.paths import config_dir

KINDS = ("vehicles", "controllers", "missions", "station", "studies", "gamepads")


def kind_of(path: Path) -> str:
    for part in reversed(path.resolve().parts[:-1]):
        if part in KINDS:
            return part
    data = read_toml(path)
    if "thrusters" in data or "mass_kg" in data:
        return "vehicles"
    if "missions" in data and "controllers" in data:
        return "studies"
    if "axes" in data and "buttons" in data:
        return "gamepads"
    if "kind" in data:
        return "controllers"
    if "steps" in data or "duration_s" in data:
        return "missions"
    return "station"


def resolve_name(text: str) -> Path:
    """A path as given, or a shipped name (``sim``, ``bluerov2_heavy``, ``fsmc``, ``depth_step``)
    looked up in every kind's folder, as the other commands take them. Raises ConfigError."""
    path = Path(text)
    if path.is_file() or path.suffix or len(path.parts) > 1:
        return path
    found = [config_dir() / kind / f"{text}.toml" for kind in KINDS if (config_dir() / kind / f"{text}.toml").is_file()]
    if len(found) == 1:
        return found[0]
    if not found and path.exists():
        return path  # a folder: read_toml says so
    if found:
        raise ConfigError(path, [("", text, "more than one shipped file has this name: "
                                  + ", ".join(str(p) for p in found) + "; give the path")])
    names = sorted(p.stem for kind in KINDS for p in (config_dir() / kind).glob("*.toml"))
    raise ConfigError(path, [("", text, f"no such file and no shipped config of that name; shipped: {', '.join(names)}")])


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
    if kind == "gamepads":
        from station.gamepad.mapping import load_gamepad

        pad = load_gamepad(path)
        return f"gamepad map {pad.name}: deadman button {pad.buttons.deadman}"
    from station.config.station import load_station

    s = load_station(path)
    return f"station: driver {s.driver_name}, {s.config.rate_hz:g} Hz, controller {s.controller.kind}"


@app.command("check-config")
def check_config_command(
    files: Annotated[
        list[str], typer.Argument(help="TOML files or shipped names: vehicles, controllers, missions, station.")
    ],
) -> None:
    """Validate configuration files; print each problem with file, key, value and what was expected."""
    failed = False
    for name in files:
        try:
            path = resolve_name(name)
            typer.echo(f"ok: {path}: {check_file(path)}")
        except ConfigError as exc:
            failed = True
            typer.echo(str(exc), err=True)
    if failed:
        raise typer.Exit(EXIT_BAD_INPUT)
