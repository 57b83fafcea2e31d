"""The paper's decoupled 4-DOF model (eqs 1-4) as a plant: surge, sway, heave and yaw.

Per axis, in the body frame, with Fossen-signed coefficients (<= 0):

    (m - X_udot)   du/dt = X_u u + X_u|u| u|u| + F_x                 (eq 1, see below)
    (m - Y_vdot)   dv/dt = Y_v v + Y_v|v| v|v| + F_y                 (eq 2)
    (m - Z_wdot)   dw/dt = Z_w w + Z_w|w| w|w| + (W - B) + F_z       (eq 3 plus net buoyancy)

(B with the free-surface fraction of :func:`sim.rigid_body.submerged_buoyancy`)
    (I_z - N_rdot) dr/dt = N_r r + N_r|r| r|r| + N                   (eq 4)

Eq. 1 of the paper writes X_uu u^2, which drags the same way whichever way the vehicle
moves; the surge axis here uses X_u|u| u|u| like the other three (docs/design.md section 1).
Roll and pitch are held at zero. The thruster wrench is projected onto (X, Y, Z, N).
Kinematics: north/east rates are the body velocity rotated by the heading, depth rate = w,
heading rate = r. With a water current the damping acts on the relative velocity and the
same current term as in the 6-DOF model is added (see :mod:`sim.rigid_body`).

The state uses the 6-DOF layout so both plants are interchangeable:
y = [north, east, down, roll=0, pitch=0, yaw, u, v, w, p=0, q=0, r].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sim.rigid_body import RigidBody, submerged_buoyancy
from sim.rigid_body_rhs import Components, clip_float, component_constant

AXES_OF_SIX = (0, 1, 2, 5)  # X, Y, Z, N


def axis_inertia(body: RigidBody) -> np.ndarray:
    """E = (m - X_udot, m - Y_vdot, m - Z_wdot, I_z - N_rdot) of paper eq 5, shape (..., 4)."""
    m = np.asarray(body.mass, dtype=float)
    added = np.asarray(body.added, dtype=float)
    return np.stack(
        (m - added[..., 0], m - added[..., 1], m - added[..., 2], body.inertia[..., 2] - added[..., 5]),
        axis=-1,
    )


def derivative(
    body: RigidBody, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray, current_ned: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(eta_dot, nu_dot) of the decoupled model, arrays of shape (..., 6) like the 6-DOF one."""
    psi = eta[..., 5]
    c, s = np.cos(psi), np.sin(psi)
    u, v, w, r = nu[..., 0], nu[..., 1], nu[..., 2], nu[..., 5]
    zero = np.zeros_like(u)
    eta_dot = np.stack((c * u - s * v, s * u + c * v, w, zero, zero, r), axis=-1)
    if current_ned is None:
        ur, vr, wr = u, v, w
        cx = cy = zero
    else:
        cx = c * current_ned[..., 0] + s * current_ned[..., 1]
        cy = -s * current_ned[..., 0] + c * current_ned[..., 1]
        ur, vr, wr = u - cx, v - cy, w - current_ned[..., 2]
    vel = np.stack((ur, vr, wr, r), axis=-1)
    lin = body.linear[..., AXES_OF_SIX]
    quad = body.quadratic[..., AXES_OF_SIX]
    forces = (lin + quad * np.abs(vel)) * vel + tau[..., AXES_OF_SIX]
    forces[..., 2] += body.weight - submerged_buoyancy(eta[..., 2], body.buoyancy, body.hull_height)
    acc = forces * (1.0 / axis_inertia(body))
    # nu_c_dot = -omega x v_c^b with omega = (0, 0, r)
    nu_dot = np.stack(
        (acc[..., 0] + cy * r, acc[..., 1] - cx * r, acc[..., 2], zero, zero, acc[..., 3]), axis=-1
    )
    return eta_dot, nu_dot


class DecoupledRhs:
    """The same equations per component, for one vehicle (floats, ``math``) or a batch
    ((N,) arrays per component, numpy), like :class:`sim.rigid_body_rhs.RigidBodyRhs`."""

    __slots__ = (
        "_buoyancy",
        "_clip",
        "_cos",
        "_inv",
        "_inv_height",
        "_lin",
        "_quad",
        "_sin",
        "_surface",
        "_weight",
        "batch",
    )

    def __init__(self, body: RigidBody) -> None:
        self.batch = np.ndim(body.mass) == 1
        self._cos: Callable[[Any], Any] = np.cos if self.batch else math.cos
        self._sin: Callable[[Any], Any] = np.sin if self.batch else math.sin
        self._inv = tuple(component_constant(1.0 / e) for e in np.moveaxis(axis_inertia(body), -1, 0))
        self._lin = tuple(component_constant(body.linear[..., i]) for i in AXES_OF_SIX)
        self._quad = tuple(component_constant(body.quadratic[..., i]) for i in AXES_OF_SIX)
        self._clip = np.clip if self.batch else clip_float
        self._weight = component_constant(body.weight)
        self._buoyancy = component_constant(body.buoyancy)
        h = np.asarray(body.hull_height, dtype=float)
        self._surface = bool(np.any(h > 0.0))
        self._inv_height = component_constant(np.where(h > 0.0, 1.0 / np.where(h > 0.0, h, 1.0), 0.0))

    def __call__(self, y: Components, tau: Components, current_ned: Components | None) -> list[Any]:
        """dy/dt (list of 12 components) under body wrench ``tau`` (N, N m) and NED current
        (m/s) or None."""
        down, psi, u, v, w, r = y[2], y[5], y[6], y[7], y[8], y[11]
        c, s = self._cos(psi), self._sin(psi)
        i1, i2, i3, i4 = self._inv
        l1, l2, l3, l4 = self._lin
        q1, q2, q3, q4 = self._quad
        zero = 0.0 * psi
        if self._surface:  # net buoyancy with the submerged fraction (free surface)
            net = self._weight - self._buoyancy * self._clip(0.5 + down * self._inv_height, 0.0, 1.0)
        else:
            net = self._weight - self._buoyancy
        if current_ned is None:
            du = ((l1 + q1 * abs(u)) * u + tau[0]) * i1
            dv = ((l2 + q2 * abs(v)) * v + tau[1]) * i2
            dw = ((l3 + q3 * abs(w)) * w + tau[2] + net) * i3
        else:
            cx = c * current_ned[0] + s * current_ned[1]  # R_z(psi)^T v_c
            cy = c * current_ned[1] - s * current_ned[0]
            ur, vr, wr = u - cx, v - cy, w - current_ned[2]
            # plus nu_c_dot = -omega x v_c^b, omega = (0, 0, r)
            du = ((l1 + q1 * abs(ur)) * ur + tau[0]) * i1 + cy * r
            dv = ((l2 + q2 * abs(vr)) * vr + tau[1]) * i2 - cx * r
            dw = ((l3 + q3 * abs(wr)) * wr + tau[2] + net) * i3
        dr = ((l4 + q4 * abs(r)) * r + tau[5]) * i4
        return [c * u - s * v, s * u + c * v, w, zero, zero, r, du, dv, dw, zero, zero, dr]
