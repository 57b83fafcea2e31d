"""Closed-loop performance metrics: pure functions over sampled signals.

Every function takes a time base ``t_s`` of shape (T,) in seconds, strictly increasing, and
signals with time on axis 0: shape (T, ...) with any trailing shape (axes, vehicles,
thrusters). Results have the trailing shape. Errors are measured minus desired, in the
signal's own SI unit (m or rad). Definitions and sources: ``docs/metrics.md``.

Rise time, settling time and overshoot follow python-control's ``step_info`` conventions
(python-control ``timeresp.step_info``, keyword defaults ``SettlingTimeThreshold=0.02``,
``RiseTimeLimits=(0.1, 0.9)``), re-implemented here over a leading time axis and any batch
shape; where python-control would raise (a response that never reaches a threshold) the
result is NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class StepInfo:
    """Step-response characteristics, each with the trailing shape of the response.

    Times are seconds after the step (the first sample of the window). NaN where a value
    does not exist (no step, a threshold never reached, never settled).
    rise_time_s: time from ``rise_limits[0]`` to ``rise_limits[1]`` of ``yfinal``.
    settling_time_s: first time after which |y/yfinal - 1| stays below the threshold.
    overshoot_pct: peak beyond |yfinal| in per cent of |yfinal| (0 when it never passes).
    undershoot_pct: the largest excursion of opposite sign to yfinal, per cent of |yfinal|.
    peak: largest |y|; peak_time_s: when it first occurs.
    """

    rise_time_s: np.ndarray
    settling_time_s: np.ndarray
    overshoot_pct: np.ndarray
    undershoot_pct: np.ndarray
    peak: np.ndarray
    peak_time_s: np.ndarray


def _check_time(t_s: np.ndarray, y: np.ndarray) -> np.ndarray:
    t_s = np.asarray(t_s, dtype=float)
    if t_s.ndim != 1 or t_s.shape[0] != np.shape(y)[0]:
        raise ValueError(
            f"time base has shape {t_s.shape}: expected (T,) matching the signal's first axis "
            f"of length {np.shape(y)[0] if np.ndim(y) else 'scalar'}"
        )
    if t_s.shape[0] < 2:
        raise ValueError(f"time base has {t_s.shape[0]} samples: expected at least 2")
    if not np.all(np.diff(t_s) > 0):
        raise ValueError("time base is not strictly increasing")
    return t_s


def _expand(t_s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``t_s`` reshaped to broadcast against ``y`` along axis 0."""
    return t_s.reshape((-1,) + (1,) * (np.ndim(y) - 1))


