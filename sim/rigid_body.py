"""Six-DOF rigid-body kinematics and kinetics in Fossen's notation, vectorised over a batch.

Frames: eta = [north, east, down, roll, pitch, yaw] (m, rad) in NED; nu = [u, v, w, p, q, r]
(m/s, rad/s) in the body FRD frame, velocity over ground. Every function accepts arrays
with any leading batch shape: ``(6,)`` for one vehicle, ``(N, 6)`` for N vehicles.
References are to Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control* (2011).

Equations of motion with an irrotational water current, constant in NED (Fossen 10.2):

    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

with nu_r = nu - nu_c, nu_c = [R(eta)^T v_c; 0, 0, 0]. Because C_RB is used in its
parametrisation independent of linear velocity (Fossen 3.63), M_RB nu_dot + C_RB(nu) nu =
M_RB nu_r_dot + C_RB(nu_r) nu_r, so

    nu_r_dot = M^-1 (tau - C(nu_r) nu_r - D(nu_r) nu_r - g(eta)),   M = M_RB + M_A
    nu_dot   = nu_r_dot + nu_c_dot,   nu_c_dot = [-omega x (R^T v_c); 0, 0, 0]

which is what :func:`derivative` integrates. A slowly varying current is treated as
constant over one integration step (its own time derivative is neglected).
Euler angles are singular at pitch = +-90 deg, which an ROV never reaches.

Free surface: the buoyancy B in g(eta) is scaled by the submerged fraction
clip(0.5 + down / hull_height, 0, 1) (:func:`submerged_buoyancy`), a simple model that lets
a positively buoyant vehicle float at the surface instead of rising into the air.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from vehicle.params import VehicleParams


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (length 3); cheaper than np.cross for small batches."""
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1), axis=-1)


def skew(a: np.ndarray) -> np.ndarray:
    """S(a), the (..., 3, 3) matrix with S(a) b = a x b (Fossen 2.10)."""
    a = np.asarray(a, dtype=float)
    z = np.zeros_like(a[..., 0])
    return np.stack(
        (
            np.stack((z, -a[..., 2], a[..., 1]), axis=-1),
            np.stack((a[..., 2], z, -a[..., 0]), axis=-1),
            np.stack((-a[..., 1], a[..., 0], z), axis=-1),
        ),
        axis=-2,
    )


