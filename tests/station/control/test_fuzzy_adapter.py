"""Fuzzy gain adapter: Table 1 of the paper cell by cell, interpolation, bounds, symmetry."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.control.fuzzy import adapt_gain, memberships, normalise

CENTRES = [-1.0, -0.5, 0.0, 0.5, 1.0]
S, M, L = 0.0, 0.5, 1.0
# Table 1, rows e = NB..PB, columns de = NB..PB, written out by hand
TABLE = [
    [L, L, L, M, S],
    [L, L, M, S, M],
    [L, M, S, M, L],
    [M, S, M, L, L],
    [S, M, L, L, L],
]
CELLS = [(i, j) for i in range(5) for j in range(5)]


@pytest.mark.parametrize(("row", "col"), CELLS, ids=[f"e{i}-de{j}" for i, j in CELLS])
def test_each_rule_cell_at_its_centre(row: int, col: int) -> None:
    assert float(adapt_gain(CENTRES[row], CENTRES[col])) == pytest.approx(TABLE[row][col], abs=1e-12)


def test_whole_table_in_one_vectorised_call() -> None:
    e, de = np.meshgrid(CENTRES, CENTRES, indexing="ij")
    assert adapt_gain(e, de) == pytest.approx(np.array(TABLE), abs=1e-12)


def test_between_cells_is_the_centre_average() -> None:
    # e = 0.25 is half ZE, half PS; de = 0 is ZE: 0.5 * S + 0.5 * M
    assert float(adapt_gain(0.25, 0.0)) == pytest.approx(0.25)
    # four rules at 0.25 each: ZE/ZE S, ZE/PS M, PS/ZE M, PS/PS L
    assert float(adapt_gain(0.25, 0.25)) == pytest.approx(0.5)
    # e = -0.75 half NB half NS, de = 1 PB: 0.5 * S + 0.5 * M
    assert float(adapt_gain(-0.75, 1.0)) == pytest.approx(0.25)
    # e = 0.1 (0.8 ZE, 0.2 PS), de = -0.5 NS: 0.8 * M + 0.2 * S
    assert float(adapt_gain(0.1, -0.5)) == pytest.approx(0.4)


def test_inputs_saturate() -> None:
    assert float(adapt_gain(7.0, -3.0)) == pytest.approx(0.0)  # PB/NB = S
    assert float(adapt_gain(-1e300, -1e300)) == pytest.approx(1.0)  # NB/NB = L


def test_normalise_is_a_sloped_saturation() -> None:
    assert normalise(np.array([0.1, -0.3, 2.0, -5.0]), np.array([2.0, 2.0, 1.0, 0.1])) == pytest.approx(
        [0.2, -0.6, 1.0, -0.5]
    )


finite_or_huge = st.floats(allow_nan=False, allow_infinity=True)


@settings(max_examples=200, deadline=None)
@given(finite_or_huge, finite_or_huge)
def test_output_bounded_for_any_input(e: float, de: float) -> None:
    k = float(adapt_gain(e, de))
    assert 0.0 <= k <= 1.0


@settings(max_examples=100, deadline=None)
@given(st.floats(-2, 2), st.floats(-2, 2))
def test_table_is_point_symmetric(e: float, de: float) -> None:
    """Table 1 reads the same after negating both inputs (NB<->PB, NS<->PS)."""
    assert float(adapt_gain(e, de)) == pytest.approx(float(adapt_gain(-e, -de)), abs=1e-12)


def test_batch_shape_is_kept() -> None:
    rng = np.random.default_rng(3)
    e = rng.uniform(-2, 2, size=(100, 4))
    de = rng.uniform(-2, 2, size=(100, 4))
    k = adapt_gain(e, de)
    assert k.shape == (100, 4)
    assert float(k[17, 2]) == pytest.approx(float(adapt_gain(e[17, 2], de[17, 2])))


def test_closed_form_equals_the_25_rule_definition() -> None:
    """Product inference over all 25 rules with the explicit memberships, centre average."""
    rng = np.random.default_rng(11)
    e = rng.uniform(-1.3, 1.3, size=500)
    de = rng.uniform(-1.3, 1.3, size=500)
    mu_e = memberships(np.clip(e, -1, 1))
    mu_de = memberships(np.clip(de, -1, 1))
    weights = mu_e[:, :, None] * mu_de[:, None, :]  # (500, 5, 5)
    expected = (weights * np.array(TABLE)).sum(axis=(1, 2)) / weights.sum(axis=(1, 2))
    assert adapt_gain(e, de) == pytest.approx(expected, abs=1e-12)


def test_memberships_hand_values() -> None:
    assert memberships(np.array(0.3)) == pytest.approx([0.0, 0.0, 0.4, 0.6, 0.0])
    assert memberships(np.array(-1.0)) == pytest.approx([1.0, 0.0, 0.0, 0.0, 0.0])


def test_nan_propagates_without_a_crash() -> None:
    k = adapt_gain(np.array([np.nan, 0.0]), np.array([0.0, np.nan]))
    assert np.isnan(k).all()
