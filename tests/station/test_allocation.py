"""Allocation on the BlueROV2 Heavy (Wu 2018 matrix, vehicle-data.md section 2)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.allocation import Allocator

# Wu 2018 allocation matrix, tau = B f, rows X Y Z K M N, columns T1..T8
B_WU = np.array(
    [
        [0.707, 0.707, -0.707, -0.707, 0, 0, 0, 0],
        [-0.707, 0.707, -0.707, 0.707, 0, 0, 0, 0],
        [0, 0, 0, 0, -1, 1, 1, -1],
        [0.06, -0.06, 0.06, -0.06, -0.218, -0.218, 0.218, 0.218],
        [0.06, 0.06, -0.06, -0.06, 0.120, -0.120, 0.120, -0.120],
        [-0.1888, 0.1888, 0.1888, -0.1888, 0, 0, 0, 0],
    ]
)
LO = np.full(8, -40.0)  # T200 reverse ~ 78 % of forward
HI = np.full(8, 50.0)
XYZN = [True, True, True, False, False, True]


def test_pure_surge_hand_values() -> None:
    allocation = Allocator(B_WU, LO, HI, dof_mask=XYZN).allocate(np.array([10.0, 0, 0, 0, 0, 0]))
    f = 10.0 / (4 * 0.707)  # 3.5361
    assert allocation.thrust_n == pytest.approx([f, f, -f, -f, 0, 0, 0, 0], abs=1e-9)
    assert allocation.scale == pytest.approx(1.0)
    assert not allocation.saturated.any()
    # the horizontals sit 8.5 cm below the origin: surge thrust pitches the vehicle
    assert allocation.achieved == pytest.approx([10.0, 0, 0, 0, 0.24 * f, 0], abs=1e-9)


def test_pure_heave_hand_values() -> None:
    allocation = Allocator(B_WU, LO, HI).allocate(np.array([0, 0, 20.0, 0, 0, 0]))
    assert allocation.thrust_n == pytest.approx([0, 0, 0, 0, -5, 5, 5, -5], abs=1e-9)
    assert allocation.achieved == pytest.approx([0, 0, 20.0, 0, 0, 0], abs=1e-9)


def test_all_six_rows_cancel_the_sway_roll_moment() -> None:
    tau = np.array([0, 10.0, 0, 0, 0, 0])
    masked = Allocator(B_WU, LO, HI, dof_mask=XYZN).allocate(tau)
    # roll from the horizontals: (-0.06 * 4) * 10 / 2.828
    assert masked.achieved[3] == pytest.approx(-0.24 * 10.0 / 2.828)
    full = Allocator(B_WU, LO, HI).allocate(tau)
    assert full.achieved == pytest.approx(tau, abs=1e-9)


def test_weights_share_the_effort_inversely() -> None:
    B = np.zeros((6, 2))
    B[0] = [1.0, 1.0]
    allocation = Allocator(B, [-10.0, -10.0], [10.0, 10.0], weights=[1.0, 3.0]).allocate(np.array([4.0, 0, 0, 0, 0, 0]))
    assert allocation.thrust_n == pytest.approx([3.0, 1.0])


def test_saturation_scales_the_whole_vector() -> None:
    allocation = Allocator(B_WU, LO, HI, dof_mask=XYZN).allocate(np.array([1000.0, 0, 50.0, 0, 0, 0]))
    # horizontals need 1000 / 2.828 = 353.6 N; the reverse limit of 40 N binds
    scale = 40.0 / (1000.0 / 2.828)
    assert allocation.scale == pytest.approx(scale)
    assert allocation.achieved[[0, 2]] == pytest.approx([1000.0 * scale, 50.0 * scale])
    assert allocation.saturated.tolist() == [False, False, True, True, False, False, False, False]


def test_priority_keeps_heave_and_fills_surge_into_the_margin() -> None:
    allocator = Allocator(B_WU, LO, HI, dof_mask=XYZN, priority=(("z", "n"), ("x", "y")))
    allocation = allocator.allocate(np.array([1000.0, 0, 50.0, 0, 0, 0]))
    assert allocation.achieved[2] == pytest.approx(50.0)
    assert allocation.achieved[0] == pytest.approx(2.828 * 40.0)


def test_priority_shares_thrusters_between_groups() -> None:
    allocator = Allocator(B_WU, LO, HI, dof_mask=XYZN, priority=(("n",), ("x",)))
    allocation = allocator.allocate(np.array([1000.0, 0, 0, 0, 0, 5.0]))
    y = 5.0 / (4 * 0.1888)  # yaw first: 6.62 N on each horizontal, [-y, y, y, -y]
    # surge a * [1, 1, -1, -1] fills the margin until T4 (-y - a) reaches -40 N: a = 40 - y
    assert allocation.thrust_n[:4] == pytest.approx([40 - 2 * y, 40.0, 2 * y - 40, -40.0])
    assert allocation.achieved[5] == pytest.approx(5.0)
    assert allocation.achieved[0] == pytest.approx(2.828 * (40.0 - y))


def test_bad_construction_is_refused() -> None:
    with pytest.raises(ValueError, match="B"):
        Allocator(B_WU[:5], LO, HI)
    with pytest.raises(ValueError, match="thrust limits"):
        Allocator(B_WU, np.full(8, 1.0), HI)
    with pytest.raises(ValueError, match="weights"):
        Allocator(B_WU, LO, HI, weights=np.zeros(8))
    with pytest.raises(ValueError, match="'q'"):
        Allocator(B_WU, LO, HI, priority=(("q",),))
    with pytest.raises(ValueError, match="not allocated"):
        Allocator(B_WU, LO, HI, dof_mask=XYZN, priority=(("k",),))
    with pytest.raises(ValueError, match="tau"):
        Allocator(B_WU, LO, HI).allocate(np.zeros(4))


def test_a_box_of_wrenches_is_feasible() -> None:
    """|X|, |Y| <= 20 N, |Z| <= 40 N, |N| <= 5 N m, K = M = 0: every corner fits the limits,
    checked with an independent least-norm solve."""
    P = np.linalg.pinv(B_WU)
    worst = np.abs(P) @ np.array([20.0, 20.0, 40.0, 0.0, 0.0, 5.0])
    assert np.all(worst < 40.0)


box = st.tuples(
    st.floats(-20, 20), st.floats(-20, 20), st.floats(-40, 40), st.just(0.0), st.just(0.0), st.floats(-5, 5)
).map(np.array)
anything = st.lists(st.floats(-1e4, 1e4), min_size=6, max_size=6).map(np.array)


@settings(max_examples=100, deadline=None)
@given(box)
def test_feasible_wrenches_are_reproduced(tau: np.ndarray) -> None:
    allocation = Allocator(B_WU, LO, HI).allocate(tau)
    assert allocation.achieved == pytest.approx(tau, abs=1e-9)
    assert allocation.scale == 1.0


@settings(max_examples=150, deadline=None)
@given(anything)
def test_limits_hold_and_direction_is_kept(tau: np.ndarray) -> None:
    allocation = Allocator(B_WU, np.full(8, -39.9), np.full(8, 51.5)).allocate(tau)
    assert np.all(allocation.thrust_n >= -39.9 - 1e-9)
    assert np.all(allocation.thrust_n <= 51.5 + 1e-9)
    assert 0.0 <= allocation.scale <= 1.0
    assert allocation.achieved == pytest.approx(allocation.scale * tau, abs=1e-6 * (1 + np.abs(tau).max()))
    if allocation.scale < 1.0:
        assert allocation.saturated.any()


@settings(max_examples=60, deadline=None)
@given(anything, anything)
def test_priority_never_exceeds_limits(a: np.ndarray, b: np.ndarray) -> None:
    allocator = Allocator(B_WU, LO, HI, priority=(("z", "n"), ("x", "y")))
    allocation = allocator.allocate(np.stack([a, b]))
    assert allocation.thrust_n.shape == (2, 8)
    assert np.all(allocation.thrust_n >= LO - 1e-9) and np.all(allocation.thrust_n <= HI + 1e-9)


def test_batch_matches_single() -> None:
    rng = np.random.default_rng(5)
    tau = rng.normal(scale=80.0, size=(200, 6))
    allocator = Allocator(B_WU, LO, HI)
    batch = allocator.allocate(tau)
    one = allocator.allocate(tau[123])
    assert batch.thrust_n.shape == (200, 8) and batch.scale.shape == (200,)
    assert batch.thrust_n[123] == pytest.approx(one.thrust_n)
    assert batch.scale[123] == pytest.approx(float(one.scale))


def test_nan_propagates_without_an_exception() -> None:
    allocation = Allocator(B_WU, LO, HI, priority=(("z", "n"), ("x", "y"))).allocate(
        np.array([np.nan, 0, 10.0, 0, 0, 0])
    )
    assert np.isnan(allocation.thrust_n[:4]).all()


# -- null-space bias --------------------------------------------------------------------------


def _heavy_allocator(bias: float):  # type: ignore[no-untyped-def]
    from station.config.vehicle import load_vehicle
    from station.runtime import thruster_chain

    params = load_vehicle("bluerov2_heavy").to_params()
    return thruster_chain(params, null_bias_n=bias)[1]


def test_null_pattern_makes_no_wrench_and_moves_every_heavy_thruster() -> None:
    from station.allocation import null_pattern

    alloc = _heavy_allocator(0.0)
    pattern = null_pattern(alloc.B)
    assert np.abs(alloc.B @ pattern).max() < 1e-9
    assert np.abs(pattern) == pytest.approx(np.ones(8))
    square = np.eye(6)
    assert np.all(null_pattern(square) == 0.0)  # no null space, no pattern


def test_bias_keeps_the_wrench_and_moves_small_thrusts_off_zero() -> None:
    plain, biased = _heavy_allocator(0.0), _heavy_allocator(2.0)
    rng = np.random.default_rng(1)
    tau = np.array([0.5, 0.5, 0.5, 0.05, 0.05, 0.05]) * rng.uniform(-1.0, 1.0, (200, 6))  # holding: a dither
    a, b = plain.allocate(tau), biased.allocate(tau)
    np.testing.assert_allclose(b.achieved, a.achieved, atol=1e-9)
    assert np.all(np.abs(b.thrust_n) > 1.0)  # never near the dead band
    assert np.mean(np.sign(a.thrust_n[1:]) != np.sign(a.thrust_n[:-1])) > 0.3
    assert np.all(np.sign(b.thrust_n[1:]) == np.sign(b.thrust_n[:-1]))


def test_bias_gives_way_near_the_limits() -> None:
    biased = _heavy_allocator(2.0)
    tau = np.array([400.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # far beyond the surge thrust: saturated
    out = biased.allocate(tau)
    assert np.all(out.thrust_n <= biased.f_max_n + 1e-9) and np.all(out.thrust_n >= biased.f_min_n - 1e-9)
    np.testing.assert_allclose(out.achieved[1:], 0.0, atol=1e-6)  # direction kept
    with pytest.raises(ValueError, match="null_bias_n"):
        _heavy_allocator(-1.0)


def test_one_wrench_in_floats_is_the_array_form_bit_for_bit() -> None:
    """Allocator.allocate of one feasible wrench takes the float path (_feasible_one); a batch
    row of the same wrench takes the array path: the same thrusts, wrench, flags and scale."""
    from station.config.vehicle import load_vehicle
    from station.runtime import thruster_chain

    # with the station's null-space bias and without one (the float path has a branch for each)
    for name, bias in (("bluerov2_heavy", None), ("bluerov2", None), ("bluerov2_heavy", 0.0)):
        params = load_vehicle(name).to_params()
        _, allocator = thruster_chain(params) if bias is None else thruster_chain(params, null_bias_n=bias)
        assert allocator._has_bias == (bias is None)
        rng = np.random.default_rng(1)
        taken = 0
        for k in range(3000):
            tau = rng.normal(size=6) * rng.choice([0.1, 1.0, 10.0, 40.0, 120.0])
            if k % 5 == 0:
                tau[rng.integers(6)] = 0.0
            one, row = allocator.allocate(tau), allocator.allocate(tau[np.newaxis])
            taken += allocator._feasible_one(tau[allocator.rows] @ allocator._pinv_T) is not None
            for field in ("thrust_n", "achieved", "saturated", "scale"):
                a, b = getattr(one, field), getattr(row, field)[0]
                assert a.shape == b.shape and np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)), field
        assert 500 < taken < 3000  # both paths visited
