"""Did the vehicle move the way the file says a thruster pushes? The motor test's verdict.

While one thruster spins with a small positive thrust, the vehicle file predicts the sign of
its body wrench: column i of the allocation matrix, B[:, i] = [e_i; r_i x e_i]. The vehicle's
own measurements show what happened: heading (yaw), roll and pitch angles, depth, and the DVL's
body velocities when it has bottom lock. For each axis the thruster acts on clearly (a force
component of at least ``FORCE_SHARE`` of its thrust, a moment arm of at least ``ARM_M``), the
change over the spin, less the trend of the ``baseline`` just before it (a vehicle still turning
from the previous spin, or sinking), is a vote when it exceeds the axis' threshold and
``NOISE_SIGMAS`` times its own uncertainty: with the file's sign or against it. All votes with
the file: "as the file says"; all against: "opposite"; none, or votes both ways: "unclear" (out
of the water, at the surface, or a thruster that barely moves the vehicle). Pure functions of
the samples.

Why the uncertainty: the change is estimated from measurements, not from reads. The station
reads every 20 ms, but a MAVLink vehicle sends its depth at about 10 Hz with a few millimetres
of noise, so a 0.5 s baseline holds about five independent depths; the trend fitted to them and
extrapolated over a 1 s spin is uncertain by about a centimetre, as much as a corner thruster's
whole heave response and half the 2 cm threshold. Judged against the threshold alone, that
noise voted against the roll and pitch now and then (a vertical thruster "unclear" in one run
of many, more often on a loaded machine). Each signal is therefore taken once per measurement,
at its own time (``Sample.*_time_s``; reads of a made-up or timeless sample count once each),
and the noise is the scatter of the baseline's measurements about their fitted trend.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np

from drivers import Measurement

AS_FILE: Final = "as the file says"
OPPOSITE: Final = "opposite"
UNCLEAR: Final = "unclear"
VerdictName = Literal["as the file says", "opposite", "unclear"]

FORCE_SHARE = 0.3  # |e_j| of the thruster's unit direction
ARM_M = 0.1  # |(r x e)_j| in metres
END_SAMPLES = 3  # the last few samples are averaged against noise
MIN_SPIN_S = 0.5  # shorter spins are not judged: the vehicle has hardly started to move
NOISE_SIGMAS = 3.0  # a change within this many standard deviations of its estimate is no vote


@dataclass(frozen=True, slots=True)
class Sample:
    """What the driver reported when read at station time ``t_s`` (SI units, NED/FRD, s).

    ``*_time_s``: the station time each signal was measured (the driver's
    Measurement.depth_time_s, attitude_time_s, heading_time_s, dvl_time_s); consecutive reads
    of one measurement share it. NaN: unknown, each read counts as its own measurement at
    ``t_s`` (heading_time_s NaN: the heading's is attitude_time_s)."""

    t_s: float
    depth_m: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    yaw_rate_rad_s: float
    u_m_s: float
    v_m_s: float
    depth_time_s: float = math.nan
    attitude_time_s: float = math.nan
    dvl_time_s: float = math.nan
    heading_time_s: float = math.nan

    @staticmethod
    def of(m: Measurement, t_s: float) -> Sample:
        u, v = (m.dvl_velocity_m_s[0], m.dvl_velocity_m_s[1]) if m.dvl_valid else (math.nan, math.nan)
        return Sample(t_s, m.depth_m, m.roll_rad, m.pitch_rad, m.heading_rad, m.yaw_rate_rad_s, u, v,
                      m.depth_time_s, m.attitude_time_s, m.dvl_time_s, m.heading_time_s)


@dataclass(frozen=True, slots=True)
class Axis:
    name: str
    row: int  # in B (X, Y, Z, K, M, N)
    threshold: float
    unit: str
    scale: float  # value * scale in ``unit`` for the evidence
    signal: Callable[[Sample], float]
    words: tuple[str, str]  # what a positive / negative change is called
    measured: Callable[[Sample], float]  # when the signal was measured (s, station clock; NaN: unknown)


def _attitude_time(s: Sample) -> float:
    return s.attitude_time_s


def _heading_time(s: Sample) -> float:
    """A CAN vehicle's heading comes in its own frame (Measurement.heading_time_s)."""
    return s.heading_time_s if math.isfinite(s.heading_time_s) else s.attitude_time_s


AXES = (
    Axis("yaw", 5, math.radians(2.0), "deg", 180.0 / math.pi, lambda s: s.heading_rad, ("to starboard", "to port"),
         _heading_time),
    Axis("roll", 3, math.radians(1.0), "deg", 180.0 / math.pi, lambda s: s.roll_rad,
         ("starboard side down", "port side down"), _attitude_time),
    Axis("pitch", 4, math.radians(1.0), "deg", 180.0 / math.pi, lambda s: s.pitch_rad, ("nose up", "nose down"),
         _attitude_time),
    Axis("heave", 2, 0.02, "m", 1.0, lambda s: s.depth_m, ("down", "up"), lambda s: s.depth_time_s),
    Axis("surge", 0, 0.02, "m/s", 1.0, lambda s: s.u_m_s, ("forward", "aft"), lambda s: s.dvl_time_s),
    Axis("sway", 1, 0.02, "m/s", 1.0, lambda s: s.v_m_s, ("to starboard", "to port"), lambda s: s.dvl_time_s),
)


@dataclass(frozen=True, slots=True)
class Verdict:
    verdict: VerdictName
    evidence: tuple[str, ...]

    @property
    def text(self) -> str:
        return f"{self.verdict} ({'; '.join(self.evidence)})" if self.evidence else self.verdict


def _measurements(signal: Callable[[Sample], float], measured: Callable[[Sample], float],
                  samples: Sequence[Sample]) -> tuple[np.ndarray, np.ndarray]:
    """(times, values) of the distinct measurements among ``samples``, finite only: a sample
    whose measurement time is known and equals the previous one's is a re-read, left out, and
    each kept value is placed at its measurement time (else at its read time)."""
    t: list[float] = []
    y: list[float] = []
    last = math.nan
    for s in samples:
        when = measured(s)
        if math.isfinite(when) and when == last:
            continue
        last = when
        at = when if math.isfinite(when) else s.t_s
        value = signal(s)
        if math.isfinite(at) and math.isfinite(value):
            t.append(at)
            y.append(value)
    return np.array(t, dtype=float), np.array(y, dtype=float)


def _values(axis: Axis, samples: Sequence[Sample]) -> tuple[np.ndarray, np.ndarray]:
    t, y = _measurements(axis.signal, axis.measured, samples)
    if axis.name == "yaw" and len(y):
        y = np.unwrap(y)
    return t, y


@dataclass(frozen=True, slots=True)
class Trend:
    """The baseline's rate (signal unit per second), its standard error, and the scatter of the
    baseline's measurements about the fitted line (signal unit; 0 when too few to tell)."""

    rate: float
    rate_sd: float = 0.0
    noise_sd: float = 0.0
    dof: int = 0  # of noise_sd
    sxx_s2: float = 0.0  # sum of (t - mean t)^2 of a fitted rate (s^2; 0: the rate was not fitted)


def _fit(t: np.ndarray, y: np.ndarray) -> Trend:
    if len(t) < 3 or t[-1] - t[0] < 0.2:
        return Trend(0.0)
    x = t - t.mean()
    rate = float(np.dot(x, y - y.mean()) / np.dot(x, x))
    residual = y - y.mean() - rate * x
    noise = math.sqrt(float(np.dot(residual, residual)) / (len(t) - 2))
    return Trend(rate, noise / math.sqrt(float(np.dot(x, x))), noise, len(t) - 2, float(np.dot(x, x)))


def _trend(axis: Axis, baseline: Sequence[Sample]) -> Trend:
    """The signal's trend before the spin: for yaw the AHRS yaw rate's mean (its noise: the
    heading's scatter about its own fit), else a straight line fitted to the measurements."""
    fitted = _fit(*_values(axis, baseline))
    if axis.name == "yaw":
        _, rates = _measurements(lambda s: s.yaw_rate_rad_s, axis.measured, baseline)
        if len(rates):
            rate_sd = float(np.std(rates, ddof=1) / math.sqrt(len(rates))) if len(rates) > 1 else 0.0
            return Trend(float(np.mean(rates)), rate_sd, fitted.noise_sd, fitted.dof)
    return fitted


@dataclass(frozen=True, slots=True)
class Change:
    """The signal's change over the spin less the baseline's trend, and its standard deviation
    (signal units): the noise of the start and end means and the trend's error over the spin."""

    value: float
    sd: float


def _spin_scatter(t: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    """Sum of squared residuals of the spin's measurements about a parabola (a response to a
    step of thrust starts as one), and its degrees of freedom (0: too few)."""
    if len(t) < 4:
        return 0.0, 0
    x = t - t.mean()
    residual = y - np.polyval(np.polyfit(x, y, 2), x)
    return float(np.dot(residual, residual)), len(t) - 3


def change(axis: Axis, baseline: Sequence[Sample], spin: Sequence[Sample]) -> Change | None:
    """The change over the spin (see Change); None without data. The measurements' noise is
    their scatter about the baseline's line and the spin's parabola, pooled: five baseline
    depths alone under- or overstate it by half."""
    t, y = _values(axis, [*baseline, *spin])
    n_base = len(_values(axis, baseline)[0])
    if n_base == 0 or len(t) - n_base < 2:
        return None
    n_start, n_end = min(END_SAMPLES, n_base), min(END_SAMPLES, len(t) - n_base)
    start_t = float(np.mean(t[n_base - n_start:n_base]))  # the mean's own time, as end_t is
    start = float(np.mean(y[n_base - n_start:n_base]))
    end = float(np.mean(y[-n_end:]))
    end_t = float(np.mean(t[-n_end:]))
    trend = _trend(axis, baseline)
    spin_ssr, spin_dof = _spin_scatter(t[n_base:], y[n_base:])
    dof = trend.dof + spin_dof
    noise_sd = math.sqrt((trend.noise_sd**2 * trend.dof + spin_ssr) / dof) if dof else 0.0
    rate_sd = noise_sd / math.sqrt(trend.sxx_s2) if trend.sxx_s2 > 0.0 else trend.rate_sd
    span = end_t - start_t
    sd = math.sqrt(noise_sd**2 * (1.0 / n_start + 1.0 / n_end) + (rate_sd * span) ** 2)
    return Change((end - start) - trend.rate * span, sd)


def judge(column: Sequence[float], baseline: Sequence[Sample], spin: Sequence[Sample],
          spun_s: float | None = None) -> Verdict:
    """The verdict for a thruster whose positive thrust pushes the wrench ``column`` (B[:, i],
    per newton) per the file, from the neutral samples just before (``baseline``) and those of
    its spin (``spun_s`` long; by default the samples' own span)."""
    if spun_s is None:
        spun_s = spin[-1].t_s - spin[0].t_s if spin else 0.0
    if spun_s < MIN_SPIN_S:
        return Verdict(UNCLEAR, (f"a spin of {spun_s:.2f} s is too short to judge (at least {MIN_SPIN_S:g} s)",))
    votes: list[int] = []
    evidence: list[str] = []
    for axis in AXES:
        expected = float(column[axis.row])
        if abs(expected) < (FORCE_SHARE if axis.row < 3 else ARM_M):
            continue
        measured = change(axis, baseline, spin)
        if measured is None:
            continue
        d = measured.value
        want = axis.words[0] if expected > 0 else axis.words[1]
        got = axis.words[0] if d > 0 else axis.words[1]
        if abs(d) < axis.threshold:
            evidence.append(f"{axis.name} {d * axis.scale:+.2g} {axis.unit}, below {axis.threshold * axis.scale:.2g}")
            continue
        if abs(d) < NOISE_SIGMAS * measured.sd:
            evidence.append(f"{axis.name} {d * axis.scale:+.2g} {axis.unit}, within the noise of its estimate "
                            f"({NOISE_SIGMAS:g} x {measured.sd * axis.scale:.2g})")
            continue
        same = (d > 0) == (expected > 0)
        votes.append(1 if same else -1)
        evidence.append(f"{axis.name} {d * axis.scale:+.3g} {axis.unit} {got}, the file says {want}")
    if votes and all(v > 0 for v in votes):
        return Verdict(AS_FILE, tuple(evidence))
    if votes and all(v < 0 for v in votes):
        return Verdict(OPPOSITE, tuple(evidence))
    if not votes:
        evidence.append("no clear response: is the vehicle in the water, away from the surface?")
    return Verdict(UNCLEAR, tuple(evidence))
