"""Whole-plant behaviour against closed-form solutions: free decay, terminal velocity under
net buoyancy, floating at the surface, steady thrust, yaw decay across the wrap."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim.decoupled import DecoupledRhs, axis_inertia, derivative
from sim.rigid_body import RigidBody
from sim.vehicle import SimVehicle
from vehicle.params import VehicleParams


def decay(u0: float, t: np.ndarray, lin: float, quad: float, inertia: float) -> np.ndarray:
    """Solution of E du/dt = X_u u + X_u|u| u|u| (Fossen signs, u0 > 0):
    u = a u0 e^{-a t} / (a + b u0 (1 - e^{-a t})), a = -X_u / E, b = -X_u|u| / E."""
    a, b = -lin / inertia, -quad / inertia
    if a == 0.0:
        return u0 / (1.0 + b * u0 * t)
    e = np.exp(-a * t)
    return a * u0 * e / (a + b * u0 * (1.0 - e))


def run(vehicle: SimVehicle, t_end: float, dt: float = 0.02) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    times, etas, nus = [], [], []
    for _ in range(round(t_end / dt)):
        vehicle.step(dt)
        times.append(vehicle.time_s)
        etas.append(vehicle.eta)
        nus.append(vehicle.nu)
    return np.array(times), np.array(etas), np.array(nus)


@pytest.mark.parametrize("u0", [0.6, -0.6])
def test_surge_free_decay_4dof_matches_analytic(heavy_neutral: VehicleParams, u0: float) -> None:
    """Both directions decay: X_u|u| u|u|, not the paper's X_uu u^2 (which would push a
    reversing vehicle faster)."""
    p = heavy_neutral
    v = SimVehicle(p, model="4dof", initial_eta=[0, 0, 2.0, 0, 0, 0], initial_nu=[u0, 0, 0, 0, 0, 0])
    t, _, nu = run(v, 5.0)
    e = p.mass_kg - p.added_mass[0]
    expected = math.copysign(1.0, u0) * decay(abs(u0), t, p.linear_damping[0], p.quadratic_damping[0], e)
    np.testing.assert_allclose(nu[:, 0], expected, rtol=1e-6, atol=1e-9)
    assert abs(nu[-1, 0]) < 0.1 * abs(u0)


@pytest.mark.parametrize("name", ["heavy_neutral", "wu_neutral"])
def test_surge_free_decay_6dof_close_to_analytic(request: pytest.FixtureRequest, name: str) -> None:
    p = request.getfixturevalue(name)
    v = SimVehicle(p, model="6dof", initial_eta=[0, 0, 2.0, 0, 0, 0], initial_nu=[0.6, 0, 0, 0, 0, 0])
    t, eta, nu = run(v, 5.0)
    e = p.mass_kg - p.added_mass[0]
    expected = decay(0.6, t, p.linear_damping[0], p.quadratic_damping[0], e)
    # Wu's CG below CO couples surge into pitch through M_RB (a few degrees of pitch);
    # set B has no such coupling and matches to rounding
    np.testing.assert_allclose(nu[:, 0], expected, rtol=0.02, atol=1e-4)
    assert np.abs(eta[:, 4]).max() < 0.1


def terminal_velocity(p: VehicleParams) -> float:
    """w solving Z_w w + Z_w|w| w|w| + (W - B) = 0: the damping force balances the net weight.
    Positive buoyancy (B > W) gives w < 0: rising (NED, z down)."""
    zw, zww, net = p.linear_damping[2], p.quadratic_damping[2], p.weight_n - p.buoyancy_n
    # |Z_ww| w^2 + |Z_w| |w| = |net|, direction of net
    speed = (-abs(zw) + math.sqrt(zw * zw + 4.0 * abs(zww) * abs(net))) / (2.0 * abs(zww))
    return math.copysign(speed, net)


@pytest.mark.parametrize("model", ["4dof", "6dof"])
def test_positively_buoyant_vehicle_rises_at_terminal_velocity(wu: VehicleParams, model: str) -> None:
    w_t = terminal_velocity(wu)
    assert w_t < 0  # +2 N buoyant: up
    assert wu.linear_damping[2] * w_t + wu.quadratic_damping[2] * w_t * abs(w_t) == pytest.approx(
        wu.buoyancy_n - wu.weight_n
    )
    v = SimVehicle(wu, model=model, physics_dt_s=0.01, initial_eta=[0, 0, 4.0, 0, 0, 0])
    _, eta, nu = run(v, 14.0, dt=0.05)
    assert eta[-1, 2] > wu.hull_height_m  # still fully submerged
    assert nu[-1, 2] == pytest.approx(w_t, rel=1e-3)
    assert eta[-1, 2] < 4.0 - 2.0  # it went up
    assert np.abs(nu[-1, [0, 1, 3, 4, 5]]).max() < 1e-9


def test_heavy_vehicle_sinks(heavy: VehicleParams) -> None:
    assert heavy.weight_n > heavy.buoyancy_n
    v = SimVehicle(heavy, model="4dof", initial_eta=[0, 0, 1.0, 0, 0, 0])
    _, _, nu = run(v, 10.0)
    assert nu[-1, 2] == pytest.approx(terminal_velocity(heavy), rel=1e-3)
    assert nu[-1, 2] > 0


@pytest.mark.parametrize("model", ["4dof", "6dof"])
def test_positively_buoyant_vehicle_floats_at_the_surface(wu: VehicleParams, model: str) -> None:
    """Buoyancy scales with the submerged fraction 0.5 + down / h: equilibrium where B s = W."""
    v = SimVehicle(wu, model=model, physics_dt_s=0.01, initial_eta=[0, 0, 0.3, 0, 0, 0])
    _, eta, nu = run(v, 40.0, dt=0.05)
    floating = (wu.weight_n / wu.buoyancy_n - 0.5) * wu.hull_height_m
    assert eta[-1, 2] == pytest.approx(floating, abs=1e-3)
    assert abs(nu[-1, 2]) < 5e-3  # a millimetre bob: the surface stiffness B / h is lightly damped


def test_steady_surge_under_constant_thrust_4dof(heavy_neutral: VehicleParams) -> None:
    """Horizontals at +c, +c, -c, -c give pure surge: X = 0.707 (2 f(c) - 2 f(-c)), and the
    speed settles where X_u u + X_u|u| u|u| + X = 0."""
    p = heavy_neutral
    c = 0.5
    v = SimVehicle(p, model="4dof", initial_eta=[0, 0, 2.0, 0, 0, 0])
    v.set_commands([c, c, -c, -c, 0, 0, 0, 0])
    _, eta, nu = run(v, 20.0)
    f_fwd, f_rev = np.interp([c, -c], p.thrust_curve.command, p.thrust_curve.thrust_n)
    x_force = math.sqrt(0.5) * (2 * f_fwd - 2 * f_rev)
    lin, quad = p.linear_damping[0], p.quadratic_damping[0]
    u_ss = (lin + math.sqrt(lin * lin - 4 * quad * x_force)) / (-2 * quad)
    assert nu[-1, 0] == pytest.approx(u_ss, rel=1e-4)
    assert abs(nu[-1, 1]) < 1e-6 and abs(nu[-1, 5]) < 1e-6
    assert abs(eta[-1, 1]) < 1e-6  # straight north at heading 0


def test_yaw_decay_across_the_wrap_matches_analytic(heavy_neutral: VehicleParams) -> None:
    """Set B has N_r = 0: r = r0 / (1 + b r0 t), psi = psi0 + ln(1 + b r0 t) / b, b = -N_r|r| / E."""
    p = heavy_neutral
    psi0, r0 = 3.0, 1.0
    v = SimVehicle(p, model="4dof", initial_eta=[0, 0, 2.0, 0, 0, psi0], initial_nu=[0, 0, 0, 0, 0, r0])
    t, eta, nu = run(v, 4.0)
    b = -p.quadratic_damping[5] / (p.inertia_kg_m2[2] - p.added_mass[5])
    np.testing.assert_allclose(nu[:, 5], r0 / (1 + b * r0 * t), rtol=1e-6)
    unwrapped = psi0 + np.log1p(b * r0 * t) / b
    assert unwrapped[-1] > math.pi  # the heading crossed +pi
    heading = eta[:, 5]
    assert np.all(heading > -math.pi) and np.all(heading <= math.pi)
    np.testing.assert_allclose(np.angle(np.exp(1j * (heading - unwrapped))), 0.0, atol=1e-6)
    assert heading[-1] < 0  # wrapped to the negative side


def test_decoupled_unrolled_equals_array_form(wu: VehicleParams) -> None:
    rng = np.random.default_rng(1)
    body = RigidBody.from_params(wu)
    rhs = DecoupledRhs(body)
    for _ in range(10):
        eta = np.array([*rng.normal(size=3), 0.0, 0.0, rng.uniform(-3, 3)])
        eta[2] = rng.uniform(-0.2, 1.0)
        nu = np.array([*rng.normal(size=3) * 0.5, 0.0, 0.0, rng.normal()])
        tau = rng.normal(size=6) * 10
        current = rng.normal(size=3) * 0.2
        for cur in (None, current):
            eta_dot, nu_dot = derivative(body, eta, nu, tau, cur)
            got = rhs(eta.tolist() + nu.tolist(), tau.tolist(), None if cur is None else cur.tolist())
            np.testing.assert_allclose(got, np.concatenate((eta_dot, nu_dot)), rtol=1e-12, atol=1e-12)


def test_decoupled_ignores_roll_pitch_wrench_and_uses_axis_inertia(wu: VehicleParams) -> None:
    body = RigidBody.from_params(dataclasses.replace(wu, hull_height_m=0.0, buoyancy_n=wu.weight_n))
    np.testing.assert_allclose(axis_inertia(body), [11.5 + 5.5, 11.5 + 12.7, 11.5 + 14.57, 0.16 + 0.12])
    tau = np.array([10.0, -5.0, 2.0, 7.0, -7.0, 1.0])
    _, nu_dot = derivative(body, np.zeros(6), np.zeros(6), tau)
    np.testing.assert_allclose(nu_dot, [10 / 17.0, -5 / 24.2, 2 / 26.07, 0, 0, 1 / 0.28])
