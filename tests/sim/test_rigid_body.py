"""Fossen's matrices and their properties, and the unrolled right-hand side against the
matrix form of the equations of motion."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim.batch import perturbed
from sim.rigid_body import (
    RigidBody,
    coriolis_added_mass,
    coriolis_added_mass_force,
    coriolis_rigid_body,
    coriolis_rigid_body_force,
    current_body,
    damping_force,
    damping_matrix,
    derivative,
    kinematics,
    mass_added,
    mass_rigid_body,
    restoring,
    rotation_body_to_ned,
    skew,
    submerged_buoyancy,
)
from sim.rigid_body_rhs import RigidBodyRhs
from vehicle.params import VehicleParams

RNG = np.random.default_rng(7)


def random_states(n: int) -> tuple[np.ndarray, np.ndarray]:
    eta = RNG.normal(size=(n, 6)) * [2.0, 2.0, 1.0, 0.4, 0.4, 2.0] + [0, 0, 1.0, 0, 0, 0]
    nu = RNG.normal(size=(n, 6)) * [0.5, 0.5, 0.3, 0.5, 0.5, 0.8]
    return eta, nu


def test_skew_is_the_cross_product() -> None:
    a, b = RNG.normal(size=(5, 3)), RNG.normal(size=(5, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", skew(a), b), np.cross(a, b), atol=1e-15)


def test_rotation_is_orthonormal_and_yaw_90_maps_forward_to_east() -> None:
    eta, _ = random_states(20)
    rot = rotation_body_to_ned(eta[:, 3], eta[:, 4], eta[:, 5])
    np.testing.assert_allclose(
        rot @ np.swapaxes(rot, -1, -2), np.broadcast_to(np.eye(3), rot.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(rot), 1.0)
    r90 = rotation_body_to_ned(0.0, 0.0, math.pi / 2)
    np.testing.assert_allclose(r90 @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)


def test_kinematics_surge_at_heading_90_moves_east() -> None:
    eta_dot = kinematics(np.array([0, 0, 0, 0, 0, math.pi / 2]), np.array([1.0, 0, 0, 0, 0, 0.3]))
    np.testing.assert_allclose(eta_dot, [0.0, 1.0, 0.0, 0.0, 0.0, 0.3], atol=1e-15)


def test_mass_matrix_is_symmetric_positive_definite(wu: VehicleParams) -> None:
    body = RigidBody.from_params(wu)
    m = body.mass_matrix()
    np.testing.assert_allclose(m, m.T)
    assert np.all(np.linalg.eigvalsh(m) > 0)
    # the CG 2 cm below CO couples surge with pitch: M_RB[0, 4] = m z_g (Fossen 3.44)
    assert mass_rigid_body(wu.mass_kg, wu.inertia_kg_m2, wu.r_g_m)[0, 4] == pytest.approx(11.5 * 0.02)
    np.testing.assert_allclose(np.diag(mass_added(wu.added_mass)), [5.5, 12.7, 14.57, 0.12, 0.12, 0.12])
    np.testing.assert_allclose(body.mass_inverse @ m, np.eye(6), atol=1e-12)


def test_coriolis_matrices_are_skew_symmetric_and_match_vector_forms(wu: VehicleParams) -> None:
    _, nu = random_states(10)
    c_rb = coriolis_rigid_body(wu.mass_kg, wu.inertia_kg_m2, wu.r_g_m, nu)
    c_a = coriolis_added_mass(wu.added_mass, nu)
    for c in (c_rb, c_a):
        np.testing.assert_allclose(c + np.swapaxes(c, -1, -2), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.einsum("ni,nij,nj->n", nu, c, nu), 0.0, atol=1e-12)  # no work
    np.testing.assert_allclose(
        coriolis_rigid_body_force(wu.mass_kg, wu.inertia_kg_m2, wu.r_g_m, nu),
        np.einsum("nij,nj->ni", c_rb, nu),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        coriolis_added_mass_force(wu.added_mass, nu), np.einsum("nij,nj->ni", c_a, nu), atol=1e-12
    )


def test_coriolis_added_mass_hand_value() -> None:
    """X row of C_A nu for diagonal added mass: -Z_wdot w q + Y_vdot v r (Fossen 6.43)."""
    added = np.array([-5.0, -10.0, -20.0, -1.0, -2.0, -3.0])
    nu = np.array([0.0, 0.5, 0.2, 0.0, 0.3, 0.4])
    assert coriolis_added_mass_force(added, nu)[0] == pytest.approx(20.0 * 0.2 * 0.3 - 10.0 * 0.5 * 0.4)


def test_damping_dissipates_and_matches_matrix(heavy: VehicleParams) -> None:
    _, nu = random_states(10)
    lin, quad = np.array(heavy.linear_damping), np.array(heavy.quadratic_damping)
    d = damping_matrix(lin, quad, nu)
    np.testing.assert_allclose(damping_force(lin, quad, nu), np.einsum("nij,nj->ni", d, nu))
    assert np.all(np.einsum("ni,ni->n", nu, damping_force(lin, quad, nu)) > 0)  # D nu opposes nu
    assert damping_force(lin, quad, np.array([0.5, 0, 0, 0, 0, 0]))[0] == pytest.approx(
        13.7 * 0.5 + 141.0 * 0.25
    )


def test_restoring_signs() -> None:
    """Heavier than buoyant: -g pushes down (+z). CB above CG: a roll is righted."""
    level = np.zeros(6)
    g = restoring(level, 120.0, 100.0, np.zeros(3), np.zeros(3))
    np.testing.assert_allclose(g, [0, 0, -20.0, 0, 0, 0])
    rolled = np.array([0, 0, 0, 0.3, 0, 0])
    g = restoring(rolled, 100.0, 100.0, np.array([0, 0, 0.02]), np.zeros(3))
    assert g[3] == pytest.approx(0.02 * 100.0 * math.sin(0.3))  # moment -g[3] < 0 rights the roll
    pitched = np.array([0, 0, 0, 0, 0.2, 0])
    g = restoring(pitched, 100.0, 100.0, np.array([0, 0, 0.02]), np.zeros(3))
    assert g[4] == pytest.approx(0.02 * 100.0 * math.sin(0.2))


def test_submerged_buoyancy_fraction() -> None:
    depths = np.array([-1.0, -0.125, 0.0, 0.0625, 0.125, 2.0])
    np.testing.assert_allclose(submerged_buoyancy(depths, 100.0, 0.25), [0, 0, 50, 75, 100, 100])
    np.testing.assert_allclose(submerged_buoyancy(depths, 100.0, 0.0), 100.0)


def test_current_identity_of_the_module_docstring(wu: VehicleParams) -> None:
    """M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D nu_r + g = tau, solved
    directly for nu_dot, equals the relative-velocity form that derivative() integrates."""
    body = RigidBody.from_params(wu)
    eta, nu = random_states(8)
    tau = RNG.normal(size=(8, 6)) * 10
    current = RNG.normal(size=(8, 3)) * 0.3
    _, nu_dot = derivative(body, eta, nu, tau, current)
    vc = current_body(eta, current)
    nu_r = np.concatenate((nu[:, :3] - vc, nu[:, 3:]), axis=-1)
    nu_c_dot = np.concatenate((-np.cross(nu[:, 3:], vc), np.zeros((8, 3))), axis=-1)
    m_a = mass_added(body.added)
    rhs = (
        tau
        - np.einsum("nij,nj->ni", coriolis_rigid_body(body.mass, body.inertia, body.r_g, nu), nu)
        - np.einsum("nij,nj->ni", coriolis_added_mass(body.added, nu_r), nu_r)
        - np.einsum("nij,nj->ni", damping_matrix(body.linear, body.quadratic, nu_r), nu_r)
        - restoring(
            eta,
            body.weight,
            submerged_buoyancy(eta[:, 2], body.buoyancy, body.hull_height),
            body.r_g,
            body.r_b,
        )
        + nu_c_dot @ m_a.T
    )
    np.testing.assert_allclose(
        nu_dot, np.linalg.solve(body.mass_matrix(), rhs[..., None])[..., 0], atol=1e-10
    )


@pytest.mark.parametrize("with_current", [False, True])
def test_unrolled_rhs_equals_matrix_form_for_one_vehicle(wu: VehicleParams, with_current: bool) -> None:
    params = dataclasses.replace(wu, r_g_m=(0.01, -0.005, 0.02), r_b_m=(0.0, 0.003, -0.01))
    body = RigidBody.from_params(params)
    rhs = RigidBodyRhs(body)
    eta, nu = random_states(12)
    eta[:3, 2] = [0.0, -0.05, 0.1]  # in the free-surface band
    for i in range(12):
        tau = RNG.normal(size=6) * 10
        current = RNG.normal(size=3) * 0.3 if with_current else None
        eta_dot, nu_dot = derivative(body, eta[i], nu[i], tau, current)
        got = rhs(
            eta[i].tolist() + nu[i].tolist(), tau.tolist(), None if current is None else current.tolist()
        )
        assert all(isinstance(x, float) for x in got)
        np.testing.assert_allclose(got, np.concatenate((eta_dot, nu_dot)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("with_current", [False, True])
def test_unrolled_rhs_equals_matrix_form_for_a_batch(wu: VehicleParams, with_current: bool) -> None:
    rng = np.random.default_rng(3)
    vehicles = [perturbed(dataclasses.replace(wu, r_g_m=(0.005, 0.0, 0.02)), rng, 0.3) for _ in range(16)]
    body = RigidBody.from_params(vehicles)
    eta, nu = random_states(16)
    tau = RNG.normal(size=(16, 6)) * 10
    current = RNG.normal(size=(16, 3)) * 0.3 if with_current else None
    eta_dot, nu_dot = derivative(body, eta, nu, tau, current)
    y = np.concatenate((eta, nu), axis=-1).T
    got = np.array(RigidBodyRhs(body)(y, tau.T, None if current is None else current.T))
    np.testing.assert_allclose(got.T, np.concatenate((eta_dot, nu_dot), axis=-1), rtol=1e-12, atol=1e-12)
