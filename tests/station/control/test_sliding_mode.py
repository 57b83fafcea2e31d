"""SMC and FSMC (eqs 19-21, 13) against hand-computed steps, plus the reaching-law identity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.control.model import NominalModel, alpha
from station.control.smc import (
    FixedGain,
    FuzzyGain,
    FuzzySlidingModeController,
    SlidingGains,
    SlidingModeController,
)
from station.control.switching import AxisSwitching
from station.control.types import AxisReference, AxisState

MODEL = NominalModel(
    inertia=np.array([2.0, 4.0, 5.0, 0.5]),
    linear_damping=np.array([-1.0, -2.0, -3.0, -0.5]),
    quadratic_damping=np.array([-10.0, -20.0, -30.0, -1.0]),
)


def gains(force_limit: list[float] | None = None, kind: str = "sat") -> SlidingGains:
    return SlidingGains(
        c=np.array([1.0, 2.0, 0.5, 1.0]),
        eps=np.array([0.1, 0.2, 0.0, 0.05]),
        switching=AxisSwitching.uniform(kind, 0.5),  # type: ignore[arg-type]
        force_limit=np.array(force_limit) if force_limit else np.full(4, np.inf),
    )


# heading 0 (body = earth axes), desired heading -0.1 rad: yaw error 0.1 rad
STATE = AxisState(np.array([1.0, -0.5, 2.2, 0.0]), np.array([0.2, 0.1, -0.1, 0.05]))
REF = AxisReference(np.array([0.0, 0.0, 2.0, -0.1]), np.zeros(4), np.array([0.1, 0.0, 0.0, 0.0]))


def test_smc_step_hand_values() -> None:
    out = SlidingModeController(MODEL, gains(), FixedGain(np.array([2.0, 1.0, 3.0, 1.0]))).update(STATE, REF, 0.02)
    assert out.e1 == pytest.approx([1.0, -0.5, 0.2, 0.1])
    assert out.e2 == pytest.approx([0.2, 0.1, -0.1, 0.05])
    assert out.s == pytest.approx([1.2, -0.9, 0.0, 0.15], abs=1e-12)
    assert out.k == pytest.approx([2.0, 1.0, 3.0, 1.0])
    # surge: -(-0.3 - 0.1) - 0.1*1 - 2*1.2 - 1*0.2; sway: 0.1 + 0.2 + 0.9 - 0.2
    # heave: -0.12 + 0.05;  yaw: 0.055 - 0.05*0.3 - 0.15 - 0.05
    assert out.u == pytest.approx([-2.3, 1.0, -0.07, -0.16], abs=1e-12)
    assert out.force == pytest.approx([-4.6, 4.0, -0.35, -0.08], abs=1e-12)


def test_sign_switching_uses_full_eps_inside_the_layer() -> None:
    out = SlidingModeController(MODEL, gains(kind="sign"), FixedGain(np.array([2.0, 1.0, 3.0, 1.0]))).update(
        STATE, REF, 0.02
    )
    # yaw: s = 0.15 inside the layer; sgn gives the full eps: 0.055 - 0.05 - 0.15 - 0.05
    assert out.u[3] == pytest.approx(-0.195)


def test_force_limit_clips_force_and_reports_clipped_u() -> None:
    out = SlidingModeController(
        MODEL, gains(force_limit=[3.0, 100.0, 100.0, 100.0]), FixedGain(np.array([2.0, 1.0, 3.0, 1.0]))
    ).update(STATE, REF, 0.02)
    assert out.force[0] == pytest.approx(-3.0)
    assert out.u[0] == pytest.approx(-1.5)
    assert out.force[1] == pytest.approx(4.0)


def fuzzy(k_min: list[float], k_max: list[float]) -> FuzzyGain:
    return FuzzyGain(np.array(k_min), np.array(k_max), slope_e=np.ones(4), slope_de=np.ones(4))


def test_fsmc_gain_follows_the_rule_table() -> None:
    controller = FuzzySlidingModeController(MODEL, gains(), fuzzy([1.0, 2.0, 3.0, 4.0], [3.0, 6.0, 9.0, 12.0]))
    # per axis (e1, e2): (0.5, -0.5) PS/NS = S, (0, 0) ZE/ZE = S, (1, 1) PB/PB = L, (0.5, 0) PS/ZE = M
    state = AxisState(np.array([0.5, 0.0, 1.0, 0.0]), np.array([-0.5, 0.0, 1.0, 0.0]))
    ref = AxisReference(np.array([0.0, 0.0, 0.0, -0.5]), np.zeros(4), np.zeros(4))
    out = controller.update(state, ref, 0.02)
    assert out.k == pytest.approx([1.0, 2.0, 9.0, 8.0])


def test_fsmc_with_k_min_equal_k_max_is_smc() -> None:
    k = [2.0, 1.0, 3.0, 1.0]
    smc = SlidingModeController(MODEL, gains(), FixedGain(np.array(k))).update(STATE, REF, 0.02)
    fsmc = FuzzySlidingModeController(MODEL, gains(), fuzzy(k, k)).update(STATE, REF, 0.02)
    assert fsmc.force == pytest.approx(smc.force)


def test_fuzzy_gain_refuses_k_min_above_k_max() -> None:
    with pytest.raises(ValueError, match="k_min"):
        fuzzy([1.0, 5.0, 1.0, 1.0], [2.0, 2.0, 2.0, 2.0])


def test_heading_90_north_error_commands_sway() -> None:
    state = AxisState(np.array([1.0, 0.0, 0.0, math.pi / 2]), np.zeros(4))
    ref = AxisReference(np.array([0.0, 0.0, 0.0, math.pi / 2]), np.zeros(4), np.zeros(4))
    out = SlidingModeController(MODEL, gains(), FixedGain(np.ones(4))).update(state, ref, 0.02)
    assert out.force[0] == pytest.approx(0.0, abs=1e-12)
    assert out.force[1] > 0.0  # north of the target facing east: push to starboard (south)


def test_batch_matches_single() -> None:
    rng = np.random.default_rng(7)
    position = rng.normal(size=(50, 4))
    velocity = rng.normal(size=(50, 4))
    ref = AxisReference(rng.normal(size=(50, 4)), rng.normal(size=(50, 4)), rng.normal(size=(50, 4)))
    controller = FuzzySlidingModeController(MODEL, gains(), fuzzy([1, 1, 1, 1], [4, 4, 4, 4]))
    batch = controller.update(AxisState(position, velocity), ref, 0.02)
    one = controller.update(
        AxisState(position[11], velocity[11]),
        AxisReference(ref.position[11], ref.velocity[11], ref.acceleration[11]),
        0.02,
    )
    assert batch.force.shape == (50, 4)
    assert batch.force[11] == pytest.approx(one.force)


axis_values = st.lists(st.floats(-3, 3), min_size=4, max_size=4).map(np.array)


@settings(max_examples=50, deadline=None)
@given(axis_values, axis_values, axis_values, axis_values)
def test_reaching_law_holds_on_the_nominal_plant(position, velocity, ref_position, ref_acc) -> None:  # type: ignore[no-untyped-def]
    """On the exact nominal plant dv/dt = alpha + u at heading 0, ds/dt = -eps sw(s) - k s (eq 20)."""
    position = position.copy()
    ref_position = ref_position.copy()
    position[3] = ref_position[3] = 0.0  # heading 0: body and earth frames agree
    g = gains()
    k = np.array([2.0, 1.0, 3.0, 1.0])
    ref = AxisReference(ref_position, np.zeros(4), ref_acc)
    out = SlidingModeController(MODEL, g, FixedGain(k)).update(AxisState(position, velocity), ref, 0.02)
    de2 = alpha(MODEL, velocity) + out.u - ref_acc
    s_dot = g.c * out.e2 + de2
    assert s_dot == pytest.approx(-g.eps * g.switching(out.s) - k * out.s, abs=1e-9)
