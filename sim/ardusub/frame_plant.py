"""The simulated ArduSub vehicle's own thrusters: ArduSub's frame, not the station's vehicle file.

As ArduSub SITL does (``libraries/SITL/SIM_Submarine.cpp``: the thruster geometry *is* the motor
factor table), motor n of the frame pushes along its factor row (:mod:`vehicle.ardusub_frames`)
for a pulse above 1500 us on servo n, times MOT_n_DIRECTION: the simulated vehicle's parameters
are right for its hardware, as on a vehicle set up in QGC/Cockpit, and with every direction +1
(the firmware default) it is SITL exactly. What the station's vehicle file says about
directions and ``reversed`` flags never reaches this plant, so a wrong file shows up as the
vehicle going the wrong way, as it would in the water.

From the vehicle file the plant takes only physics: mass, damping, the thrust curve, each
thruster's time constant and position (thruster n of the file must sit where motor n of the
frame does, checked against the factors' roll, pitch and yaw signs).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from sim.vehicle import SimVehicle
from vehicle.ardusub_frames import factor_rows, frame_name, push, turns
from vehicle.params import ThrusterParams, VehicleParams

MOMENT_EPS = 1e-6


def frame_thrusters(
    params: VehicleParams, frame_config: int, motor_directions: Sequence[int] | None = None
) -> tuple[ThrusterParams, ...]:
    """Thruster n: the file's thruster n's position and time constant, pushing along motor n's
    factor row times MOT_n_DIRECTION (default +1) for a positive command, never reversed.
    ValueError when the file has another number of thrusters or a thruster elsewhere."""
    rows = factor_rows(frame_config)
    if params.n_thrusters != len(rows):
        raise ValueError(
            f"FRAME_CONFIG {frame_config} ({frame_name(frame_config)}) has {len(rows)} motors but vehicle "
            f"{params.name!r} has {params.n_thrusters} thrusters: expected FRAME_CONFIG 1 for 6 thrusters, 2 for 8"
        )
    directions = list(motor_directions or ())
    directions += [1] * (len(rows) - len(directions))
    out = []
    for n, (row, thruster, d) in enumerate(zip(rows, params.thrusters, directions, strict=False), start=1):
        e = np.asarray(push(row), dtype=float)
        moment = np.cross(np.asarray(thruster.position_m, dtype=float), e)
        for axis, want, got in zip(("roll", "pitch", "yaw"), turns(row), moment):
            if want != 0.0 and not got * want > MOMENT_EPS:
                raise ValueError(
                    f"vehicle {params.name!r} thruster {n} ({thruster.name}) at {list(thruster.position_m)} m does not "
                    f"sit where {frame_name(frame_config)} motor {n} does (its {axis} factor is {want:+g}): the "
                    "simulated ArduSub takes thruster n's position from the file's n-th thruster"
                )
        direction = tuple(float(x) * d for x in e)
        out.append(replace(thruster, direction=direction, reversed=False))  # type: ignore[arg-type]
    return tuple(out)


def frame_plant_params(
    params: VehicleParams, frame_config: int, motor_directions: Sequence[int] | None = None
) -> VehicleParams:
    """``params`` with the frame's thrusters (:func:`frame_thrusters`) and their allocation matrix."""
    thrusters = frame_thrusters(params, frame_config, motor_directions)
    r = np.array([t.position_m for t in thrusters], dtype=float)
    e = np.array([t.direction for t in thrusters], dtype=float)
    b = np.concatenate((e, np.cross(r, e)), axis=1).T
    return replace(
        params, thrusters=thrusters, allocation_matrix=tuple(tuple(float(x) for x in row) for row in b)
    )


def build_plant(
    params: VehicleParams, frame_config: int, motor_directions: Sequence[int] | None = None, **plant: Any
) -> SimVehicle:
    """A :class:`SimVehicle` of ``params``'s physics with the frame's thrusters; ``plant`` goes to
    SimVehicle (seed, model, initial_eta, ...)."""
    return SimVehicle(frame_plant_params(params, frame_config, motor_directions), **plant)


def follows_frame(params: VehicleParams, frame_config: int, motor_directions: Sequence[int] | None) -> bool:
    """True when ``params``'s thrusters already push as the frame says (a plant built here)."""
    rows = factor_rows(frame_config)
    if params.n_thrusters != len(rows):
        return False
    directions = list(motor_directions or ()) + [1] * len(rows)
    for row, thruster, d in zip(rows, params.thrusters, directions, strict=False):
        want = np.asarray(push(row)) * d
        if thruster.reversed or not np.allclose(thruster.direction, want, atol=1e-9):
            return False
    return True
