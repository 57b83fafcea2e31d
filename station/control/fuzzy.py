"""The fuzzy gain adapter of the reaching law (paper section 4, Table 1; DESIGN.md section 1).

Two inputs, the axis's position error e and its rate de/dt, each normalised to [-1, 1] by a
saturation with a configurable slope; one output k_norm in [0, 1].

- Input sets NB NS ZE PS PB: triangles centred -1, -0.5, 0, 0.5, 1 with half-width 0.5; the
  end sets are shoulders (inputs are saturated to [-1, 1], so NB is 1 at -1 and PB at 1).
- Output sets S M L: singletons at 0, 0.5, 1 (the centres used by centre-average).
- Singleton fuzzification, product inference, centre-average defuzzification:
  k_norm = sum_ij mu_i(e) mu_j(de) c_ij / sum_ij mu_i(e) mu_j(de).

The paper shows the shapes only as figures and gives no numbers: the centres, widths and
output centres here are our choice. The rule evaluation is one tensor contraction over the
5 x 5 table, vectorised over any leading shape; no Python loop runs per rule.
"""

from __future__ import annotations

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


def adapt_gain(e_norm: np.ndarray | float, de_norm: np.ndarray | float) -> np.ndarray:
    """k_norm in [0, 1] from normalised error and error rate (any matching shapes).

    Inputs are saturated to [-1, 1] first, so any finite or infinite value is accepted.
    """
    return adapt_saturated_gain(_saturate(e_norm), _saturate(de_norm))


def adapt_saturated_gain(e_norm: np.ndarray, de_norm: np.ndarray) -> np.ndarray:
    """:func:`adapt_gain` for inputs already within [-1, 1] (e.g. from :func:`normalise`)."""
    mu_e = memberships(e_norm)
    mu_de = memberships(de_norm)
    # product inference over all 25 rules: sum_ij mu_e_i c_ij mu_de_j, and its weights
    weighted = ((mu_e @ RULE_CENTRES) * mu_de).sum(axis=-1)
    total = mu_e.sum(axis=-1) * mu_de.sum(axis=-1)
    # centre average; a convex combination of centres in [0, 1], clamped against rounding
    return np.minimum(np.maximum(weighted / total, 0.0), 1.0)
