"""Benchmarks, one module per area, each exposing ``run(quick: bool) -> list[BenchRow]``.

Benchmarks print figures and never assert: a speed target is reported beside the measured
value (and, where there is one, a baseline measured in the same run, as a ratio).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from dataclasses import dataclass

from rich.console import Console
from rich.table import Table


@dataclass(frozen=True, slots=True)
class BenchRow:
    """One measured figure: ``value`` in ``unit``; ``note`` carries the target or baseline."""

    section: str
    name: str
    value: float
    unit: str
    note: str = ""


def _format(value: float) -> str:
    if value != value:  # NaN
        return "nan"
    magnitude = abs(value)
    if magnitude >= 1e5 or (0 < magnitude < 1e-2):
        return f"{value:.3g}"
    if magnitude >= 100:
        return f"{value:,.0f}"
    return f"{value:.2f}"


def print_table(rows: Iterable[BenchRow], *, title: str = "benchmarks", console: Console | None = None) -> None:
    """Print rows as one rich table (section, name, value, unit, note)."""
    table = Table(title=title)
    for column, justify in (("section", "left"), ("name", "left"), ("value", "right"), ("unit", "left"), ("note", "left")):
        table.add_column(column, justify=justify)  # type: ignore[arg-type]
    for row in rows:
        table.add_row(row.section, row.name, _format(row.value), row.unit, row.note)
    # a pipe or a log file gets wide rows instead of rich's 80-column default
    (console or Console(width=None if sys.stdout.isatty() else 160)).print(table)
