"""The two standard Foxglove messages the run log writes, as JSON dicts.

``/tf`` carries ``foxglove.FrameTransform`` (pose of ``base_link`` in ``world``) and
``/events`` carries ``foxglove.Log``; both follow the official JSON schemas vendored in
``foxglove_schemas/``. Times are ``{sec, nsec}`` taken from the message's log time (ns).

Frames: the station logs the vehicle pose with ``world`` = the NED earth frame (x north,
y east, z down, metres) and ``base_link`` = the FRD body frame. Foxglove's 3D panel draws
its fixed frame z-up, so depth appears as height above the grid there.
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
    tx, ty, tz = (float(v) for v in translation)
    qx, qy, qz, qw = (float(v) for v in rotation)
    if not all(math.isfinite(v) for v in (tx, ty, tz, qx, qy, qz, qw)):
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