def rotation_body_to_ned(phi: np.ndarray, theta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """R(Theta) = Rz(psi) Ry(theta) Rx(phi), body FRD -> NED (Fossen 2.18); (..., 3, 3)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    return np.stack(
        (
            np.stack(
                (cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth), axis=-1
            ),
            np.stack(
                (spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi), axis=-1
            ),
            np.stack((-sth, cth * sphi, cth * cphi), axis=-1),
        ),
        axis=-2,
    )


def euler_rate_matrix(phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """T(Theta): Euler-angle rates from body rates, Theta_dot = T omega (Fossen 2.29)."""
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, tth = np.cos(theta), np.tan(theta)
    one, zero = np.ones_like(cphi), np.zeros_like(cphi)
    return np.stack(
        (
            np.stack((one, sphi * tth, cphi * tth), axis=-1),
            np.stack((zero, cphi, -sphi), axis=-1),
            np.stack((zero, sphi / cth, cphi / cth), axis=-1),
        ),
        axis=-2,
    )


def kinematics(eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """eta_dot = J(eta) nu (Fossen 2.40): NED position rates and Euler-angle rates."""
    phi, theta, psi = eta[..., 3], eta[..., 4], eta[..., 5]
    pos = np.einsum("...ij,...j->...i", rotation_body_to_ned(phi, theta, psi), nu[..., :3])
    ang = np.einsum("...ij,...j->...i", euler_rate_matrix(phi, theta), nu[..., 3:])
    return np.concatenate((pos, ang), axis=-1)


def current_body(eta: np.ndarray, current_ned: np.ndarray) -> np.ndarray:
    """v_c in the body frame, R(eta)^T v_c^n (m/s), shape (..., 3)."""
    rot = rotation_body_to_ned(eta[..., 3], eta[..., 4], eta[..., 5])
    return np.einsum("...ji,...j->...i", rot, current_ned)


def mass_rigid_body(mass: np.ndarray, inertia: np.ndarray, r_g: np.ndarray) -> np.ndarray:
    """M_RB = [[m I, -m S(r_g)], [m S(r_g), I_o]] (Fossen 3.44); inertia (..., 3) is the
    diagonal of I_o about the body origin (kg m^2), r_g the centre of gravity (m, FRD)."""
    mass = np.asarray(mass, dtype=float)
    m = mass[..., None, None]
    ms = m * skew(np.asarray(r_g, dtype=float))
    eye = np.broadcast_to(np.eye(3), ms.shape)
    top = np.concatenate((m * eye, -ms), axis=-1)
    bottom = np.concatenate((ms, _diag(np.asarray(inertia, dtype=float))), axis=-1)
    return np.concatenate((top, bottom), axis=-2)


def mass_added(added_mass: np.ndarray) -> np.ndarray:
    """M_A = -diag(X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot) (Fossen 6.48)."""
    return _diag(-np.asarray(added_mass, dtype=float))


def coriolis_rigid_body(mass: np.ndarray, inertia: np.ndarray, r_g: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C_RB(nu), independent of linear velocity (Fossen 3.63):
    [[m S(w), -m S(w) S(r_g)], [m S(r_g) S(w), -S(I_o w)]], w = angular velocity."""
    m = np.asarray(mass, dtype=float)[..., None, None]
    omega = nu[..., 3:]
    s_w = skew(omega)
    s_g = np.broadcast_to(skew(np.asarray(r_g, dtype=float)), s_w.shape)
    i_w = np.asarray(inertia, dtype=float) * omega
    top = np.concatenate((m * s_w, -m * s_w @ s_g), axis=-1)
    bottom = np.concatenate((m * s_g @ s_w, -skew(i_w)), axis=-1)
    return np.concatenate((top, bottom), axis=-2)


def coriolis_added_mass(added_mass: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """C_A(nu_r) for a diagonal M_A (Fossen 6.43):
    [[0, -S(A11 nu1)], [-S(A11 nu1), -S(A22 nu2)]]."""
    a = -np.asarray(added_mass, dtype=float)
    s1 = skew(a[..., :3] * nu_r[..., :3])
    s2 = skew(a[..., 3:] * nu_r[..., 3:])
    top = np.concatenate((np.zeros_like(s1), -s1), axis=-1)
    bottom = np.concatenate((-s1, -s2), axis=-1)
    return np.concatenate((top, bottom), axis=-2)


def damping_matrix(linear: np.ndarray, quadratic: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """D(nu_r) = -diag(linear) - diag(quadratic) |nu_r| (Fossen 7.19, signs as in the params)."""
    return _diag(-np.asarray(linear, dtype=float) - np.asarray(quadratic, dtype=float) * np.abs(nu_r))


def coriolis_rigid_body_force(
    mass: np.ndarray, inertia: np.ndarray, r_g: np.ndarray, nu: np.ndarray
) -> np.ndarray:
    """C_RB(nu) nu without building the matrix:
    [m (w x v + w x (w x r_g)); m r_g x (w x v) + w x (I_o w)]."""
    m = np.asarray(mass, dtype=float)[..., None]
    r_g = np.asarray(r_g, dtype=float)
    v, omega = nu[..., :3], nu[..., 3:]
    w_v = cross(omega, v)
    force = m * (w_v + cross(omega, cross(omega, r_g)))
    moment = m * cross(r_g, w_v) + cross(omega, np.asarray(inertia, dtype=float) * omega)
    return np.concatenate((force, moment), axis=-1)


def coriolis_added_mass_force(added_mass: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """C_A(nu_r) nu_r without building the matrix: [w x A1 v; v x A1 v + w x A2 w]."""
    a = -np.asarray(added_mass, dtype=float)
    v, omega = nu_r[..., :3], nu_r[..., 3:]
    av, aw = a[..., :3] * v, a[..., 3:] * omega
    return np.concatenate((cross(omega, av), cross(v, av) + cross(omega, aw)), axis=-1)


def damping_force(linear: np.ndarray, quadratic: np.ndarray, nu_r: np.ndarray) -> np.ndarray:
    """D(nu_r) nu_r = -(linear + quadratic |nu_r|) nu_r, elementwise (N, N m)."""
    return -(linear + quadratic * np.abs(nu_r)) * nu_r


def restoring(
    eta: np.ndarray, weight: np.ndarray, buoyancy: np.ndarray, r_g: np.ndarray, r_b: np.ndarray
) -> np.ndarray:
    """g(eta), gravity and buoyancy in the body frame (Fossen 4.6). W, B in N; r_g, r_b in m.

    Sign: with W > B, g_z = -(W - B) < 0, so -g pushes the vehicle down (+z).
    """
    phi, theta = eta[..., 3], eta[..., 4]
    cphi, sphi, cth, sth = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    w = np.asarray(weight, dtype=float)
    b = np.asarray(buoyancy, dtype=float)
    r_g = np.asarray(r_g, dtype=float)
    r_b = np.asarray(r_b, dtype=float)
    net = w - b
    mx = r_g[..., 0] * w - r_b[..., 0] * b
    my = r_g[..., 1] * w - r_b[..., 1] * b
    mz = r_g[..., 2] * w - r_b[..., 2] * b
    return np.stack(
        (
            net * sth,
            -net * cth * sphi,
            -net * cth * cphi,
            -my * cth * cphi + mz * cth * sphi,
            mz * sth + mx * cth * cphi,
            -mx * cth * sphi - my * sth,
        ),
        axis=-1,
    )


def submerged_buoyancy(down: np.ndarray, buoyancy: np.ndarray, hull_height: np.ndarray) -> np.ndarray:
    """Buoyancy (N) at depth ``down`` (m of the body origin, positive down): full buoyancy
    times clip(0.5 + down / hull_height, 0, 1); full everywhere when hull_height is 0."""
    h = np.asarray(hull_height, dtype=float)
    safe = np.where(h > 0.0, h, 1.0)
    fraction = np.where(h > 0.0, np.clip(0.5 + np.asarray(down) / safe, 0.0, 1.0), 1.0)
    return np.asarray(buoyancy, dtype=float) * fraction


@dataclass(frozen=True, slots=True)
class RigidBody:
    """Constant parameters of one or N vehicles as arrays, with M^-1 computed once.

    Shapes: mass, weight, buoyancy, hull_height (...,); inertia, r_g, r_b (..., 3); added, linear,
    quadratic (..., 6); mass_inverse (..., 6, 6).
    """

    mass: np.ndarray
    inertia: np.ndarray
    r_g: np.ndarray
    r_b: np.ndarray
    weight: np.ndarray
    buoyancy: np.ndarray
    added: np.ndarray
    linear: np.ndarray
    quadratic: np.ndarray
    mass_inverse: np.ndarray
    hull_height: np.ndarray

    @staticmethod
    def from_params(params: VehicleParams | Sequence[VehicleParams]) -> RigidBody:
        """One vehicle (arrays without batch axis) or a sequence (leading axis N)."""
        plist = [params] if isinstance(params, VehicleParams) else list(params)
        many = not isinstance(params, VehicleParams)

        def col(getter: Callable[[VehicleParams], object]) -> np.ndarray:
            arr = np.asarray([getter(p) for p in plist], dtype=float)
            return arr if many else arr[0]

        mass = col(lambda p: p.mass_kg)
        inertia = col(lambda p: p.inertia_kg_m2)
        r_g = col(lambda p: p.r_g_m)
        added = col(lambda p: p.added_mass)
        total = mass_rigid_body(mass, inertia, r_g) + mass_added(added)
        return RigidBody(
            mass=mass,
            inertia=inertia,
            r_g=r_g,
            r_b=col(lambda p: p.r_b_m),
            weight=col(lambda p: p.weight_n),
            buoyancy=col(lambda p: p.buoyancy_n),
            added=added,
            linear=col(lambda p: p.linear_damping),
            quadratic=col(lambda p: p.quadratic_damping),
            mass_inverse=np.linalg.inv(total),
            hull_height=col(lambda p: p.hull_height_m),
        )

    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A, (..., 6, 6)."""
        return mass_rigid_body(self.mass, self.inertia, self.r_g) + mass_added(self.added)


def derivative(
    body: RigidBody, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray, current_ned: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(eta_dot, nu_dot) of the 6-DOF model with current (module docstring).

    tau: body wrench [X, Y, Z, K, M, N] (N, N m), shape (..., 6); current_ned: water
    velocity in NED (m/s), (..., 3), or None for still water.
    """
    eta_dot = kinematics(eta, nu)
    if current_ned is None:
        nu_r = nu
        nu_c_dot = None
    else:
        vc_b = current_body(eta, current_ned)
        nu_r = np.concatenate((nu[..., :3] - vc_b, nu[..., 3:]), axis=-1)
        nu_c_dot = -cross(nu[..., 3:], vc_b)
    forces = (
        tau
        - coriolis_rigid_body_force(body.mass, body.inertia, body.r_g, nu_r)
        - coriolis_added_mass_force(body.added, nu_r)
        - damping_force(body.linear, body.quadratic, nu_r)
        - restoring(
            eta,
            body.weight,
            submerged_buoyancy(eta[..., 2], body.buoyancy, body.hull_height),
            body.r_g,
            body.r_b,
        )
    )
    nu_dot = np.einsum("...ij,...j->...i", body.mass_inverse, forces)
    if nu_c_dot is not None:
        nu_dot = np.concatenate((nu_dot[..., :3] + nu_c_dot, nu_dot[..., 3:]), axis=-1)
    return eta_dot, nu_dot


def _diag(values: np.ndarray) -> np.ndarray:
    """(..., k) -> (..., k, k) diagonal matrices."""
    k = values.shape[-1]
    return values[..., None] * np.eye(k)
