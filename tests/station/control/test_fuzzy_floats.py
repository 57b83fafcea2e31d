"""The one-vehicle float path of the fuzzy adapter gives the array path's exact bits."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from station.control import fuzzy

unit = st.one_of(st.floats(-1.0, 1.0), st.sampled_from([-1.0, -0.5, -0.0, 0.0, 0.5, 1.0, math.nan, 5e-324]))


def _array_path(e: np.ndarray, de: np.ndarray) -> np.ndarray:
    i, t_e = fuzzy._grid(e)
    j, t_de = fuzzy._grid(de)
    cell = i * 5 + j
    take = fuzzy.RULE_CENTRES_FLAT.take
    low = take(cell)
    low = low + (take(cell + 1) - low) * t_de
    high = take(cell + 5)
    high = high + (take(cell + 6) - high) * t_de
    return np.minimum(np.maximum(low + (high - low) * t_e, 0.0), 1.0)


@settings(max_examples=300, deadline=None)
@given(st.lists(unit, min_size=4, max_size=4), st.lists(unit, min_size=4, max_size=4))
def test_float_path_equals_the_array_path_bit_for_bit(e: list[float], de: list[float]) -> None:
    a, b = np.array(e), np.array(de)
    fast = fuzzy.adapt_saturated_gain(a, b)  # 4 values: the float path
    slow = _array_path(a, b)
    assert fast.dtype == slow.dtype and fast.shape == slow.shape
    assert np.array_equal(fast, slow, equal_nan=True)
    assert np.array_equal(np.signbit(fast), np.signbit(slow))


def test_batches_still_take_the_array_path() -> None:
    e = np.linspace(-1.0, 1.0, 40).reshape(10, 4)
    assert np.array_equal(fuzzy.adapt_saturated_gain(e, e[::-1]), _array_path(e, e[::-1]))
