"""The generated one-vehicle RK4 step (sim.rigid_body_rhs.fused_rk4) is the RK4 of
RigidBodyRhs bit for bit: every vehicle file, still water and current, at and below the
surface, tilted, spinning."""

from __future__ import annotations

import numpy as np
import pytest

from sim.integrate import rk4_step_floats
from sim.rigid_body import RigidBody
from sim.rigid_body_rhs import RigidBodyRhs, fused_rk4
from station.config.vehicle import load_vehicle


@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "bluerov2", "bluerov2_heavy_wu2018"])
@pytest.mark.parametrize("still", [True, False])
def test_the_fused_step_is_the_rk4_of_the_rhs_bit_for_bit(vehicle: str, still: bool) -> None:
    rhs = RigidBodyRhs(RigidBody.from_params(load_vehicle(vehicle).to_params()))
    step = fused_rk4(rhs, still)
    rng = np.random.default_rng(7)
    scale = np.array([3, 3, 1, 0.4, 0.4, 3, 1, 1, 1, 0.6, 0.6, 1.2])
    for k in range(500):
        y = (rng.normal(size=12) * scale).tolist()
        if k % 3 == 0:
            y[2] = float(rng.uniform(-0.3, 0.3))  # through the free surface
        tau = (rng.normal(size=6) * 30).tolist()
        current = None if still else (rng.normal(size=3) * 0.3).tolist()
        dt = float(rng.choice([0.005, 0.01, 0.02]))
        want = rk4_step_floats(lambda _t, s: rhs(s, tau, current), 0.0, y, dt)
        assert step(y, tau, current, dt) == want


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_non_finite_state_goes_through_the_fused_step_as_through_the_rhs(bad: float) -> None:
    """A NaN or infinite depth (a diverged run) is not clipped into a finite buoyancy: the fused
    step returns what RK4 of the RHS returns (NaN where it has NaN)."""
    rhs = RigidBodyRhs(RigidBody.from_params(load_vehicle("bluerov2_heavy").to_params()))
    y = [0.1, 0.0, bad, 0.0, 0.0, 0.3, 0.2, 0.0, 0.1, 0.0, 0.0, 0.1]
    tau = [5.0, 0.0, 3.0, 0.0, 0.0, 1.0]
    want = rk4_step_floats(lambda _t, s: rhs(s, tau, None), 0.0, y, 0.01)
    got = fused_rk4(rhs, True)(y, tau, None, 0.01)
    assert np.array_equal(np.array(got), np.array(want), equal_nan=True)


def test_a_traceback_through_the_fused_step_shows_its_source() -> None:
    import traceback

    rhs = RigidBodyRhs(RigidBody.from_params(load_vehicle("bluerov2_heavy").to_params()))
    with pytest.raises(ValueError) as err:
        fused_rk4(rhs, True)([0.0] * 11, [0.0] * 6, None, 0.01)  # 11 states: cannot unpack
    text = "".join(traceback.format_exception(err.value))
    assert "<fused_rk4 still" in text and "= y" in text  # the generated line, not a blank


def test_the_kept_source_goes_with_its_function() -> None:
    import gc
    import linecache

    rhs = RigidBodyRhs(RigidBody.from_params(load_vehicle("bluerov2_heavy").to_params()))
    steps = [fused_rk4(rhs, still) for still in (True, False)]
    names = [step.__code__.co_filename for step in steps]
    assert all(name in linecache.cache for name in names)
    del steps
    gc.collect()
    assert not any(name in linecache.cache for name in names)  # no growth over many vehicles


def test_the_batch_rhs_has_no_fused_step() -> None:
    params = load_vehicle("bluerov2_heavy").to_params()
    with pytest.raises(ValueError, match="one-vehicle"):
        fused_rk4(RigidBodyRhs(RigidBody.from_params([params, params])), True)


@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "bluerov2"])
@pytest.mark.parametrize("still", [True, False])
def test_the_stacked_batch_rhs_and_rk4_are_the_component_form_bit_for_bit(vehicle: str, still: bool) -> None:
    """RigidBodyRhs.stacked (one call per stacked block) equals the component form on (N,)
    rows, and rk4_step_stacked (stages in place) equals rk4_step, bit for bit (diagonal M^-1
    on the Heavy, r_g != 0 and a full one on the BlueROV2)."""
    from sim.batch import perturbed
    from sim.integrate import rk4_step, rk4_step_stacked

    params = load_vehicle(vehicle).to_params()
    rng = np.random.default_rng(9)
    plist = [perturbed(params, rng, 0.3) for _ in range(37)]
    rhs = RigidBodyRhs(RigidBody.from_params(plist))
    scale = np.array([3, 3, 1, 0.4, 0.4, 3, 1, 1, 1, 0.6, 0.6, 1.2])[:, None]
    for _ in range(20):
        y = rng.normal(size=(12, 37)) * scale
        y[2, ::3] = rng.uniform(-0.3, 0.3, size=y[2, ::3].shape)
        tau = rng.normal(size=(6, 37)) * 30
        current = None if still else rng.normal(size=(3, 37)) * 0.3
        want, got = np.array(rhs(y, tau, current)), rhs.stacked(y, tau, current)
        assert np.array_equal(want, got) and np.array_equal(np.signbit(want), np.signbit(got))
        stepped = rk4_step(lambda _t, s: np.array(rhs(s, tau, current)), 0.0, y, 0.01)
        assert np.array_equal(stepped, rk4_step_stacked(rhs.stacked, y, tau, current, 0.01))
