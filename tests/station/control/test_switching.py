"""Switching functions of the reaching law: sign, sat and tanh boundary layers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from station.control.switching import AxisSwitching, sat_switch, sign_switch, tanh_switch


def test_sign() -> None:
    assert sign_switch(np.array([-2.0, 0.0, 1e-9]), 1.0).tolist() == [-1.0, 0.0, 1.0]


def test_sat_is_linear_inside_the_layer() -> None:
    assert sat_switch(np.array([0.05, -0.05, 1.0, -3.0]), 0.1) == pytest.approx([0.5, -0.5, 1.0, -1.0])


def test_tanh() -> None:
    assert tanh_switch(np.array([0.1, -0.2]), 0.1) == pytest.approx([math.tanh(1.0), math.tanh(-2.0)])


def test_per_axis_kinds() -> None:
    switch = AxisSwitching(kinds=("sign", "sat", "tanh", "sat"), phi=np.array([1.0, 0.5, 0.2, 2.0]))
    out = switch(np.array([-0.3, 0.25, 0.1, 10.0]))
    assert out == pytest.approx([-1.0, 0.5, math.tanh(0.5), 1.0])
    batch = switch(np.array([[-0.3, 0.25, 0.1, 10.0], [0.3, -1.0, -0.1, -1.0]]))
    assert batch[1] == pytest.approx([1.0, -1.0, math.tanh(-0.5), -0.5])


def test_uniform() -> None:
    switch = AxisSwitching.uniform("sat", 0.2)
    assert switch(np.array([0.1, 0.2, -0.04, 1.0])) == pytest.approx([0.5, 1.0, -0.2, 1.0])


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="bang"):
        AxisSwitching(kinds=("sign", "bang", "sat", "sat"), phi=np.ones(4))
    with pytest.raises(ValueError, match="phi"):
        AxisSwitching(kinds=("sat",) * 4, phi=np.array([1.0, 0.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="phi"):
        AxisSwitching(kinds=("sat",) * 4, phi=np.ones(3))
