"""Better, equal or worse: paired comparison of one metric between two controllers.

Both controllers fly the same vehicles (same parameters, current and sensor noise), so the
runs pair up. For every metric here lower is better.

- One run (nominal): the difference d = a - b decides, unless |d| is within the tolerance
  max(rel_tol |b|, abs_tol), which is "equal".
- Many runs: the median of the paired differences decides, and only when the Wilcoxon
  signed-rank test (``scipy.stats.wilcoxon``) rejects "no difference" at ``alpha`` and the
  median difference is beyond the tolerance around the median of |b|; otherwise "equal".
  Runs where either value is NaN (a step that never settled) are left out of the pairs;
  with fewer than MIN_PAIRS pairs left the verdict is "n/a".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

REL_TOL = 0.05
ALPHA = 0.01
MIN_PAIRS = 10  # fewer finite pairs than this out of many runs (a step that rarely settles): n/a
ABS_TOL: dict[str, float] = {
    "overshoot_pct": 0.5,  # percentage points
    "rise_time_s": 0.1,  # five ticks at 50 Hz
    "settling_time_s": 0.1,
    "steady_state_error": 0.002,  # m or rad
    "chatter_tv_per_s": 0.005,
    "chatter_hf_share": 0.005,
    "saturation_fraction": 0.005,
}


@dataclass(frozen=True, slots=True)
class Verdict:
    """word: "better" | "equal" | "worse" (a against b) | "n/a" (no finite pairs, or too few).
    a, b: medians over the pairs; diff: median of a - b; p: Wilcoxon p-value (None for
    one run); pairs: number of finite pairs."""

    word: str
    a: float
    b: float
    diff: float
    p: float | None
    pairs: int

    def text(self) -> str:
        if self.word == "n/a":
            return f"n/a ({self.pairs} pair{'s' if self.pairs != 1 else ''})" if self.pairs else "n/a"
        detail = f"{self.a:.3g} vs {self.b:.3g}"
        if self.p is not None:
            detail += f", p={self.p:.1g}"
        return f"{self.word} ({detail})"


def paired_verdict(a: np.ndarray, b: np.ndarray, abs_tol: float = 0.0, rel_tol: float = REL_TOL, alpha: float = ALPHA) -> Verdict:
    """``a`` against ``b``, per-run values of one metric on the same runs (lower is better)."""
    a = np.atleast_1d(np.asarray(a, dtype=float))
    b = np.atleast_1d(np.asarray(b, dtype=float))
    if a.shape != b.shape:
        raise ValueError(f"paired values have shapes {a.shape} and {b.shape}: expected the same runs")
    keep = np.isfinite(a) & np.isfinite(b)
    runs = a.size
    a, b = a[keep], b[keep]
    if a.size == 0 or (runs > 1 and a.size < MIN_PAIRS):
        return Verdict("n/a", math.nan, math.nan, math.nan, None, int(a.size))
    d = a - b
    diff = float(np.median(d))
    tolerance = max(rel_tol * float(np.median(np.abs(b))), abs_tol)
    p: float | None = None
    if a.size > 1:
        p = 1.0 if not np.any(d != 0) else float(stats.wilcoxon(d).pvalue)
    if abs(diff) <= tolerance or (p is not None and p >= alpha):
        word = "equal"
    else:
        word = "better" if diff < 0 else "worse"
    return Verdict(word, float(np.median(a)), float(np.median(b)), diff, p, int(a.size))
