"""The one-vehicle float path of SMC and FSMC (``_SlidingLaw._update_one``) gives the array
path's exact bits: e1, e2, s, k, u, force and the integral, for every switching kind, with
and without integral action, force limits, net buoyancy and the Coriolis terms, over many
steps (the integral carries state from one to the next), with the state as (4,) arrays and as
the loop hands it over (the estimate's float tuples)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from station.control import AxisReference, AxisState
from station.control.model import NominalModel
from station.control.smc import (
    FixedGain,
    FuzzyGain,
    FuzzySlidingModeController,
    SlidingGains,
    SlidingModeController,
    advance_integral,
    axis_errors,
    sliding_mode_step,
)
from station.control.switching import AxisSwitching
from tests.platform_bits import REASON, numpy_trig_is_libm

FIELDS = ("e1", "e2", "s", "k", "u", "force")


def _model(coriolis: bool, net: float) -> NominalModel:
    return NominalModel(
        inertia=np.array([22.1, 27.3, 33.4, 0.71]),
        linear_damping=np.array([-4.03, -6.22, -5.18, -0.07]),
        quadratic_damping=np.array([-18.2, -21.7, -36.9, -1.55]),
        net_buoyancy_n=net,
        coriolis=coriolis,
    )


def _gains(kinds: tuple[str, ...], ki: float, force_limit: float) -> SlidingGains:
    return SlidingGains(
        c=np.array([0.8, 0.9, 1.3, 1.1]),
        eps=np.array([0.02, 0.03, 0.05, 0.01]),
        switching=AxisSwitching(kinds=kinds, phi=np.array([0.1, 0.2, 0.15, 0.3])),  # type: ignore[arg-type]
        force_limit=np.full(4, force_limit),
        ki=np.array([ki, 0.0, ki, ki]),
        integral_limit=np.array([5.0, np.inf, 8.0, 1.0]),
    )


def _array_step(law, state: AxisState, ref: AxisReference, z, dt: float):  # type: ignore[no-untyped-def]
    """The array path for one vehicle, as _SlidingLaw.update did before the float path."""
    e1, e2, xdd = axis_errors(state, ref)
    k = law._gain(e1, e2)
    if not law.gains.integrating:
        return sliding_mode_step(law.model, law.gains, k, e1, e2, xdd, state.velocity), None
    z = np.zeros(4) if z is None else z
    out = sliding_mode_step(law.model, law.gains, k, e1, e2, xdd, state.velocity, z)
    return out, advance_integral(law.gains, law._bound, z, out, dt)


@pytest.mark.skipif(not numpy_trig_is_libm(), reason=REASON)  # the float path's heading cos/sin are math's
@pytest.mark.parametrize("kinds", [("sat",) * 4, ("sign",) * 4, ("tanh",) * 4, ("sat", "tanh", "sign", "sat")])
@pytest.mark.parametrize("ki", [0.0, 0.4])
@pytest.mark.parametrize("fuzzy", [True, False])
@pytest.mark.parametrize("coriolis,net,force_limit", [(True, 3.2, 60.0), (False, 0.0, math.inf)])
def test_float_path_equals_the_array_path_bit_for_bit(kinds, ki, fuzzy, coriolis, net, force_limit) -> None:  # type: ignore[no-untyped-def]
    model, gains = _model(coriolis, net), _gains(kinds, ki, force_limit)
    if fuzzy:
        gain = FuzzyGain(k_min=np.array([0.2, 0.3, 0.5, 0.4]), k_max=np.array([2.0, 1.5, 3.0, 2.5]),
                         slope_e=np.array([1.0, 0.7, 2.0, 1.5]), slope_de=np.array([2.0, 1.1, 3.0, 0.9]))
        law = FuzzySlidingModeController(model, gains, gain)
    else:
        law = SlidingModeController(model, gains, FixedGain(np.array([0.7, 0.8, 1.2, 0.9])))
    rng = np.random.default_rng(3)
    z = None
    for step in range(400):
        scale = 10.0 if step % 50 == 0 else 1.0  # now and then far off: saturation, force limits
        position = rng.normal(size=4) * scale * np.array([2.0, 2.0, 1.0, 3.0])
        position[3] = rng.uniform(-4.0, 4.0) if step % 7 else math.pi
        state = AxisState(position, rng.normal(size=4) * scale * 0.5)
        # every other step as the loop passes it: the estimate's float tuples
        one = AxisState(tuple(state.position.tolist()), tuple(state.velocity.tolist())) if step % 2 else state
        ref = AxisReference(rng.normal(size=4), rng.normal(size=4) * 0.3, rng.normal(size=4) * 0.1)
        if step % 9 == 0:
            ref = AxisReference(np.array([*position[:3], position[3] + math.pi]), np.zeros(4), np.zeros(4))
        dt = 0.02
        want, z = _array_step(law, state, ref, z, dt)
        got = law.update(one, ref, dt)
        for name in FIELDS:
            a, b = getattr(got, name), getattr(want, name)
            assert a.shape == b.shape == (4,), name
            assert np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b)), (step, name)
        if z is None:
            assert law.integral is None
        else:
            assert np.array_equal(law.integral, z) and np.array_equal(np.signbit(law.integral), np.signbit(z)), step


def test_a_batch_still_takes_the_array_path(monkeypatch: pytest.MonkeyPatch) -> None:
    law = SlidingModeController(_model(True, 1.0), _gains(("sat",) * 4, 0.3, 50.0), FixedGain(np.ones(4)))
    monkeypatch.setattr(type(law), "_update_one", lambda *a: pytest.fail("float path for a batch"))
    out = law.update(AxisState(np.ones((3, 4)), np.zeros((3, 4))), AxisReference(np.zeros(4), np.zeros(4), np.zeros(4)), 0.02)
    assert out.force.shape == (3, 4)


def test_the_loops_float_tuples_take_the_float_path(monkeypatch: pytest.MonkeyPatch) -> None:
    law = SlidingModeController(_model(True, 1.0), _gains(("sat",) * 4, 0.3, 50.0), FixedGain(np.ones(4)))
    monkeypatch.setattr("station.control.smc.axis_errors", lambda *a: pytest.fail("array path for one vehicle"))
    ref = AxisReference(np.zeros(4), np.zeros(4), np.zeros(4))
    out = law.update(AxisState((1.0, -2.0, 0.5, 0.3), (0.1, 0.0, -0.2, 0.05)), ref, 0.02)
    assert out.force.shape == (4,) and np.all(out.force != 0.0)
