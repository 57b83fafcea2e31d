"""What the simulator flies, when it is not the station's own vehicle file.

``--sim-vehicle F`` makes the simulator fly vehicle file F while the station's nominal
model, gains, allocation and thruster map still come from ``--vehicle`` (the realistic
mismatch: the file is never the vehicle). ``--sim-scale damping=0.6,mass=1.3`` scales the
simulated vehicle's damping, mass and added mass (sim.perturb). ``--current
SPEED[@FROM_DEG]`` sets a constant horizontal current.

Functions (pure, shared by ``sim``, ``compare``, the results generator and sweeps):

- :func:`sim_vehicle_params` (name or file, optional scale) -> ``vehicle.params.VehicleParams``
- :func:`check_flyable` (station params, simulated params): same thruster count, or a clear
  error
- :func:`parse_current` ("0.2@90") -> NED velocity (m/s)
"""

from __future__ import annotations

import math
from pathlib import Path

from sim.perturb import VehicleScale, parse_scale, scale_vehicle
from station.config.vehicle import load_vehicle
from station.paths import shipped
from vehicle.params import VehicleParams

# a current given without a direction flows east (comes from 270 deg), across a north leg,
# as compare's nominal case
DEFAULT_CURRENT_FROM_DEG = 270.0

__all__ = [
    "DEFAULT_CURRENT_FROM_DEG",
    "VehicleScale",
    "check_flyable",
    "current_ned",
    "parse_current",
    "parse_scale",
    "scale_vehicle",
    "sim_vehicle_params",
    "simulated_vehicle",
]


def sim_vehicle_params(name_or_path: str | Path, scale: VehicleScale | None = None) -> VehicleParams:
    """The simulated vehicle: a shipped name (``bluerov2``) or a vehicle file, validated,
    optionally scaled (:func:`sim.perturb.scale_vehicle`). Raises ConfigError for a bad file."""
    params = load_vehicle(shipped("vehicles", name_or_path)).to_params()
    return params if scale is None else scale_vehicle(params, scale)


def simulated_vehicle(
    station: VehicleParams, sim_vehicle: str | Path | None, sim_scale: str | VehicleScale | None
) -> VehicleParams | None:
    """What ``--sim-vehicle F`` and ``--sim-scale SPEC`` ask the simulator to fly: vehicle F
    (else the station's own ``station`` params) scaled by SPEC; None when neither is given
    (the simulator flies the station's file). Checks the thruster count (:func:`check_flyable`).
    Raises ConfigError for a bad file, ValueError for a bad scale or layout."""
    if sim_vehicle is None and sim_scale is None:
        return None
    if isinstance(sim_scale, str):
        try:
            scale: VehicleScale | None = parse_scale(sim_scale)
        except ValueError as exc:
            raise ValueError(f"--sim-scale {sim_scale!r}: {exc}") from None
    else:
        scale = sim_scale
    base = station if sim_vehicle is None else load_vehicle(shipped("vehicles", sim_vehicle)).to_params()
    flown = base if scale is None else scale_vehicle(base, scale)
    check_flyable(station, flown)
    return flown


def check_flyable(station: VehicleParams, simulated: VehicleParams) -> None:
    """The station commands one value per thruster of its own file: the simulated vehicle
    must have as many thrusters (positions, directions and curve may differ: that is the
    mismatch being studied). Raises ValueError naming both."""
    if station.n_thrusters != simulated.n_thrusters:
        raise ValueError(
            f"--sim-vehicle {simulated.name}: {simulated.n_thrusters} thrusters, but the station's vehicle "
            f"{station.name} commands {station.n_thrusters}: expected the same number of thrusters"
        )


def current_ned(speed_m_s: float, from_deg: float = DEFAULT_CURRENT_FROM_DEG) -> tuple[float, float, float]:
    """NED velocity (m/s) of a horizontal current of ``speed_m_s`` coming FROM ``from_deg``
    (compass degrees, 0 = from the north, so it flows south; the meteorological convention)."""
    if not (math.isfinite(speed_m_s) and speed_m_s >= 0.0):
        raise ValueError(f"current speed {speed_m_s!r} m/s: expected a finite speed >= 0")
    if not math.isfinite(from_deg):
        raise ValueError(f"current direction {from_deg!r} deg: expected a finite compass angle")
    towards = math.radians(from_deg + 180.0)
    north, east = speed_m_s * math.cos(towards), speed_m_s * math.sin(towards)
    return (0.0 if abs(north) < 1e-15 else north, 0.0 if abs(east) < 1e-15 else east, 0.0)


def parse_current(text: str) -> tuple[float, float, float]:
    """``SPEED[@FROM_DEG]`` (m/s, compass degrees the current comes from; default 270, i.e.
    flowing east) -> NED velocity (m/s). E.g. ``0.2@0``: 0.2 m/s from the north."""
    speed_text, sep, from_text = text.partition("@")
    try:
        speed = float(speed_text)
        from_deg = float(from_text) if sep else DEFAULT_CURRENT_FROM_DEG
    except ValueError:
        raise ValueError(
            f"--current {text!r}: expected SPEED[@FROM_DEG], m/s and the compass direction it comes from, e.g. 0.2@90"
        ) from None
    try:
        return current_ned(speed, from_deg)
    except ValueError as exc:
        raise ValueError(f"--current {text!r}: {exc}") from None
