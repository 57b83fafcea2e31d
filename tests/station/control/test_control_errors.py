"""Body-frame tracking errors: rotation by the measured heading, wrapped yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.control.errors import axis_errors, wrap_angle
from station.control.types import AxisReference, AxisState

DEG = math.pi / 180.0


def state(position: list[float], velocity: list[float] | None = None) -> AxisState:
    return AxisState(np.array(position, dtype=float), np.array(velocity or [0.0] * 4, dtype=float))


def ref(position: list[float], velocity: list[float] | None = None, acc: list[float] | None = None) -> AxisReference:
    zeros = [0.0] * 4
    return AxisReference(np.array(position, float), np.array(velocity or zeros, float), np.array(acc or zeros, float))


def test_wrap_angle_hand_values() -> None:
    values = wrap_angle(np.array([0.0, math.pi, -math.pi, 1.5 * math.pi, -1.5 * math.pi, 7.0, 358 * DEG]))
    expected = [0.0, math.pi, math.pi, -0.5 * math.pi, 0.5 * math.pi, 7.0 - 2 * math.pi, -2 * DEG]
    assert values == pytest.approx(expected)


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False))
def test_wrap_angle_range_and_equivalence(angle: float) -> None:
    wrapped = float(wrap_angle(angle))
    assert -math.pi < wrapped <= math.pi
    turns = (angle - wrapped) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-6)


def test_yaw_error_from_179_to_minus_179_is_minus_2_degrees() -> None:
    e1, _, _ = axis_errors(state([0, 0, 0, 179 * DEG]), ref([0, 0, 0, -179 * DEG]))
    assert e1[3] == pytest.approx(-2 * DEG)


def test_at_heading_0_north_error_is_surge() -> None:
    e1, _, _ = axis_errors(state([1.0, 0.0, 0.0, 0.0]), ref([0.0, 0.0, 0.0, 0.0]))
    assert e1 == pytest.approx([1.0, 0.0, 0.0, 0.0])


def test_at_heading_90_east_error_is_surge_and_north_error_is_sway() -> None:
    """Facing east, body x points east and body y (starboard) points south."""
    psi = 90 * DEG
    e1, _, _ = axis_errors(state([0.0, 1.0, 0.0, psi]), ref([0.0, 0.0, 0.0, psi]))
    assert e1 == pytest.approx([1.0, 0.0, 0.0, 0.0], abs=1e-12)
    # 1 m north of the target = 1 m to port = -1 m along body y
    e1, _, _ = axis_errors(state([1.0, 0.0, 0.0, psi]), ref([0.0, 0.0, 0.0, psi]))
    assert e1 == pytest.approx([0.0, -1.0, 0.0, 0.0], abs=1e-12)


def test_heading_30_hand_rotation() -> None:
    psi = 30 * DEG
    e1, _, _ = axis_errors(state([2.0, 1.0, 1.5, psi]), ref([1.0, -1.0, 1.0, 0.0]))
    # dn = 1, de = 2: x = cos30 + 2 sin30 = 1.8660254, y = -sin30 + 2 cos30 = 1.2320508
    assert e1 == pytest.approx([1.8660254, 1.2320508, 0.5, 30 * DEG])


def test_desired_velocity_and_acceleration_rotate_into_body() -> None:
    psi = 90 * DEG
    e2, acc = axis_errors(
        state([0, 0, 0, psi], [0.3, 0.0, 0.1, 0.2]),
        ref([0, 0, 0, psi], velocity=[0.0, 0.3, 0.05, 0.1], acc=[0.2, 0.0, -0.1, 0.4]),
    )[1:]
    # desired east 0.3 m/s is surge 0.3 m/s facing east
    assert e2 == pytest.approx([0.0, 0.0, 0.05, 0.1], abs=1e-12)
    # desired north acceleration 0.2 is -0.2 along body y facing east
    assert acc == pytest.approx([0.0, -0.2, -0.1, 0.4], abs=1e-12)


def test_batch_of_headings() -> None:
    headings = np.array([0.0, 90 * DEG, 180 * DEG, -90 * DEG])
    position = np.zeros((4, 4))
    position[:, 0] = 1.0  # 1 m north of the target
    position[:, 3] = headings
    e1, _, _ = axis_errors(AxisState(position, np.zeros((4, 4))), AxisReference(*(np.zeros((4, 4)),) * 3))
    assert e1.shape == (4, 4)
    assert e1[:, 0] == pytest.approx([1.0, 0.0, -1.0, 0.0], abs=1e-12)
    assert e1[:, 1] == pytest.approx([0.0, -1.0, 0.0, 1.0], abs=1e-12)
    assert e1[:, 3] == pytest.approx(headings)


def test_nested_batch_and_one_reference_for_many_vehicles() -> None:
    rng = np.random.default_rng(4)
    position = rng.normal(size=(2, 3, 4))
    velocity = rng.normal(size=(2, 3, 4))
    ref = AxisReference(rng.normal(size=4), rng.normal(size=4), rng.normal(size=4))
    e1, e2, acc = axis_errors(AxisState(position, velocity), ref)
    assert e1.shape == e2.shape == acc.shape == (2, 3, 4)
    one = axis_errors(AxisState(position[1, 2], velocity[1, 2]), ref)
    for batch, single in zip((e1, e2, acc), one, strict=True):
        assert batch[1, 2] == pytest.approx(single)
