"""Did the vehicle move the way the file says a thruster pushes? The motor test's verdict.

While one thruster spins with a small positive thrust, the vehicle file predicts the sign of
its body wrench: column i of the allocation matrix, B[:, i] = [e_i; r_i x e_i]. The vehicle's
own measurements show what happened: heading (yaw), roll and pitch angles, depth, and the DVL's
body velocities when it has bottom lock. For each axis the thruster acts on clearly (a force
component of at least ``FORCE_SHARE`` of its thrust, a moment arm of at least ``ARM_M``), the
change over the spin, less the trend of the ``baseline`` just before it (a vehicle still turning
from the previous spin), is a vote when it exceeds the axis' threshold: with the file's sign or
against it. All votes with the file: "as the file says"; all against: "opposite"; none, or
votes both ways: "unclear" (out of the water, at the surface, or a thruster that barely moves
the vehicle). Pure functions of the samples.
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


@dataclass(frozen=True, slots=True)
class Sample:
    """What the driver reported at station time ``t_s`` (SI units, NED/FRD)."""

    t_s: float
    depth_m: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    yaw_rate_rad_s: float
    u_m_s: float
    v_m_s: float

    @staticmethod
    def of(m: Measurement, t_s: float) -> Sample:
        u, v = (m.dvl_velocity_m_s[0], m.dvl_velocity_m_s[1]) if m.dvl_valid else (math.nan, math.nan)
        return Sample(t_s, m.depth_m, m.roll_rad, m.pitch_rad, m.heading_rad, m.yaw_rate_rad_s, u, v)


@dataclass(frozen=True, slots=True)
class Axis:
    name: str
    row: int  # in B (X, Y, Z, K, M, N)
    threshold: float
    unit: str
    scale: float  # value * scale in ``unit`` for the evidence
    signal: Callable[[Sample], float]
    words: tuple[str, str]  # what a positive / negative change is called


AXES = (
    Axis("yaw", 5, math.radians(2.0), "deg", 180.0 / math.pi, lambda s: s.heading_rad, ("to starboard", "to port")),
    Axis("roll", 3, math.radians(1.0), "deg", 180.0 / math.pi, lambda s: s.roll_rad,
         ("starboard side down", "port side down")),
    Axis("pitch", 4, math.radians(1.0), "deg", 180.0 / math.pi, lambda s: s.pitch_rad, ("nose up", "nose down")),
    Axis("heave", 2, 0.02, "m", 1.0, lambda s: s.depth_m, ("down", "up")),
    Axis("surge", 0, 0.02, "m/s", 1.0, lambda s: s.u_m_s, ("forward", "aft")),
    Axis("sway", 1, 0.02, "m/s", 1.0, lambda s: s.v_m_s, ("to starboard", "to port")),
)


@dataclass(frozen=True, slots=True)
class Verdict:
    verdict: VerdictName
    evidence: tuple[str, ...]

    @property
    def text(self) -> str:
        return f"{self.verdict} ({'; '.join(self.evidence)})" if self.evidence else self.verdict


def _values(axis: Axis, samples: Sequence[Sample]) -> tuple[np.ndarray, np.ndarray]:
    t = np.array([s.t_s for s in samples], dtype=float)
    y = np.array([axis.signal(s) for s in samples], dtype=float)
    keep = np.isfinite(t) & np.isfinite(y)
    t, y = t[keep], y[keep]
    if axis.name == "yaw" and len(y):
        y = np.unwrap(y)
    return t, y


def _trend(axis: Axis, baseline: Sequence[Sample]) -> float:
    """Rate of the signal before the spin (per second): the AHRS yaw rate for yaw, else a fit."""
    if axis.name == "yaw":
        rates = [s.yaw_rate_rad_s for s in baseline if math.isfinite(s.yaw_rate_rad_s)]
        if rates:
            return float(np.mean(rates))
    t, y = _values(axis, baseline)
    if len(t) < 3 or t[-1] - t[0] < 0.2:
        return 0.0
    return float(np.polyfit(t - t[0], y, 1)[0])


def change(axis: Axis, baseline: Sequence[Sample], spin: Sequence[Sample]) -> float | None:
    """The signal's change over the spin less the baseline's trend; None without data."""
    t, y = _values(axis, [*baseline, *spin])
    n_base = len(_values(axis, baseline)[0])
    if n_base == 0 or len(t) - n_base < 2:
        return None
    start_t = float(t[n_base - 1])
    start = float(np.mean(y[max(0, n_base - END_SAMPLES):n_base]))
    end = float(np.mean(y[-END_SAMPLES:]))
    end_t = float(np.mean(t[-END_SAMPLES:]))
    return (end - start) - _trend(axis, baseline) * (end_t - start_t)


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
        d = change(axis, baseline, spin)
        if d is None:
            continue
        want = axis.words[0] if expected > 0 else axis.words[1]
        got = axis.words[0] if d > 0 else axis.words[1]
        if abs(d) < axis.threshold:
            evidence.append(f"{axis.name} {d * axis.scale:+.2g} {axis.unit}, below {axis.threshold * axis.scale:.2g}")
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
