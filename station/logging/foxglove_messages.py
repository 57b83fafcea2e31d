"""The standard Foxglove messages the run log writes, as JSON dicts.

``/tf`` carries ``foxglove.FrameTransform``, ``/events`` ``foxglove.Log`` and
``/vehicle/model`` ``foxglove.SceneUpdate``; all follow the official JSON schemas vendored
in ``foxglove_schemas/``. Times are ``{sec, nsec}`` taken from the message's log time (ns).

Frames (Foxglove's 3D panel takes a frame's +z as up, so every frame it displays is z-up):

- ``world``: the earth frame turned half a turn about north: x north, y west, z up,
  origin on the surface (z = -depth). The 3D panel's surface grid lies in its z = 0 plane.
- ``base_link``: the FRD body frame (x forward, y starboard, z down), child of ``world``.
  The vehicle model (a box the size of the hull and an arrow pointing forward) is drawn
  in it.
- ``base_level``: child of ``world`` at the vehicle's position, turned by the heading
  only (x along the heading, z up): the levelled frame the 3D camera follows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

# foxglove.LogLevel (Log.json): 0 UNKNOWN, 1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL.
LOG_LEVELS: dict[str, int] = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}


def timestamp(log_time_ns: int) -> dict[str, int]:
    """foxglove ``time`` {sec, nsec} of a non-negative time in nanoseconds."""
    sec, nsec = divmod(int(log_time_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def log_level(level: str) -> int:
    """The foxglove.LogLevel number of ``level`` ("debug" | "info" | "warning" | "error" | "fatal")."""
    try:
        return LOG_LEVELS[level]
    except (KeyError, TypeError):
        raise ValueError(f"event level = {level!r}: expected one of {', '.join(LOG_LEVELS)}") from None


def frame_transform(
    log_time_ns: int,
    translation: Sequence[float],
    rotation: Sequence[float],
    parent: str,
    child: str,
) -> dict[str, Any]:
    """A foxglove.FrameTransform dict: ``child`` posed in ``parent``.

    translation: (x, y, z) of the child origin in the parent frame, metres.
    rotation: unit quaternion (x, y, z, w) rotating child axes into parent axes.
    Raises ValueError when a component is not a finite number (the official schema types
    them ``number``; an unknown pose is not drawn rather than drawn wrong).
    """
    # unpacked and converted one by one: generators cost more than the message (every tick, twice)
    tx, ty, tz = translation
    qx, qy, qz, qw = rotation
    tx, ty, tz, qx, qy, qz, qw = float(tx), float(ty), float(tz), float(qx), float(qy), float(qz), float(qw)
    isfinite = math.isfinite
    if not (isfinite(tx) and isfinite(ty) and isfinite(tz) and isfinite(qx) and isfinite(qy) and isfinite(qz)
            and isfinite(qw)):
        raise ValueError(
            f"/tf {parent}->{child}: translation {tuple(translation)} / rotation {tuple(rotation)}:"
            " expected finite numbers"
        )
    return {
        "timestamp": timestamp(log_time_ns),
        "parent_frame_id": parent,
        "child_frame_id": child,
        "translation": {"x": tx, "y": ty, "z": tz},
        "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
    }


def log_message(log_time_ns: int, level: int, message: str, name: str) -> dict[str, Any]:
    """A foxglove.Log dict; ``level`` is the foxglove.LogLevel number (see :func:`log_level`)."""
    return {
        "timestamp": timestamp(log_time_ns),
        "level": level,
        "message": str(message),
        "name": str(name),
        "file": "",
        "line": 0,
    }


def quaternion_from_rpy(
    roll_rad: float, pitch_rad: float, yaw_rad: float
) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of the ZYX Euler angles (yaw, then pitch, then roll).

    With NED earth and FRD body frames, yaw is the heading; the quaternion rotates body
    axes into earth axes (the usual aerospace/marine ZYX convention).
    """
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


# BlueROV2 frame, length x width x height (m): the box drawn as the vehicle in the 3D panel.
VEHICLE_BOX_M = (0.457, 0.575, 0.254)
MODEL_ENTITY = "vehicle"
HULL_RGBA = {"r": 1.0, "g": 0.78, "b": 0.0, "a": 1.0}  # yellow: apart from the blue surface grid
ARROW_RGBA = {"r": 0.85, "g": 0.1, "b": 0.1, "a": 1.0}


def level_rotation(heading_rad: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of ``base_level`` in ``world``: a turn about world +z (up)
    by minus the heading (heading is clockwise seen from above, i.e. about NED +z down)."""
    half = -0.5 * float(heading_rad)
    return (0.0, 0.0, math.sin(half), math.cos(half))


def vehicle_model(
    log_time_ns: int, frame_id: str = "base_link", size_m: Sequence[float] = VEHICLE_BOX_M
) -> dict[str, Any]:
    """A foxglove.SceneUpdate drawing the vehicle in ``frame_id``: a box of ``size_m`` (x, y,
    z metres) centred on the frame origin and an arrow along +x (forward), frame-locked, no
    lifetime (it stays until replaced by the next update of the same entity id)."""
    sx, sy, sz = (float(v) for v in size_m)
    identity = {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
    return {
        "deletions": [],
        "entities": [
            {
                "timestamp": timestamp(log_time_ns),
                "frame_id": frame_id,
                "id": MODEL_ENTITY,
                "lifetime": {"sec": 0, "nsec": 0},
                "frame_locked": True,
                "metadata": [{"key": "model", "value": "hull box + forward arrow"}],
                "arrows": [
                    {
                        "pose": identity,
                        "shaft_length": 0.6 * sx,
                        "shaft_diameter": 0.04,
                        "head_length": 0.15,
                        "head_diameter": 0.1,
                        "color": ARROW_RGBA,
                    }
                ],
                "cubes": [{"pose": identity, "size": {"x": sx, "y": sy, "z": sz}, "color": HULL_RGBA}],
                "spheres": [],
                "cylinders": [],
                "lines": [],
                "triangles": [],
                "texts": [],
                "models": [],
            }
        ],
    }
