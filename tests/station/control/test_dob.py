"""The disturbance observer option of SMC/FSMC (dob_bandwidth_rad_s): it learns a constant
unmodelled force without differentiating the velocity, removes the offset the plain law
leaves, is bounded, bumpless and reset on arming."""

from __future__ import annotations

import numpy as np

from station.config.controller import controller_from_data, load_controller
from station.config.vehicle import load_vehicle
from station.control import FixedGain, SlidingGains, SlidingModeController, make_controller, nominal_model
from station.control.switching import AxisSwitching
from tests.station.control.test_integral import DISTURBANCE, MODEL, _hold


def _gains(bandwidth: float = 2.0, limit: float = np.inf, ki: float = 0.0) -> SlidingGains:
    return SlidingGains(
        c=np.full(4, 0.8),
        eps=np.full(4, 0.02),
        switching=AxisSwitching.uniform("sat", 0.1),
        ki=np.full(4, ki),
        integral_limit=np.full(4, limit),
        dob_bandwidth_rad_s=np.full(4, bandwidth),
    )


def test_the_observer_learns_the_disturbance_and_removes_the_offset() -> None:
    plain = _hold(SlidingModeController(MODEL, _gains(bandwidth=0.0), FixedGain(np.full(4, 1.0))))
    law = SlidingModeController(MODEL, _gains(), FixedGain(np.full(4, 1.0)))
    observed = _hold(law)
    assert law.disturbance is not None
    np.testing.assert_allclose(law.disturbance, DISTURBANCE, rtol=1e-3)
    assert np.all(np.abs(observed[-1]) < 0.02 * np.abs(plain[-1]))
    assert plain.shape == observed.shape


def test_the_estimate_is_bounded_starts_at_zero_and_resets() -> None:
    law = SlidingModeController(MODEL, _gains(limit=1.0), FixedGain(np.full(4, 1.0)))
    _hold(law, seconds=10.0)
    assert law.disturbance is not None
    assert np.all(np.abs(law.disturbance) <= 1.0)
    np.testing.assert_allclose(law.disturbance, np.clip(DISTURBANCE, -1.0, 1.0), atol=2e-3)  # yaw's 0.4 within
    law.reset()
    assert law.disturbance is None
    _hold(law, seconds=0.02)  # one step: bumpless, d_hat = 0
    np.testing.assert_array_equal(law.disturbance, np.zeros(4))


def test_the_shipped_file_has_no_observer_and_a_bandwidth_in_the_file_turns_it_on() -> None:
    """(That the law without an observer is bit for bit the law before it: test_golden_run.)"""
    heavy = load_vehicle("bluerov2_heavy").to_params()
    shipped = load_controller("fsmc")
    data = shipped.model_dump(mode="json")
    assert all(data[axis]["dob_bandwidth_rad_s"] is None for axis in ("surge", "sway", "heave", "yaw"))
    a = make_controller(shipped, nominal_model(heavy))
    b = make_controller(controller_from_data(data, "<copy>"), nominal_model(heavy))
    assert a.disturbance is None  # type: ignore[attr-defined]
    for axis in ("surge", "sway", "heave", "yaw"):
        data[axis]["dob_bandwidth_rad_s"] = 1.5
    with_dob = make_controller(controller_from_data(data, "<dob>"), nominal_model(heavy))
    assert with_dob.gains.observing and not b.gains.observing  # type: ignore[attr-defined]
