"""The paper's decoupled 4-DOF nominal model (eqs 1-5, 11-13), with Fossen's signs.

Axes are (surge, sway, heave, yaw); velocities are body-frame [u, v, w, r] (FRD, m/s and
rad/s), forces [X, Y, Z, N] in N and N m.

    E dx/dt = F_vis(x) + F                               (eq 5)
    E       = diag(m - X_udot, m - Y_vdot, m - Z_wdot, I_z - N_rdot)
    F_vis   = lin * x + quad * x |x|  (+ net weight on heave, see below)
    alpha   = E^-1 F_vis                                 (eq 12)

Surge uses X_u u + X_u|u| u|u| like the other axes, not the paper's X_uu u^2 (eq 1), which
pushes the same way whichever way the vehicle moves (docs/design.md section 1).

Coupling: the paper's model neglects it (section 2); the 6-DOF plant does not. F_vis here
adds the horizontal Coriolis terms and the Munk moment (``coriolis``, on by default), which
the law then cancels like the drag; see :func:`f_vis`.

Heave: the paper's model has no restoring force; the sliding-mode law treats net buoyancy as
a disturbance. When the vehicle's weight W and buoyancy B are known, :func:`nominal_model`
adds the net weight W - B (N, positive down in NED, Fossen's sign) to the heave row of F_vis
as a feed-forward term, so the law cancels it instead of riding it out (on by default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle.params import VehicleParams

# indices of (surge, sway, heave, yaw) in six-DOF vectors (X, Y, Z, K, M, N)
AXIS_DOF = (0, 1, 2, 5)


def _frozen(values: object, name: str) -> np.ndarray:
    array = np.array(values, dtype=float)
    if array.shape != (4,):
        raise ValueError(f"{name}: expected 4 values (surge, sway, heave, yaw), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name}: expected finite numbers, got {array.tolist()}")
    array.flags.writeable = False
    return array


@dataclass(frozen=True, slots=True)
class NominalModel:
    """Per-axis nominal model, arrays of shape (4,) over (surge, sway, heave, yaw).

    inertia: E diagonal, kg (surge, sway, heave) and kg m^2 (yaw); rigid body plus added mass.
    linear_damping: X_u, Y_v, Z_w, N_r (Fossen sign, <= 0 for a passive hull), N s/m, N m s/rad.
    quadratic_damping: X_u|u|, Y_v|v|, Z_w|w|, N_r|r| (Fossen sign, <= 0), N s^2/m^2, N m s^2/rad^2.
    net_buoyancy_n: W - B in newtons, positive down (heavy vehicle); 0 when not fed forward.
    coriolis: whether F_vis carries the horizontal Coriolis and Munk terms (see f_vis).
    """

    inertia: np.ndarray
    linear_damping: np.ndarray
    quadratic_damping: np.ndarray
    net_buoyancy_n: float = 0.0
    coriolis: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "inertia", _frozen(self.inertia, "inertia"))
        object.__setattr__(self, "linear_damping", _frozen(self.linear_damping, "linear_damping"))
        object.__setattr__(self, "quadratic_damping", _frozen(self.quadratic_damping, "quadratic_damping"))
        if np.any(self.inertia <= 0.0):
            raise ValueError(f"inertia: expected every entry > 0, got {self.inertia.tolist()}")
        if not np.isfinite(self.net_buoyancy_n):
            raise ValueError(f"net_buoyancy_n: expected a finite number, got {self.net_buoyancy_n}")


def nominal_model(
    params: VehicleParams, *, net_buoyancy_feedforward: bool = True, coriolis: bool = True
) -> NominalModel:
    """The 4-DOF nominal model of a vehicle.

    E_i = m - X_udot, m - Y_vdot, m - Z_wdot, I_z - N_rdot (added mass carries Fossen's sign,
    so it adds to the rigid-body term). With ``net_buoyancy_feedforward`` the heave axis
    carries W - B (N, positive down); with ``coriolis`` (default) the horizontal Coriolis and
    Munk terms (:func:`f_vis`).
    """
    added = np.asarray(params.added_mass, dtype=float)
    lin = np.asarray(params.linear_damping, dtype=float)
    quad = np.asarray(params.quadratic_damping, dtype=float)
    for name, values in (("added_mass", added), ("linear_damping", lin), ("quadratic_damping", quad)):
        if values.shape != (6,):
            raise ValueError(f"{params.name}: {name}: expected 6 values (X..N), got shape {values.shape}")
    rigid = np.array([params.mass_kg, params.mass_kg, params.mass_kg, params.inertia_kg_m2[2]])
    idx = list(AXIS_DOF)
    net = params.weight_n - params.buoyancy_n if net_buoyancy_feedforward else 0.0
    return NominalModel(
        inertia=rigid - added[idx],
        linear_damping=lin[idx],
        quadratic_damping=quad[idx],
        net_buoyancy_n=float(net),
        coriolis=coriolis,
    )


def f_vis(model: NominalModel, velocity: np.ndarray) -> np.ndarray:
    """Hydrodynamic (plus net-weight) force per axis, eq 5: lin x + quad x|x| (+ W - B on heave).

    velocity: body-frame [u, v, w, r], shape (..., 4). Returns N / N m, shape (..., 4).
    """
    v = np.asarray(velocity, dtype=float)
    # eq 1-4 with Fossen signs; surge uses X_u|u| u|u| (docs/design.md section 1)
    out = model.linear_damping * v + model.quadratic_damping * v * np.abs(v)
    if model.net_buoyancy_n != 0.0:
        out.T[2] += model.net_buoyancy_n  # heave feed-forward of W - B (positive down)
    if model.coriolis:
        # -(C_RB + C_A)(nu) nu of the 6-DOF plant with p = q = 0 (Fossen 2011, 6.43 and 7.12):
        #   X: +E_v v r    Y: -E_u u r    N: -(E_v - E_u) u v  (the Munk moment)
        # The paper's decoupled model drops them. The Munk moment is what turned the
        # Wu 2018 vehicles 90-160 degrees off heading on a 0.5 m/s north run: with
        # -Y_vdot - (-X_udot) = 7.2 kg it is ~1.8 N m/rad of heading, against a yaw
        # inertia of 0.28 kg m^2 and a law whose moments are sized by that inertia.
        cols, vel = out.T, v.T
        eu, ev = model.inertia[0], model.inertia[1]
        u, sway, r = vel[0], vel[1], vel[3]
        cols[0] += ev * sway * r
        cols[1] -= eu * u * r
        cols[3] -= (ev - eu) * u * sway
    return out


def alpha(model: NominalModel, velocity: np.ndarray) -> np.ndarray:
    """alpha = E^-1 F_vis (eq 12): the model's own acceleration, m/s^2 and rad/s^2, (..., 4)."""
    return f_vis(model, velocity) / model.inertia
