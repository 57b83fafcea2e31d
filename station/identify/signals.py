"""Irregular samples onto a uniform analysis grid, and smoothed derivatives on it.

Pure functions. The grid keeps the log's own times (its origin is the first command);
a grid point is valid for a signal only when samples exist close enough on both sides
(``max_gap_s``): across a dropped DVL burst or a gap in the log the signal is not
invented, the point is masked. Derivatives are Savitzky-Golay (scipy.signal.savgol_filter)
over each run of consecutive valid points; the half-window at each end of a run is masked
too (the fitted polynomial is extrapolating there).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

from station.identify.data import Series


def grid(t_start_s: float, t_end_s: float, dt_s: float) -> np.ndarray:
    """Uniform times from ``t_start_s`` to ``t_end_s`` (inclusive when it falls on the grid)."""
    n = int(np.floor((t_end_s - t_start_s) / dt_s + 1e-9)) + 1
    return t_start_s + dt_s * np.arange(max(n, 0))


def resample(series: Series, t_s: np.ndarray, max_gap_s: float, column: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of one column of ``series`` at ``t_s``, and the validity mask:
    True where the samples before and after are at most ``max_gap_s`` apart."""
    values = series.values if column is None else series.values[:, column]
    ts = series.t_s
    if len(ts) < 2:
        return np.full(t_s.shape, np.nan), np.zeros(t_s.shape, dtype=bool)
    out = np.interp(t_s, ts, values)
    after = np.searchsorted(ts, t_s, side="left")
    inside = (after > 0) & (after < len(ts))
    idx = np.clip(after, 1, len(ts) - 1)
    span = ts[idx] - ts[idx - 1]
    exact = np.isclose(ts[np.clip(after, 0, len(ts) - 1)], t_s, rtol=0.0, atol=1e-9)
    valid = (inside & (span <= max_gap_s)) | exact
    return np.where(valid, out, np.nan), valid


def runs(mask: np.ndarray) -> list[slice]:
    """Slices of consecutive True values of ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [slice(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]


def savgol_runs(
    x: np.ndarray, mask: np.ndarray, window: int, order: int, derivs: tuple[int, ...], dt_s: float
) -> tuple[list[np.ndarray], np.ndarray]:
    """Savitzky-Golay smoothing/derivatives of ``x`` over each valid run.

    Returns one array per entry of ``derivs`` (NaN outside the valid runs) and the mask of
    points whose value can be trusted (valid runs of at least ``window`` points, minus
    half a window at each end).
    """
    window = window if window % 2 == 1 else window + 1
    half = window // 2
    outs = [np.full(x.shape, np.nan) for _ in derivs]
    good = np.zeros(x.shape, dtype=bool)
    for run in runs(mask):
        if run.stop - run.start < window + 2 * half:
            continue
        seg = x[run]
        for out, d in zip(outs, derivs):
            out[run] = savgol_filter(seg, window, order, deriv=d, delta=dt_s, mode="interp")
        good[run.start + half : run.stop - half] = True
    return outs, good


def unwrap(series: Series, column: int) -> Series:
    """A copy of ``series`` with one angle column unwrapped (continuous through +-pi)."""
    values = np.array(series.values, dtype=float, copy=True)
    if len(values):
        values[:, column] = np.unwrap(values[:, column])
    return Series(series.t_s, values)
