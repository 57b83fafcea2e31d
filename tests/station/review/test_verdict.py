"""Better / equal / worse from paired runs."""

from __future__ import annotations

import numpy as np
import pytest

from station.review.verdict import paired_verdict


def test_single_run_uses_the_tolerance() -> None:
    assert paired_verdict(np.array([1.0]), np.array([2.0])).word == "better"
    assert paired_verdict(np.array([2.0]), np.array([1.0])).word == "worse"
    assert paired_verdict(np.array([1.03]), np.array([1.0])).word == "equal"  # within 5 %
    assert paired_verdict(np.array([0.3]), np.array([0.0]), abs_tol=0.5).word == "equal"
    v = paired_verdict(np.array([1.0]), np.array([2.0]))
    assert v.p is None and v.pairs == 1 and v.diff == -1.0
    assert "better (1 vs 2)" == v.text()


def test_paired_runs_need_significance() -> None:
    rng = np.random.default_rng(0)
    b = rng.uniform(1.0, 2.0, 200)
    clearly_lower = b * 0.8 + rng.normal(0, 0.01, 200)
    v = paired_verdict(clearly_lower, b)
    assert v.word == "better" and v.p is not None and v.p < 1e-6 and v.pairs == 200
    noise = b + rng.normal(0, 0.2, 200)
    assert paired_verdict(noise, b).word == "equal"
    assert paired_verdict(b * 1.3, b).word == "worse"
    assert paired_verdict(b, b).word == "equal"


def test_nan_runs_are_left_out() -> None:
    a = np.r_[np.ones(12), np.nan, 1.0]
    b = np.r_[np.full(12, 2.0), 2.0, np.nan]
    v = paired_verdict(a, b)
    assert v.pairs == 12 and v.word == "better"
    few = paired_verdict(np.r_[1.0, 1.0, np.full(30, np.nan)], np.full(32, 2.0))
    assert few.word == "n/a" and few.pairs == 2 and few.text() == "n/a (2 pairs)"
    assert paired_verdict(np.array([np.nan]), np.array([1.0])).word == "n/a"
    with pytest.raises(ValueError, match="same runs"):
        paired_verdict(np.ones(3), np.ones(4))