def integral(t_s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal integral of ``y`` over ``t_s`` along axis 0 (unit of y times seconds)."""
    y = np.asarray(y, dtype=float)
    t_s = _check_time(t_s, y)
    return np.asarray(np.trapezoid(y, t_s, axis=0))


def iae(t_s: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of the absolute error, int |e| dt (m s or rad s)."""
    return integral(t_s, np.abs(e))


def ise(t_s: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of the squared error, int e^2 dt (m^2 s or rad^2 s)."""
    return integral(t_s, np.square(e))


def itae(t_s: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Integral of time-weighted absolute error, int (t - t0) |e| dt, t0 = ``t_s[0]``."""
    t_s = _check_time(t_s, e)
    return integral(t_s, _expand(t_s - t_s[0], e) * np.abs(e))


def control_effort(t_s: np.ndarray, force: np.ndarray) -> np.ndarray:
    """Integral of the squared generalised force, int F^2 dt (N^2 s or N^2 m^2 s)."""
    return integral(t_s, np.square(force))


def steady_state_error(t_s: np.ndarray, e: np.ndarray, window_s: float) -> np.ndarray:
    """|mean(e)| over the last ``window_s`` seconds (the whole signal if it is shorter)."""
    if not window_s > 0:
        raise ValueError(f"steady-state window = {window_s!r} s: expected a positive number")
    e = np.asarray(e, dtype=float)
    t_s = _check_time(t_s, e)
    tail = t_s >= t_s[-1] - window_s
    return np.abs(e[tail].mean(axis=0))


def total_variation_rate(t_s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Total variation per second, sum |c[k+1] - c[k]| / (t[-1] - t[0]) (unit of c per s)."""
    c = np.asarray(c, dtype=float)
    t_s = _check_time(t_s, c)
    return np.abs(np.diff(c, axis=0)).sum(axis=0) / (t_s[-1] - t_s[0])


def dead_zone(c: np.ndarray, edge: float) -> np.ndarray:
    """The thrust-producing part of a normalised command: c - edge sgn(c) beyond the dead
    band |c| <= edge, 0 inside it (same shape, unit of c)."""
    c = np.asarray(c, dtype=float)
    return np.sign(c) * np.maximum(np.abs(c) - edge, 0.0)


def neutral_crossing_rate(t_s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Flips of a command across neutral per second: consecutive non-zero samples (zeros are
    skipped, so forward -> 0 -> reverse counts once) of opposite sign, over the duration."""
    c = np.asarray(c, dtype=float)
    t_s = _check_time(t_s, c)
    sign = np.sign(c)
    # carry the last non-zero sign forward through zeros (vectorised forward fill)
    index = np.where(sign != 0, np.arange(sign.shape[0]).reshape((-1,) + (1,) * (sign.ndim - 1)), 0)
    index = np.maximum.accumulate(index, axis=0)
    held = np.take_along_axis(sign, index, axis=0)
    flips = (held[1:] * held[:-1] < 0).sum(axis=0)
    return np.asarray(flips / (t_s[-1] - t_s[0]))


def peak_to_peak(t_s: np.ndarray, e: np.ndarray, window_s: float) -> np.ndarray:
    """max(e) - min(e) over the last ``window_s`` seconds: the amplitude of a limit cycle
    (or of the noise) once the run should have settled (unit of e)."""
    if not window_s > 0:
        raise ValueError(f"window = {window_s!r} s: expected a positive number")
    e = np.asarray(e, dtype=float)
    t_s = _check_time(t_s, e)
    tail = e[t_s >= t_s[-1] - window_s]
    return np.asarray(tail.max(axis=0) - tail.min(axis=0))


def sample_rate_hz(t_s: np.ndarray) -> float:
    """Sample rate of a (nearly) uniform time base: 1 / median step."""
    t_s = np.asarray(t_s, dtype=float)
    return float(1.0 / np.median(np.diff(t_s)))


def high_frequency_share(t_s: np.ndarray, c: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Share of the signal's power above ``cutoff_hz``, in [0, 1].

    The one-sided periodogram of each signal (mean removed, boxcar window: what
    ``scipy.signal.periodogram(c, fs, detrend="constant")`` returns, computed here with one
    real FFT along the time axis); power in the bins above the cutoff over the power in all
    bins above 0 Hz. A constant signal has no power and gives 0. Assumes uniform sampling
    (the median step).
    """
    c = np.asarray(c, dtype=float)
    t_s = _check_time(t_s, c)
    fs = sample_rate_hz(t_s)
    if not 0 < cutoff_hz < fs / 2:
        raise ValueError(f"cutoff = {cutoff_hz!r} Hz: expected between 0 and the Nyquist {fs / 2:g} Hz")
    n = c.shape[0]
    spectrum = np.fft.rfft(c - c.mean(axis=0), axis=0)
    power = spectrum.real**2 + spectrum.imag**2
    freq = np.fft.rfftfreq(n, 1.0 / fs)
    weight = np.where((freq > 0) & ~((n % 2 == 0) & (np.arange(freq.size) == freq.size - 1)), 2.0, 1.0)
    power *= _expand(weight, power)
    total = power[freq > 0].sum(axis=0)
    high = power[freq > cutoff_hz * (1.0 + 1e-9)].sum(axis=0)  # a bin on the cutoff is below it
    share = np.where(total > 0, high / np.where(total > 0, total, 1.0), 0.0)
    return np.asarray(share)


def time_true(t_s: np.ndarray, flag: np.ndarray) -> np.ndarray:
    """Seconds for which ``flag`` holds, each sample held until the next (zero-order hold)."""
    flag = np.asarray(flag, dtype=bool)
    t_s = _check_time(t_s, flag)
    dt = _expand(np.diff(t_s), flag)
    return np.asarray((flag[:-1] * dt).sum(axis=0))


def _first_index(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index of the first True along axis 0 and whether there is one."""
    return np.asarray(np.argmax(mask, axis=0)), np.asarray(mask.any(axis=0))


def step_info(
    t_s: np.ndarray,
    y: np.ndarray,
    yfinal: np.ndarray | float,
    *,
    settling_threshold: float = 0.02,
    rise_limits: tuple[float, float] = (0.1, 0.9),
) -> StepInfo:
    """Step-response characteristics of ``y`` (shape (T, ...)) towards ``yfinal``.

    ``y`` is the response measured from its value before the step (it starts near 0) and
    ``t_s[0]`` is the time of the step; ``yfinal`` (trailing shape, broadcastable) is the
    steady-state value the step asks for. python-control ``step_info`` conventions:
    rise time from 10 % to 90 % of yfinal (first samples with sgn(yf)(y - l yf) >= 0);
    settling time = time of the first sample after the last one with
    |y/yf - 1| >= threshold; overshoot = 100 (max(sgn(yf) y) - |yf|) / |yf| when positive.
    Entries with yfinal = 0 or non-finite are NaN.
    """
    y = np.asarray(y, dtype=float)
    t_s = _check_time(t_s, y)
    lo, hi = rise_limits
    if not 0 <= lo < hi <= 1:
        raise ValueError(f"rise limits = {rise_limits!r}: expected 0 <= low < high <= 1")
    if not 0 < settling_threshold < 1:
        raise ValueError(f"settling threshold = {settling_threshold!r}: expected in (0, 1)")
    yf = np.broadcast_to(np.asarray(yfinal, dtype=float), y.shape[1:])
    valid = np.isfinite(yf) & (yf != 0)
    yf_safe = np.where(valid, yf, 1.0)
    sgn = np.sign(yf_safe)
    rel_t = t_s - t_s[0]
    nan = np.full(y.shape[1:], np.nan)

    # rise time (10-90 %)
    i_lo, has_lo = _first_index(sgn * (y - lo * yf_safe) >= 0)
    i_hi, has_hi = _first_index(sgn * (y - hi * yf_safe) >= 0)
    rise = np.where(valid & has_lo & has_hi, rel_t[i_hi] - rel_t[i_lo], nan)

    # settling time (2 %): first sample after the last one outside the band
    outside = np.abs(y / yf_safe - 1.0) >= settling_threshold
    n = y.shape[0]
    last_out = n - 1 - np.argmax(outside[::-1], axis=0)
    settled = np.where(outside.any(axis=0), last_out + 1, 0)
    settle = np.where(valid & (settled < n), rel_t[np.minimum(settled, n - 1)], nan)

    # overshoot and undershoot
    dy_os = np.abs((sgn * y).max(axis=0)) - np.abs(yf_safe)
    overshoot = np.where(valid, np.where(dy_os > 0, np.abs(100.0 * dy_os / yf_safe), 0.0), nan)
    y_us = np.take_along_axis(y, np.argmin(sgn * y, axis=0)[None], axis=0)[0]
    undershoot = np.where(valid, np.where(sgn * y_us < 0, -100.0 * y_us / yf_safe, 0.0), nan)

    # peak
    i_peak = np.argmax(np.abs(y), axis=0)
    peak = np.where(valid, np.abs(np.take_along_axis(y, i_peak[None], axis=0)[0]), nan)
    peak_time = np.where(valid, rel_t[i_peak], nan)
    return StepInfo(rise, settle, overshoot, undershoot, peak, peak_time)


def swings(t_s: np.ndarray, e: np.ndarray, window_s: float) -> np.ndarray:
    """How many times e, over the last ``window_s`` seconds and less its mean there, passes
    from above +h to below -h or back, h a quarter of its peak-to-peak there (count, shape of
    e without time). A monotone creep through the window swings once (or not at all); an
    oscillation of one period or more at least twice. The band h keeps noise around the mean
    from counting. The mean is the only trend taken out: a cycle riding a drift larger than
    its own peak-to-peak over the window counts as one swing, like a creep."""
    if not window_s > 0:
        raise ValueError(f"window = {window_s!r} s: expected a positive number")
    e = np.asarray(e, dtype=float)
    t_s = _check_time(t_s, e)
    tail = e[t_s >= t_s[-1] - window_s]
    centred = tail - tail.mean(axis=0)
    h = (tail.max(axis=0) - tail.min(axis=0)) / 4.0
    side = np.where(centred > h, 1, np.where(centred < -h, -1, 0))
    last = np.zeros(side.shape[1:], dtype=int)
    count = np.zeros(side.shape[1:])
    for now in side:
        count += (now != 0) & (last != 0) & (now != last)
        last = np.where(now != 0, now, last)
    return count
