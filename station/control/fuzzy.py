"""The fuzzy gain adapter of the reaching law (paper section 4, Table 1; docs/design.md section 1).

Two inputs, the axis's position error e and its rate de/dt, each normalised to [-1, 1] by a
saturation with a configurable slope; one output k_norm in [0, 1].

- Input sets NB NS ZE PS PB: triangles centred -1, -0.5, 0, 0.5, 1 with half-width 0.5; the
  end sets are shoulders (inputs are saturated to [-1, 1], so NB is 1 at -1 and PB at 1).
- Output sets S M L: singletons at 0, 0.5, 1 (the centres used by centre-average).
- Singleton fuzzification, product inference, centre-average defuzzification:
  k_norm = sum_ij mu_i(e) mu_j(de) c_ij / sum_ij mu_i(e) mu_j(de).

The paper shows the shapes only as figures and gives no numbers: the centres, widths and
output centres here are our choice.

Evaluation. The input sets form a partition of unity on [-1, 1]: at any input exactly two
neighbouring sets i, i+1 are active, with degrees 1 - t and t, and all degrees sum to 1. So
the product weights of the 25 rules are zero except for four, (1 - t_e)(1 - t_de),
t_e (1 - t_de), (1 - t_e) t_de and t_e t_de, they sum to 1 (the centre-average denominator),
and the centre average is the bilinear interpolation of the rule table at (t_e, t_de).
:func:`adapt_saturated_gain` computes exactly that, four table look-ups per evaluation,
vectorised over any leading shape, with no Python loop over rules; :func:`memberships` and
the tests keep the 25-rule definition beside it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SET_NAMES = ("NB", "NS", "ZE", "PS", "PB")
INPUT_CENTRES = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])
HALF_WIDTH = 0.5
OUTPUT_CENTRES = {"S": 0.0, "M": 0.5, "L": 1.0}

# Table 1 of the paper: rows e, columns de/dt, in SET_NAMES order.
RULE_TABLE = (
    ("L", "L", "L", "M", "S"),  # e = NB
    ("L", "L", "M", "S", "M"),  # e = NS
    ("L", "M", "S", "M", "L"),  # e = ZE
    ("M", "S", "M", "L", "L"),  # e = PS
    ("S", "M", "L", "L", "L"),  # e = PB
)
RULE_CENTRES = np.array([[OUTPUT_CENTRES[label] for label in row] for row in RULE_TABLE])
RULE_CENTRES.flags.writeable = False


_SCALED_CENTRES = INPUT_CENTRES / HALF_WIDTH


def _saturate(x: np.ndarray | float) -> np.ndarray:
    # np.minimum(np.maximum(..)) rather than np.clip: the same result, a third of the cost
    return np.minimum(np.maximum(x, -1.0), 1.0)


def normalise(x: np.ndarray | float, slope: np.ndarray | float) -> np.ndarray:
    """Saturation with a linear region: clip(slope * x, -1, 1). slope > 0, per axis (..., 4)."""
    return _saturate(np.multiply(slope, x))


def memberships(x: np.ndarray) -> np.ndarray:
    """Degrees of NB..PB for inputs already in [-1, 1]: shape (..., 5).

    mu_j(x) = max(0, 1 - |x - c_j| / half_width)."""
    scaled = np.asarray(x, dtype=float)[..., np.newaxis] / HALF_WIDTH
    return np.maximum(1.0 - np.abs(scaled - _SCALED_CENTRES), 0.0)


RULE_CENTRES_FLAT = RULE_CENTRES.ravel()  # index 5 i + j for row e = i, column de = j
_N_SETS = len(SET_NAMES)
# the closed form below needs evenly spaced centres, one half-width apart (a partition of unity)
assert np.allclose(np.diff(INPUT_CENTRES), HALF_WIDTH)


def adapt_gain(e_norm: np.ndarray | float, de_norm: np.ndarray | float) -> np.ndarray:
    """k_norm in [0, 1] from normalised error and error rate (any matching shapes).

    Inputs are saturated to [-1, 1] first, so any finite or infinite value is accepted; NaN
    propagates to the output.
    """
    return adapt_saturated_gain(_saturate(e_norm), _saturate(de_norm))


def _grid(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower active set index (0..3) and the upper set's degree t in [0, 1] for x in [-1, 1]."""
    position = (np.asarray(x, dtype=float) - INPUT_CENTRES[0]) / HALF_WIDTH  # centres at 0..4
    # fmax maps NaN to 0 for the index only; the NaN stays in t and reaches the output
    lower = np.minimum(np.fmax(position, 0.0).astype(np.intp), _N_SETS - 2)
    return lower, position - lower


_RULES_LIST: list[float] = RULE_CENTRES_FLAT.tolist()
_C0 = float(INPUT_CENTRES[0])
_SMALL = 8  # one vehicle's 4 axes: plain floats (a numpy call on 4 elements costs more than the arithmetic)


def _adapt_floats(e_norm: np.ndarray, de_norm: np.ndarray) -> np.ndarray:
    """:func:`adapt_saturated_gain` of a few values in Python floats: the same IEEE operations
    in the same order as the array form, so the same bits (tests/station/control)."""
    return np.array(adapt_saturated_floats(e_norm.tolist(), de_norm.tolist()))


def adapt_saturated_floats(e_norm: Sequence[float], de_norm: Sequence[float]) -> list[float]:
    """:func:`adapt_saturated_gain` of float sequences (inputs within [-1, 1]), a list."""
    rules = _RULES_LIST
    c0, half, top = _C0, HALF_WIDTH, _N_SETS - 2
    out = []
    for e, de in zip(e_norm, de_norm):
        # _grid's cell and offset of e, then of de, in floats (NaN: cell 0, offset NaN)
        position = (e - c0) / half
        i = min(int(position if position > 0.0 else 0.0), top)
        t_e = position - i
        position = (de - c0) / half
        j = min(int(position if position > 0.0 else 0.0), top)
        t_de = position - j
        cell = i * _N_SETS + j
        low = rules[cell]
        low = low + (rules[cell + 1] - low) * t_de
        high = rules[cell + _N_SETS]
        high = high + (rules[cell + _N_SETS + 1] - high) * t_de
        k = low + (high - low) * t_e
        out.append(k if k != k else (0.0 if k < 0.0 else (1.0 if k > 1.0 else k)))  # NaN stays NaN
    return out


def adapt_saturated_gain(e_norm: np.ndarray, de_norm: np.ndarray) -> np.ndarray:
    """:func:`adapt_gain` for inputs already within [-1, 1] (e.g. from :func:`normalise`)."""
    if (type(e_norm) is np.ndarray and type(de_norm) is np.ndarray and e_norm.ndim == 1
            and e_norm.shape == de_norm.shape and e_norm.size <= _SMALL and e_norm.dtype == de_norm.dtype == np.float64):
        return _adapt_floats(e_norm, de_norm)
    i, t_e = _grid(e_norm)
    j, t_de = _grid(de_norm)
    cell = i * _N_SETS + j
    take = RULE_CENTRES_FLAT.take
    # centre average of the four active rules (product weights summing to 1)
    low = take(cell)
    low = low + (take(cell + 1) - low) * t_de  # row i
    high = take(cell + _N_SETS)
    high = high + (take(cell + _N_SETS + 1) - high) * t_de  # row i + 1
    return np.minimum(np.maximum(low + (high - low) * t_e, 0.0), 1.0)
