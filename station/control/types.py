"""Arrays that flow through the control step. Every field has shape ``(..., 4)`` over the
axes (surge, sway, heave, yaw) with an optional leading batch dimension."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

AXES = ("surge", "sway", "heave", "yaw")
SURGE, SWAY, HEAVE, YAW = range(4)


@dataclass(frozen=True, slots=True)
class AxisState:
    """Estimated vehicle state for the 4-DOF law.

    position: earth-frame [north_m, east_m, depth_m, heading_rad], shape (..., 4).
    velocity: body-frame [u_m_s, v_m_s, w_m_s, r_rad_s], shape (..., 4).

    One vehicle's may also be tuples of 4 Python floats (the loop passes the estimate's own:
    the laws' float path reads them as they are, no array built to be unpacked again).
    """

    position: np.ndarray
    velocity: np.ndarray


@dataclass(frozen=True, slots=True)
class AxisReference:
    """Desired trajectory in the earth frame: [north_m, east_m, depth_m, heading_rad] and
    its first and second time derivatives, each shape (..., 4)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True, slots=True)
class AxisOutput:
    """Everything one control step computed, per axis, for logging.

    e1: position error in the body frame (m, m, m, rad), measured minus desired.
    e2: velocity error in the body frame (m/s, rad/s).
    s: sliding variable C e1 + e2 (zero for PID).
    k: reaching-law gain in use (fixed for SMC, fuzzy for FSMC, zero for PID).
    u: commanded acceleration (m/s^2, rad/s^2), u = E^-1 F.
    force: F = E u, generalised force per axis (N, N, N, N m).
    """

    e1: np.ndarray
    e2: np.ndarray
    s: np.ndarray
    k: np.ndarray
    u: np.ndarray
    force: np.ndarray
