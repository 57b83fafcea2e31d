"""The issue-14 bench's references do the work they stand for (figures are not asserted)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from station.bench.references import BareChain, bare_chain_us, fossen_simulate
from station.config.vehicle import load_vehicle


@pytest.fixture(scope="module")
def heavy():  # type: ignore[no-untyped-def]
    return load_vehicle("bluerov2_heavy").to_params()


def test_the_bare_chain_is_neutral_on_target_and_pushes_against_an_error(heavy) -> None:
    chain = BareChain(heavy)
    zero = [0.0] * 4
    still = chain.step([0.0, 0.0, 1.0, 0.0], zero, [0.0, 0.0, 1.0, 0.0], zero, zero)
    behind = chain.step([-1.0, 0.0, 1.0, 0.0], zero, [0.0, 0.0, 1.0, 0.0], zero, zero)
    assert len(still) == heavy.n_thrusters and all(1100 <= p <= 1900 for p in still + behind)
    assert still != behind  # a surge error changes the horizontal thrusters' commands
    assert bare_chain_us(heavy, 50).shape == (50,)


def test_the_fossen_style_reference_flies_its_autopilot(heavy) -> None:
    table = fossen_simulate(heavy, 1500)  # 30 s at 50 Hz
    assert table.shape == (1501, 12 + 2 * heavy.n_thrusters)
    depth, heading = table[-1][2], table[-1][5]
    assert depth == pytest.approx(2.0, abs=0.1) and heading == pytest.approx(math.radians(30.0), abs=0.05)
    assert np.all(np.isfinite(table))
