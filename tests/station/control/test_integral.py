"""Integral action of SMC/FSMC (PI reaching law) and PID feed-forward / derivative filter,
on a one-vehicle decoupled plant with a constant unmodelled force."""

from __future__ import annotations

import numpy as np
import pytest

from station.control import AxisReference, AxisState, FixedGain, SlidingGains, SlidingModeController
from station.control.model import NominalModel, f_vis
from station.control.pid import PidController, PidGains
from station.control.switching import AxisSwitching

MODEL = NominalModel(
    inertia=np.array([20.0, 20.0, 32.0, 0.6]),
    linear_damping=np.array([-10.0, -10.0, -20.0, -0.5]),
    quadratic_damping=np.array([-30.0, -30.0, -40.0, -1.0]),
)
DISTURBANCE = np.array([6.0, -4.0, 3.0, 0.4])  # N, N, N, N m: a current, wrong trim
DT = 0.02


def _gains(ki: float = 0.0, limit: float = np.inf, force_limit: float | np.ndarray = np.inf) -> SlidingGains:
    return SlidingGains(
        c=np.full(4, 0.8),
        eps=np.full(4, 0.02),
        switching=AxisSwitching.uniform("sat", 0.1),
        force_limit=np.broadcast_to(force_limit, (4,)),
        ki=np.full(4, ki),
        integral_limit=np.full(4, limit),
    )


def _hold(controller, seconds: float = 40.0, disturbance=DISTURBANCE, ref_velocity=None):  # type: ignore[no-untyped-def]
    """Hold the origin (or track a ramp) with the decoupled plant E dv = F_vis(v) + F + d."""
    pos, vel = np.zeros(4), np.zeros(4)
    ref_v = np.zeros(4) if ref_velocity is None else np.asarray(ref_velocity, dtype=float)
    errors = []
    for i in range(int(seconds / DT)):
        ref = AxisReference(ref_v * i * DT, ref_v, np.zeros(4))
        out = controller.update(AxisState(pos.copy(), vel.copy()), ref, DT)
        acc = (f_vis(MODEL, vel) + out.force + disturbance) / MODEL.inertia
        vel = vel + acc * DT
        pos = pos + vel * DT
        errors.append(out.e1)
    return np.array(errors)


def test_plain_law_sits_off_station_and_the_integral_removes_it() -> None:
    plain = _hold(SlidingModeController(MODEL, _gains(), FixedGain(np.full(4, 1.0))))
    with_i = _hold(SlidingModeController(MODEL, _gains(ki=0.3), FixedGain(np.full(4, 1.0))))
    # plain: offset d / (E k C) (minus what eps takes), clearly non-zero on every axis
    expected = DISTURBANCE / (MODEL.inertia * 1.0 * 0.8)
    assert np.all(np.abs(plain[-1]) > 0.5 * np.abs(expected))
    assert np.all(np.sign(plain[-1]) == np.sign(expected))
    assert np.all(np.abs(with_i[-1]) < 0.02 * np.abs(expected))


def test_integral_force_is_bounded_and_does_not_wind_up_at_the_force_limit() -> None:
    c = SlidingModeController(MODEL, _gains(ki=0.3, limit=2.0), FixedGain(np.full(4, 1.0)))
    _hold(c, seconds=20.0)
    z = c.integral
    assert z is not None
    assert np.all(np.abs(MODEL.inertia * 0.3 * z) <= 2.0 + 1e-9)
    # saturated outward: a 50 m (3 rad) error with a 5 N (0.5 N m) limit must not integrate
    limit = np.array([5.0, 5.0, 5.0, 0.5])
    c = SlidingModeController(MODEL, _gains(ki=0.3, force_limit=limit), FixedGain(np.full(4, 1.0)))
    far = AxisReference(np.array([50.0, 50.0, 50.0, 3.0]), np.zeros(4), np.zeros(4))
    for _ in range(100):
        out = c.update(AxisState(np.zeros(4), np.zeros(4)), far, DT)
    assert np.abs(out.force) == pytest.approx(limit)
    assert np.allclose(c.integral, 0.0)


def test_reset_restarts_from_zero_and_the_first_step_has_no_integral() -> None:
    gains = _gains(ki=0.5)
    c = SlidingModeController(MODEL, gains, FixedGain(np.full(4, 1.0)))
    _hold(c, seconds=5.0)
    assert np.any(c.integral != 0.0)
    c.reset()
    assert c.integral is None
    plain = SlidingModeController(MODEL, _gains(), FixedGain(np.full(4, 1.0)))
    state = AxisState(np.array([0.3, -0.2, 0.1, 0.05]), np.zeros(4))
    ref = AxisReference(np.zeros(4), np.zeros(4), np.zeros(4))
    assert np.allclose(c.update(state, ref, DT).force, plain.update(state, ref, DT).force)


def test_integral_works_over_a_batch() -> None:
    c = SlidingModeController(MODEL, _gains(ki=0.3), FixedGain(np.full(4, 1.0)))
    state = AxisState(np.zeros((5, 4)), np.zeros((5, 4)))
    out = c.update(state, AxisReference(np.ones(4), np.zeros(4), np.zeros(4)), DT)
    assert out.force.shape == (5, 4) and c.integral is not None and c.integral.shape == (5, 4)


def _pid(feedforward: bool, d_filter_s: float = 0.0) -> PidController:
    gains = PidGains(
        kp=np.array([50.0, 50.0, 80.0, 1.5]),
        ki=np.array([3.0, 3.0, 5.0, 0.1]),
        kd=np.array([40.0, 40.0, 50.0, 1.0]),
        integral_limit=np.full(4, 20.0),
        output_limit=np.full(4, 200.0),
        d_filter_s=np.full(4, d_filter_s),
    )
    return PidController(MODEL, gains, feedforward=feedforward)


def test_pid_feedforward_tracks_a_ramp_with_less_lag() -> None:
    # (a heading ramp would rotate the north/east errors: fly it on its own)
    for ramp, axes in ((np.array([0.3, 0.2, 0.2, 0.0]), slice(0, 3)), (np.array([0.0, 0.0, 0.0, 0.2]), slice(3, 4))):
        lag_plain = np.abs(_hold(_pid(False), 15.0, np.zeros(4), ramp)[-1, axes])
        lag_ff = np.abs(_hold(_pid(True), 15.0, np.zeros(4), ramp)[-1, axes])
        assert np.all(lag_ff < 0.2 * lag_plain)


def test_pid_integral_removes_the_offset_and_the_derivative_filter_smooths() -> None:
    e = _hold(_pid(True, d_filter_s=0.05), 60.0)
    assert np.all(np.abs(e[-1]) < 0.01)
    # filter: a velocity step reaches the D term as a first-order rise
    raw, filtered = _pid(False), _pid(False, d_filter_s=0.1)
    ref = AxisReference(np.zeros(4), np.zeros(4), np.zeros(4))
    still = AxisState(np.zeros(4), np.zeros(4))
    moving = AxisState(np.zeros(4), np.full(4, 0.1))
    raw.update(still, ref, DT)
    filtered.update(still, ref, DT)
    f_raw = raw.update(moving, ref, DT).force
    f_filt = filtered.update(moving, ref, DT).force
    share = DT / (0.1 + DT)
    assert f_filt == pytest.approx(f_raw * share, rel=0.05)
