"""The identified vehicle file: the prior file with the fitted values put in, as TOML.

Every key of the prior file F is written (a complete vehicle file); a fitted value carries
a comment ``# identified +- H (95 % CI), prior V, from LOGS`` that ``rov-station tune``
reads back (:func:`intervals`) as the spread of its ensemble. Only excited axes and
identified terms of surge, sway, heave and yaw (the axes the replay validates) are changed;
roll and pitch estimates go to the report only. The rest is F's.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from station.config.base import validate_data
from station.config.vehicle import VehicleConfig, vehicle_path
from station.identify.fit import Estimate, Identification

KEYS = {
    "surge": ("X_udot", "X_u", "X_uu"),
    "sway": ("Y_vdot", "Y_v", "Y_vv"),
    "heave": ("Z_wdot", "Z_w", "Z_ww"),
    "yaw": ("N_rdot", "N_r", "N_rr"),
    "roll": ("K_pdot", "K_p", "K_pp"),
    "pitch": ("M_qdot", "M_q", "M_qq"),
}
REPLAYED = ("surge", "sway", "heave", "yaw")
RIGID: dict[str, int] = {"surge": -1, "sway": -1, "heave": -1, "roll": 0, "pitch": 1, "yaw": 2}  # -1: mass_kg
TABLES = ("added_mass", "linear_damping", "quadratic_damping")
_INTERVAL = re.compile(r"identified \+- ([0-9.eE+-]+)")


@dataclass(frozen=True)
class Change:
    """One value written differently from F: dotted key, new and prior value, 95 % half-width."""

    key: str
    value: float
    prior: float
    half_ci: float


def changes(prior: VehicleConfig, ident: Identification) -> list[Change]:
    """What the identification changes in ``prior`` (excited axes, fitted terms only)."""
    out: list[Change] = []
    data = prior.model_dump(mode="python")
    for axis, fit in ident.axes.items():
        if not fit.excited or axis not in REPLAYED:
            continue  # roll and pitch are reported, never written: no replay checks them
        added_key, lin_key, quad_key = KEYS[axis]
        index = RIGID[axis]
        rigid = prior.mass_kg if index < 0 else prior.inertia_kg_m2[index]
        m = fit.terms["inertia"]
        added = min(rigid - m.value, 0.0)  # Fossen sign; M below rigid is refused by the fit
        out.append(Change(f"added_mass.{added_key}", added, data["added_mass"][added_key], m.half_ci))
        for term, table, key in (("linear", "linear_damping", lin_key), ("quadratic", "quadratic_damping", quad_key)):
            est: Estimate = fit.terms[term]
            if est.fitted:
                out.append(Change(f"{table}.{key}", min(est.value, 0.0), data[table][key], est.half_ci))
        if axis == "heave" and fit.terms["net"].fitted:
            net = fit.terms["net"]
            out.append(Change("buoyancy_n", prior.weight_n - net.value, prior.buoyancy_n, net.half_ci))
    tc = ident.time_constant
    if tc.identified:
        half = max(tc.value_s - tc.low_s, tc.high_s - tc.value_s)
        for i, t in enumerate(prior.thrusters):
            out.append(Change(f"thrusters[{i}].time_constant_s", tc.value_s, t.time_constant_s, half))
    return out


def apply(prior: VehicleConfig, found: list[Change], name: str | None = None) -> VehicleConfig:
    """``prior`` with the changes applied (validated like any vehicle file)."""
    data = json.loads(prior.model_dump_json())
    for c in found:
        _set(data, c.key, float(f"{c.value:.6g}"))
    data["name"] = name or f"{prior.name}_identified"
    return validate_data(VehicleConfig, data, Path("<identified>"))


def _set(data: dict[str, Any], key: str, value: float) -> None:
    node: Any = data
    parts = key.split(".")
    for part in parts[:-1]:
        name, _, index = part.partition("[")
        node = node[name] if not index else node[name][int(index.rstrip("]"))]
    name, _, index = parts[-1].partition("[")
    if index:
        node[name][int(index.rstrip("]"))] = value
    else:
        node[name] = value


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if math.isfinite(float(v)) else "nan"
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to a vehicle file")


def vehicle_toml(config: VehicleConfig, found: list[Change], header: list[str], sources: str) -> str:
    """A complete vehicle file for ``config``; changed keys carry their interval and source."""
    notes = {c.key: f"identified +- {c.half_ci:.3g} (95 % CI), prior {c.prior:.6g}, from {sources}" for c in found}
    data = json.loads(config.model_dump_json())
    lines = [f"# {line}".rstrip() for line in header]

    def line(key: str, value: Any, path: str) -> str:
        note = notes.get(path) or next((f"[{i}] {notes[f'{path}[{i}]']}" for i in range(3) if f"{path}[{i}]" in notes), None)
        return f"{key} = {_value(value)}" + (f"  # {note}" if note else "")

    for key in ("name", "description", "mass_kg", "inertia_kg_m2", "r_g_m", "r_b_m", "weight_n", "buoyancy_n",
                "hull_height_m"):
        lines.append(line(key, data[key], key))
    if data.get("allocation_matrix") is not None:
        lines.append("allocation_matrix = [")
        lines.extend(f"    {_value(row)}," for row in data["allocation_matrix"])
        lines.append("]")
    for table in TABLES:
        lines += ["", f"[{table}]"]
        lines.extend(line(k, v, f"{table}.{k}") for k, v in data[table].items())
    for i, thruster in enumerate(data["thrusters"]):
        lines += ["", "[[thrusters]]"]
        lines.extend(line(k, v, f"thrusters[{i}].{k}") for k, v in thruster.items())
    lines += ["", "[thrust_curve]"]
    lines.extend(line(k, v, f"thrust_curve.{k}") for k, v in data["thrust_curve"].items())
    for sensor, table in data["sensors"].items():
        lines += ["", f"[sensors.{sensor}]"]
        lines.extend(line(k, v, f"sensors.{sensor}.{k}") for k, v in table.items())
    return "\n".join(lines) + "\n"


def intervals(path: Path | str) -> dict[str, float]:
    """The 95 % half-widths written by :func:`vehicle_toml`, by dotted key (``added_mass.X_udot``,
    ``buoyancy_n``, ``thrusters[0].time_constant_s``): what `tune` uses as its spread."""
    table = ""
    thruster = -1
    out: dict[str, float] = {}
    for raw in Path(vehicle_path(path)).read_text(encoding="utf-8").splitlines():
        text = raw.strip()
        if text.startswith("[[thrusters]]"):
            thruster += 1
            table = f"thrusters[{thruster}]"
            continue
        if text.startswith("["):
            table = text.strip("[]").strip()
            continue
        match = _INTERVAL.search(text)
        if match and "=" in text:
            key = text.split("=", 1)[0].strip()
            out[f"{table}.{key}" if table else key] = float(match.group(1))
    return out


def write_vehicle(path: Path, config: VehicleConfig, found: list[Change], header: list[str], sources: str) -> Path:
    text = vehicle_toml(config, found, header, sources)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path

