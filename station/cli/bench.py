"""``rov-station bench``: print every benchmark's table (figures, never assertions)."""

from __future__ import annotations

import importlib
import sys
from typing import Annotated

import typer
from rich.console import Console

from station.bench import BenchRow, print_table
from station.cli.app import app

SECTIONS = ("targets", "control", "loop", "sim", "batch", "logging", "mavlink", "can", "sweep")


@app.command("bench")
def bench_command(
    quick: Annotated[bool, typer.Option("--quick", help="Shorter runs (noisier figures).")] = False,
    only: Annotated[list[str] | None, typer.Option(help=f"Sections to run: {', '.join(SECTIONS)}.")] = None,
) -> None:
    """Measure the station: tick cost, loop lateness, sim speed, batch, logger, links."""
    console = Console(width=None if sys.stdout.isatty() else 150)  # pipes get whole rows
    chosen = only or list(SECTIONS)
    unknown = sorted(set(chosen) - set(SECTIONS))
    if unknown:
        typer.echo(f"rov-station: error: --only {', '.join(unknown)}: expected one of {', '.join(SECTIONS)}", err=True)
        raise typer.Exit(2)
    rows: list[BenchRow] = []
    for section in chosen:
        console.print(f"[bold]running {section}...[/bold]")
        try:
            module = importlib.import_module(f"station.bench.{section}")
            rows.extend(module.run(quick=quick))
        except Exception as exc:  # one broken section must not hide the others' figures
            rows.append(BenchRow(section, "failed", float("nan"), "", f"{type(exc).__name__}: {exc}"))
    print_table(rows, title="rov-station bench", console=console)
