"""``--faults F.toml``: a fault plan in its own file, the same ``[faults]`` table a station file
may hold (the model, and what each fault does: :mod:`drivers.fault_plan`, docs/safety.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from drivers.fault_plan import FaultPlan
from station.config.base import ConfigError, read_toml, validate_data

__all__ = ["FaultPlan", "load_faults"]


def load_faults(path: Path | str) -> dict[str, Any]:
    """The ``[faults]`` table of ``path``, validated (errors name the file and the key);
    returned as data to put in a station's ``faults`` key. Raises ConfigError."""
    path = Path(path)
    data = read_toml(path)
    table = data.get("faults")
    if not isinstance(table, dict):
        raise ConfigError(path, [("faults", table if table is not None else "<missing>",
                                  "expected a [faults] table (as in a station file)")])
    extra = sorted(set(data) - {"faults"})
    if extra:
        raise ConfigError(path, [(extra[0], data[extra[0]], "unknown key: a faults file holds only [faults]")])
    try:
        validate_data(FaultPlan, table, path)
    except ConfigError as exc:
        raise ConfigError(path, [(f"faults.{k}" if k else "faults", v, e) for k, v, e in exc.problems]) from None
    return table
