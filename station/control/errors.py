"""Tracking errors of the 4-DOF law, in the body frame (measured minus desired, eq 14).

The paper mixes earth-frame position (north, east) with body-frame velocity (u, v), which
holds only at heading 0. Here the north/east position error, and the desired north/east
velocity and acceleration, are rotated into the body frame by the measured heading psi:

    [e_x, e_y] = R(psi)^T [n - n_d, e - e_d],   R(psi) = [[cos, -sin], [sin, cos]]

Depth is positive down in both frames (roll and pitch are neglected, paper assumption 4),
and the heading error is wrapped to (-pi, pi]. The term from the rotation rate of R(psi)
(r times the position error) is neglected in e2, as in the paper's decoupled model.
"""

from __future__ import annotations

import math

import numpy as np

from station.control.types import AxisReference, AxisState

TWO_PI = 2.0 * math.pi


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Angle(s) in radians wrapped to (-pi, pi]; any shape."""
    wrapped = math.pi - np.mod(math.pi - np.asarray(angle, dtype=float), TWO_PI)
    # np.mod can round up to exactly 2 pi for tiny negative arguments: keep -pi out
    return wrapped + TWO_PI * (wrapped <= -math.pi)


# Columns are taken as ``a.T[i]`` rather than ``a[..., i]``: the same view for any batch
# shape, and a numpy scalar (not a 0-d array) for one vehicle, which is ten times cheaper.


def _rotate_horizontal(out: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """In place: the north/east columns of ``out`` (..., 4) become body x/y by R(psi)^T."""
    cols = out.T
    north, east = cols[0].copy(), cols[1].copy()
    cols[0] = c * north + s * east
    cols[1] = c * east - s * north
    return out


def axis_errors(state: AxisState, ref: AxisReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-frame errors of one control step, each (..., 4) over (surge, sway, heave, yaw).

    e1: position error (m, m, m, rad): R(psi)^T [n - n_d, e - e_d], depth - depth_d,
        wrap(psi - psi_d).
    e2: velocity error (m/s, rad/s): body velocity [u, v, w, r] minus the desired earth
        velocity rotated likewise (eq 15, e2 = x2 - x2d).
    xdd_d_body: desired acceleration rotated likewise (m/s^2, rad/s^2), the x2d-dot of eq 21.
    """
    position = np.asarray(state.position, dtype=float)
    psi = position.T[3]
    c = np.cos(psi)
    s = np.sin(psi)
    e1 = _rotate_horizontal(position - np.asarray(ref.position, dtype=float), c, s)
    e1.T[3] = wrap_angle(e1.T[3])
    desired_velocity = _rotate_horizontal(_fresh(ref.velocity, position.shape), c, s)
    e2 = np.asarray(state.velocity, dtype=float) - desired_velocity
    xdd_d_body = _rotate_horizontal(_fresh(ref.acceleration, position.shape), c, s)
    return e1, e2, xdd_d_body


def _fresh(values: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """A float copy of ``values``, broadcast up to ``shape`` when it has fewer dimensions
    (one reference for a batch of vehicles)."""
    array = np.asarray(values, dtype=float)
    if array.shape != shape:
        array = np.broadcast_to(array, np.broadcast_shapes(array.shape, shape))
    return np.array(array)
