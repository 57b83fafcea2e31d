"""Nominal model (paper eqs 1-5, 12) against hand-computed values, von Benzon BlueROV2 Heavy."""

from __future__ import annotations

import numpy as np
import pytest

from station.control.model import NominalModel, alpha, f_vis, nominal_model
from vehicle.params import ThrustCurve, VehicleParams


def heavy_params() -> VehicleParams:
    # von Benzon 2022 Table A1 (vehicle-data.md section 1, set B), Fossen signs
    return VehicleParams(
        name="heavy-test",
        mass_kg=13.5,
        inertia_kg_m2=(0.26, 0.23, 0.37),
        r_g_m=(0.0, 0.0, 0.0),
        r_b_m=(0.0, 0.0, -0.01),
        weight_n=132.6,
        buoyancy_n=131.6,
        added_mass=(-6.36, -7.12, -18.68, -0.189, -0.135, -0.222),
        linear_damping=(-13.7, 0.0, -33.0, 0.0, -0.8, 0.0),
        quadratic_damping=(-141.0, -217.0, -190.0, -1.19, -0.47, -1.5),
        thrusters=(),
        thrust_curve=ThrustCurve((-1.0, 1.0), (-40.0, 40.0)),
        allocation_matrix=((),) * 6,
    )


def test_inertia_is_rigid_body_plus_added_mass() -> None:
    model = nominal_model(heavy_params())
    assert model.inertia == pytest.approx([19.86, 20.62, 32.18, 0.592])


def test_f_vis_hand_values_with_net_weight_feed_forward() -> None:
    model = nominal_model(heavy_params(), coriolis=False)
    force = f_vis(model, np.array([0.5, -0.2, 0.3, -1.0]))
    # surge -13.7*0.5 - 141*0.25; sway -217*(-0.2*0.2); heave -33*0.3 - 190*0.09 + (132.6 - 131.6)
    assert force == pytest.approx([-42.1, 8.68, -26.0, 1.5])


def test_coriolis_and_munk_terms_match_the_plant() -> None:
    """The horizontal terms of -(C_RB + C_A) nu with p = q = 0, against the 6-DOF plant's own
    right-hand side (sim.rigid_body_rhs) for the same vehicle."""
    with_c = nominal_model(heavy_params())
    without = nominal_model(heavy_params(), coriolis=False)
    nu = np.array([0.5, -0.2, 0.3, -1.0])
    extra = f_vis(with_c, nu) - f_vis(without, nu)
    eu, ev = with_c.inertia[0], with_c.inertia[1]
    assert extra == pytest.approx([ev * -0.2 * -1.0, -eu * 0.5 * -1.0, 0.0, -(ev - eu) * 0.5 * -0.2])
    from sim.rigid_body import RigidBody
    from sim.rigid_body_rhs import RigidBodyRhs

    params = heavy_params()
    rhs = RigidBodyRhs(RigidBody.from_params([params]))
    y = np.zeros((12, 1))
    y[2] = 5.0  # deep: fully submerged
    y[6:, 0] = [0.5, -0.2, 0.3, 0.0, 0.0, -1.0]
    zero = np.zeros((12, 1))
    zero[2] = 5.0
    d_nu = np.array(rhs(y, np.zeros((6, 1)), None))[6:, 0] - np.array(rhs(zero, np.zeros((6, 1)), None))[6:, 0]
    # the plant's acceleration from drag plus coupling, on surge, sway and yaw (heave carries the
    # restoring force, which the model feeds forward as a constant)
    model_acc = (f_vis(with_c, nu) - [0, 0, with_c.net_buoyancy_n, 0]) / with_c.inertia
    assert d_nu[[0, 1, 5]] == pytest.approx(model_acc[[0, 1, 3]], rel=1e-6, abs=1e-9)


def test_surge_drag_opposes_motion_both_ways() -> None:
    """The paper's X_uu u^2 would push backwards whichever way the vehicle moves."""
    model = nominal_model(heavy_params(), net_buoyancy_feedforward=False)
    forward = f_vis(model, np.array([0.5, 0.0, 0.0, 0.0]))
    backward = f_vis(model, np.array([-0.5, 0.0, 0.0, 0.0]))
    assert forward[0] == pytest.approx(-42.1)
    assert backward[0] == pytest.approx(42.1)


def test_without_feed_forward_heave_is_pure_drag() -> None:
    model = nominal_model(heavy_params(), net_buoyancy_feedforward=False)
    assert model.net_buoyancy_n == 0.0
    assert f_vis(model, np.array([0.0, 0.0, 0.3, 0.0]))[2] == pytest.approx(-27.0)


def test_alpha_is_force_over_inertia() -> None:
    model = nominal_model(heavy_params(), coriolis=False)
    acc = alpha(model, np.array([0.5, -0.2, 0.3, -1.0]))
    assert acc == pytest.approx([-42.1 / 19.86, 8.68 / 20.62, -26.0 / 32.18, 1.5 / 0.592])


def test_vectorised_over_a_batch() -> None:
    model = nominal_model(heavy_params())
    rng = np.random.default_rng(1)
    velocity = rng.normal(size=(3, 5, 4))
    batch = alpha(model, velocity)
    assert batch.shape == (3, 5, 4)
    assert batch[2, 4] == pytest.approx(alpha(model, velocity[2, 4]))


def test_input_velocity_is_left_untouched() -> None:
    model = nominal_model(heavy_params())
    velocity = np.array([0.1, 0.2, 0.3, 0.4])
    f_vis(model, velocity)
    assert velocity.tolist() == [0.1, 0.2, 0.3, 0.4]


def test_bad_model_values_are_refused() -> None:
    with pytest.raises(ValueError, match="inertia"):
        NominalModel(inertia=[1.0, 1.0, 0.0, 1.0], linear_damping=[0.0] * 4, quadratic_damping=[0.0] * 4)
    with pytest.raises(ValueError, match="linear_damping"):
        NominalModel(inertia=[1.0] * 4, linear_damping=[0.0] * 3, quadratic_damping=[0.0] * 4)
