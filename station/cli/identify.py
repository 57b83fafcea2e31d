"""``rov-station identify``: a vehicle file fitted to logs; ``rov-station tune``: gains for it."""

from __future__ import annotations

import math
import shlex
import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from station.cli.app import app
from station.cli.common import EXIT_FAILURE, bad_input, config_error
from station.config.base import ConfigError
from station.config.vehicle import load_vehicle
from station.identify.data import IdentDataError
from station.identify.prepare import AXES


@app.command("identify")
def identify_command(
    logs: Annotated[list[Path], typer.Argument(help="Run logs (.mcap) or MAVLink telemetry logs (.tlog).")],
    vehicle: Annotated[str, typer.Option(help="Prior vehicle file or shipped name (what is not fitted is copied).")],
    out: Annotated[Path, typer.Option(help="Identified vehicle file to write.")],
    report: Annotated[Path | None, typer.Option(help="Directory for identify.md and its figures (default: out's).")] = None,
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
        result = identify(logs, prior)
    except IdentDataError as exc:
        raise bad_input(str(exc)) from None
    command = "rov-station identify " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    for axis in AXES:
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
            "not identified: " + (", ".join(
                a for a in AXES if a not in result.changed_axes) or "nothing") + "; roll/pitch restoring not fitted.",
            f"Estimated current during the logs: north {cn:+.3f}, east {ce:+.3f} m/s.",
            result.verdict() + ".",
        ]
        sources = ", ".join(Path(s).name for s in result.ident.sources)
        written = write_vehicle(out, result.identified, result.changes, header, sources)
    page = write_report(result, directory, written=written, command=command)
    console.print(f"report: {page}")
    if written is None:
        typer.echo(
            f"rov-station: error: {out} not written: {result.verdict()}", err=True
        )
        raise typer.Exit(EXIT_FAILURE)
    console.print(f"vehicle file: {written}")
