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
    a = np.asarray(angle, dtype=float)
    wrapped = math.pi - np.mod(math.pi - a, TWO_PI)
    # np.mod can round up to exactly 2 pi for tiny negative arguments: keep -pi out
    return np.where(wrapped <= -math.pi, wrapped + TWO_PI, wrapped)


def earth_to_body(psi: np.ndarray, north: np.ndarray, east: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R(psi)^T applied to an earth-frame horizontal vector: returns (x_body, y_body)."""
    c = np.cos(psi)
    s = np.sin(psi)
    return c * north + s * east, -s * north + c * east


def _to_body(psi: np.ndarray, earth: np.ndarray) -> np.ndarray:
    x, y = earth_to_body(psi, earth[..., 0], earth[..., 1])
    return np.stack((x, y, earth[..., 2], earth[..., 3]), axis=-1)


def axis_errors(state: AxisState, ref: AxisReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-frame errors of one control step, each (..., 4) over (surge, sway, heave, yaw).

    e1: position error (m, m, m, rad): R(psi)^T [n - n_d, e - e_d], depth - depth_d,
        wrap(psi - psi_d).
    e2: velocity error (m/s, rad/s): body velocity [u, v, w, r] minus the desired earth
        velocity rotated likewise (eq 15, e2 = x2 - x2d).
    xdd_d_body: desired acceleration rotated likewise (m/s^2, rad/s^2), the x2d-dot of eq 21.
    """
    position = np.asarray(state.position, dtype=float)
    velocity = np.asarray(state.velocity, dtype=float)
    psi = position[..., 3]
    delta = position - np.asarray(ref.position, dtype=float)
    ex, ey = earth_to_body(psi, delta[..., 0], delta[..., 1])
    e1 = np.stack((ex, ey, delta[..., 2], wrap_angle(delta[..., 3])), axis=-1)
    e2 = velocity - _to_body(psi, np.asarray(ref.velocity, dtype=float))
    xdd_d_body = _to_body(psi, np.asarray(ref.acceleration, dtype=float))
    return e1, e2, xdd_d_body
