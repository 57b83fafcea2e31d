"""PID with derivative on measurement and conditional-integration anti-windup."""

from __future__ import annotations

import numpy as np
import pytest

from station.control.model import NominalModel
from station.control.pid import PidController, PidGains
from station.control.types import AxisReference, AxisState

MODEL = NominalModel(inertia=np.array([2.0, 4.0, 5.0, 0.5]), linear_damping=np.zeros(4), quadratic_damping=np.zeros(4))


def gains(output_limit: float = 100.0, integral_limit: float = 10.0) -> PidGains:
    return PidGains(
        kp=np.full(4, 2.0),
        ki=np.full(4, 0.5),
        kd=np.full(4, 1.0),
        integral_limit=np.full(4, integral_limit),
        output_limit=np.full(4, output_limit),
    )


def at(position: list[float], velocity: list[float]) -> AxisState:
    return AxisState(np.array(position, dtype=float), np.array(velocity, dtype=float))


ORIGIN = AxisReference(np.zeros(4), np.zeros(4), np.zeros(4))


def test_one_step_hand_values() -> None:
    controller = PidController(MODEL, gains())
    ref = AxisReference(np.array([0.0, 0.0, 0.0, -0.2]), np.zeros(4), np.zeros(4))  # yaw error 0.2 rad
    out = controller.update(at([1.0, 0.0, -0.5, 0.0], [0.3, 0.0, 0.0, -0.1]), ref, 0.1)
    # surge: -(2*1 + 0.5*0.1 + 1*0.3); heave: -(2*-0.5 + 0.5*-0.05); yaw: -(0.4 + 0.01 - 0.1)
    assert out.force == pytest.approx([-2.35, 0.0, 1.025, -0.31])
    assert out.u == pytest.approx([-2.35 / 2, 0.0, 1.025 / 5, -0.31 / 0.5])
    assert out.s.tolist() == [0.0] * 4 and out.k.tolist() == [0.0] * 4
    assert controller.integral == pytest.approx([0.1, 0.0, -0.05, 0.02])


def test_no_derivative_kick_on_a_setpoint_step() -> None:
    state = at([0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0])
    step = AxisReference(np.array([0.0, 0.0, 2.0, 0.0]), np.array([0.0, 0.0, 5.0, 0.0]), np.zeros(4))
    out = PidController(MODEL, gains()).update(state, step, 0.02)
    # only P and I: -(2*-2 + 0.5*-0.04); the desired rate does not enter
    assert out.force[2] == pytest.approx(4.02)


def test_derivative_uses_measured_velocity() -> None:
    out = PidController(MODEL, gains()).update(at([0, 0, 0, 0], [0.0, 0.0, 0.4, 0.0]), ORIGIN, 0.02)
    assert out.force[2] == pytest.approx(-0.4)


def test_integral_stays_frozen_while_saturated() -> None:
    controller = PidController(MODEL, gains(output_limit=5.0))
    far = at([10.0, 0, 0, 0], [0, 0, 0, 0])  # P alone asks for -20 N, the limit is 5 N
    for _ in range(500):
        out = controller.update(far, ORIGIN, 0.02)
    assert out.force[0] == pytest.approx(-5.0)
    assert controller.integral is not None and controller.integral[0] == pytest.approx(0.0)
    # the error reverses: the output leaves saturation at once, no wound-up integral to unwind
    out = controller.update(at([-1.0, 0, 0, 0], [0, 0, 0, 0]), ORIGIN, 0.02)
    assert out.force[0] == pytest.approx(2.0 + 0.5 * 0.02)


def test_integral_term_is_bounded() -> None:
    controller = PidController(MODEL, gains(output_limit=100.0, integral_limit=1.5))
    near = at([0.5, 0, 0, 0], [0, 0, 0, 0])
    for _ in range(2000):  # 40 s at 0.5 m: unbounded the integral would reach 20 m s
        out = controller.update(near, ORIGIN, 0.02)
    assert controller.integral is not None and 0.5 * controller.integral[0] == pytest.approx(1.5)
    assert out.force[0] == pytest.approx(-(1.0 + 1.5))


def test_reset_forgets_the_integral() -> None:
    controller = PidController(MODEL, gains())
    controller.update(at([1.0, 0, 0, 0], [0, 0, 0, 0]), ORIGIN, 0.1)
    controller.reset()
    assert controller.integral is None
    out = controller.update(at([1.0, 0, 0, 0], [0, 0, 0, 0]), ORIGIN, 0.1)
    assert out.force[0] == pytest.approx(-2.05)


def test_batch_and_bad_dt() -> None:
    controller = PidController(MODEL, gains())
    position = np.tile([1.0, 1.0, 1.0, 0.0], (3, 1))
    ref_position = np.tile([0.0, 0.0, 0.0, -1.0], (3, 1))
    zeros = np.zeros((3, 4))
    out = controller.update(AxisState(position, zeros), AxisReference(ref_position, zeros, zeros), 0.1)
    assert out.force.shape == (3, 4)
    assert out.force[2] == pytest.approx([-2.05] * 4)
    with pytest.raises(ValueError, match="dt_s"):
        controller.update(at([0, 0, 0, 0], [0, 0, 0, 0]), ORIGIN, float("nan"))


def test_bad_gains_are_refused() -> None:
    with pytest.raises(ValueError, match="kp"):
        PidGains(np.array([-1.0, 0, 0, 0]), np.zeros(4), np.zeros(4), np.ones(4), np.ones(4))
    with pytest.raises(ValueError, match="output_limit"):
        PidGains(np.zeros(4), np.zeros(4), np.zeros(4), np.ones(4), np.zeros(4))
