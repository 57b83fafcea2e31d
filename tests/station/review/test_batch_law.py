"""station.review.batch_law: the compiled batch law gives the station controller's bits.

Both step the same rows for 200 ticks from random states (errors of metres and radians, so
the forces saturate and the integrals wind and unwind; headings across the wrap; a NaN row),
against a moving reference; every output and the integral equal to the last bit, for the
shipped SMC and FSMC files, a mixed sat/sign law with partial integral action, and blocks of
rows with different controllers (the tuning's candidates).
"""

from __future__ import annotations

import numpy as np
import pytest

from sim import batch_kernel
from station.config.controller import load_controller
from station.config.vehicle import load_vehicle
from station.control import AxisReference, AxisState, make_controller, nominal_model
from station.control.smc import FuzzyGain, FuzzySlidingModeController, SlidingGains
from station.control.switching import AxisSwitching
from station.review.batch import _Blocks
from station.review.batch_law import CompiledLaw, fits

pytestmark = pytest.mark.skipif(not batch_kernel.AVAILABLE, reason="numba is not installed")

ROWS = 40


@pytest.fixture(scope="module")
def model():  # type: ignore[no-untyped-def]
    return nominal_model(load_vehicle("bluerov2_heavy").to_params())


def mixed(model):  # type: ignore[no-untyped-def]
    """FSMC with sign switching on sway and yaw, integral action on surge and heave only."""
    gains = SlidingGains(
        c=[1.5, 2.0, 1.0, 2.5], eps=[0.2, 0.1, 0.05, 0.03],
        switching=AxisSwitching(kinds=("sat", "sign", "sat", "sign"), phi=np.array([0.3, 0.2, 0.05, 0.1])),
        force_limit=[60.0, np.inf, 120.0, 20.0], ki=[0.5, 0.0, 2.0, 0.0], integral_limit=[20.0, np.inf, 15.0, np.inf],
    )
    fuzzy = FuzzyGain(k_min=[0.5, 0.4, 0.6, 0.3], k_max=[4.0, 3.0, 6.0, 4.5], slope_e=[2.0, 1.0, 3.0, 1.0],
                      slope_de=[1.5, 2.0, 3.5, 0.8])
    return FuzzySlidingModeController(model, gains, fuzzy)


def fly_both(station_law, compiled: CompiledLaw, ticks: int = 200) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(5)
    position = rng.normal(0.0, 2.0, (ROWS, 4))
    position[:, 3] = rng.uniform(-np.pi, np.pi, ROWS)
    position[0, 3] = 4.5e-16  # against the first reference heading -pi: np.mod rounds up to 2 pi (the wrap's fix-up)
    velocity = rng.normal(0.0, 0.5, (ROWS, 4))
    position[1, 0] = np.nan  # a failed estimate: NaN through both
    for k in range(ticks):
        t = 0.02 * k
        ref = AxisReference(
            np.broadcast_to(np.array([0.5 * t, 0.2, 1.0 + 0.1 * np.sin(t), -np.pi + 0.01 * t]), (ROWS, 4)),
            np.broadcast_to(np.array([0.5, 0.0, 0.1 * np.cos(t), 0.01]), (ROWS, 4)),
            np.broadcast_to(np.array([0.0, 0.0, -0.1 * np.sin(t), 0.0]), (ROWS, 4)),
        )
        state = AxisState(position, velocity)
        want, got = station_law.update(state, ref, 0.02), compiled.update(state, ref, 0.02)
        for name in ("e1", "e2", "s", "k", "u", "force"):
            np.testing.assert_array_equal(getattr(got, name), np.broadcast_to(getattr(want, name), (ROWS, 4)),
                                          err_msg=f"{name} at tick {k}")
        # the rows move: a crude plant, so the errors shrink, grow and cross zero
        push = np.clip(np.nan_to_num(want.force), -100.0, 100.0)
        velocity = 0.9 * velocity + 0.002 * push + rng.normal(0.0, 0.02, (ROWS, 4))
        position = position + 0.02 * velocity
    # the comparison had teeth: finite, varied forces, some at their limits and some within
    force = want.force[2:]
    assert np.all(np.isfinite(force)) and np.ptp(force) > 1.0
    saturated = np.abs(force) == station_law_limits(station_law)
    assert saturated.any() and not saturated.all()


def station_law_limits(law) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Each row's force limits (ROWS, 4)."""
    laws = law.controllers if isinstance(law, _Blocks) else [law]
    return np.repeat(np.stack([c.gains.force_limit for c in laws]), ROWS // len(laws), axis=0)[2:]


@pytest.mark.parametrize("kind", ["fsmc", "smc"])
def test_the_compiled_law_gives_the_shipped_controllers_bits(model, kind: str) -> None:  # type: ignore[no-untyped-def]
    station_law = make_controller(load_controller(kind), model)
    assert fits(station_law)
    compiled = CompiledLaw([station_law], ROWS)
    fly_both(make_controller(load_controller(kind), model), compiled)
    assert station_law.gains.integrating  # the shipped files integrate: the integral was compared too


def test_the_compiled_law_gives_a_mixed_laws_bits_and_its_integral(model) -> None:  # type: ignore[no-untyped-def]
    compiled = CompiledLaw([mixed(model)], ROWS)
    station_law = mixed(model)
    fly_both(station_law, compiled)
    np.testing.assert_array_equal(compiled._integral, station_law.integral)
    assert np.any(compiled._integral[:, 0] != 0.0) and np.all(compiled._integral[:, 1] == 0.0)


def test_blocks_of_rows_take_their_own_controller(model) -> None:  # type: ignore[no-untyped-def]
    laws = [make_controller(load_controller("fsmc"), model), mixed(model)]
    blocks = _Blocks([make_controller(load_controller("fsmc"), model), mixed(model)], ROWS // 2)
    fly_both(blocks, CompiledLaw(laws, ROWS // 2), ticks=60)


def test_what_the_compiled_law_does_not_cover_stays_with_the_station(model) -> None:  # type: ignore[no-untyped-def]
    assert not fits(make_controller(load_controller("pid"), model))
    tanh = mixed(model)
    object.__setattr__(tanh.gains, "switching", AxisSwitching.uniform("tanh", 0.2))
    assert not fits(tanh)
    with pytest.raises(ValueError, match="SMC or FSMC"):
        CompiledLaw([tanh], 4)
