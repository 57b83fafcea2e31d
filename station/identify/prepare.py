"""One log on the analysis grid: per axis the smoothed velocity, its derivative and where
both can be trusted.

Sources per axis (the same for every driver):

- surge, sway: DVL body velocity u, v (valid reports only);
- heave: the DVL's w when the log has DVL reports, else the depth sensor differentiated
  twice (vehicles without a DVL); points where the hull is within ``surface_margin_m``
  of the free-surface band (depth < hull_height_m / 2 + margin) are left out, since the
  buoyancy is not constant there;
- yaw: the AHRS yaw rate;
- roll, pitch: the AHRS angles differentiated twice (for their restoring moment, where the
  log moved them: the station's leveller usually keeps them within a degree or two).

Roll and pitch are taken as small (the station levels them): body heave rate = depth
rate, body yaw rate = heading rate; stretches tilted more than ``max_tilt_deg`` are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from station.identify.data import IdentLog
from station.identify.signals import grid, resample, savgol_runs, unwrap
from station.identify.thrust import stale_commands

AXES = ("surge", "sway", "heave", "yaw")
ROTATION = ("roll", "pitch")  # restoring, where excited; not replayed (the 4-DOF replay holds them level)
DOF = {"surge": 0, "sway": 1, "heave": 2, "roll": 3, "pitch": 4, "yaw": 5}
VELOCITY_NAMES = {"surge": "u (m/s)", "sway": "v (m/s)", "heave": "w (m/s)", "yaw": "r (rad/s)",
                  "roll": "p (rad/s)", "pitch": "q (rad/s)"}


@dataclass(frozen=True)
class GridSettings:
    """Analysis grid step (s), the longest gap between samples bridged by interpolation (s),
    the Savitzky-Golay window (s) and order, the free-surface margin (m)."""

    dt_s: float = 0.05
    max_gap_s: float = 0.45
    window_s: float = 0.75
    heave_window_s: float = 1.0
    order: int = 3
    surface_margin_m: float = 0.05
    max_tilt_deg: float = 15.0  # beyond this roll or pitch the decoupled model does not hold

    def window(self, axis: str) -> int:
        seconds = self.heave_window_s if axis == "heave" else self.window_s
        n = int(round(seconds / self.dt_s))
        return n if n % 2 == 1 else n + 1


@dataclass(frozen=True)
class AxisSignal:
    """Smoothed velocity (m/s or rad/s), its derivative, and where both are usable."""

    velocity: np.ndarray
    acceleration: np.ndarray
    good: np.ndarray
    source: str


@dataclass(frozen=True)
class Prepared:
    """One log on its grid. ``heading`` and ``depth`` are interpolated measurements (NaN
    where unknown); ``axes`` maps axis -> AxisSignal (absent: no source in the log)."""

    log: IdentLog
    t_s: np.ndarray
    stale: np.ndarray
    heading: np.ndarray
    depth: np.ndarray
    axes: dict[str, AxisSignal]
    missing: dict[str, str]
    roll: np.ndarray
    pitch: np.ndarray


def prepare(log: IdentLog, settings: GridSettings, hull_height_m: float) -> Prepared:
    """Put ``log`` on the grid and differentiate what it measured."""
    s = settings
    t = grid(float(log.commands.t_s[0]), float(log.commands.t_s[-1]), s.dt_s)
    stale = stale_commands(log.commands, t, s.max_gap_s)
    axes: dict[str, AxisSignal] = {}
    missing: dict[str, str] = {}
    heading = np.full(t.shape, np.nan)
    if len(log.attitude) >= 2:
        att = unwrap(log.attitude, 2)
        heading, _ = resample(att, t, s.max_gap_s, 2)
        rate, ok = resample(att, t, s.max_gap_s, 3)
        (r, rdot), good = savgol_runs(rate, ok & ~stale, s.window("yaw"), s.order, (0, 1), s.dt_s)
        axes["yaw"] = AxisSignal(r, rdot, good, "AHRS yaw rate")
        for axis, col in (("roll", 0), ("pitch", 1)):
            angle, ok = resample(log.attitude, t, s.max_gap_s, col)
            (rate, acc), good = savgol_runs(angle, ok & ~stale, s.window("heave"), s.order, (1, 2), s.dt_s)
            axes[axis] = AxisSignal(rate, acc, good, "AHRS angle, differentiated")
    else:
        missing["yaw"] = "no attitude (yaw rate) in the log"
    depth = np.full(t.shape, np.nan)
    if len(log.depth) >= 2:
        depth, depth_ok = resample(log.depth, t, s.max_gap_s)
        below = depth > hull_height_m / 2.0 + s.surface_margin_m
        if len(log.dvl) >= 2:  # the DVL's w is far less noisy than a second derivative of depth
            vel, ok = resample(log.dvl, t, s.max_gap_s, 2)
            (w, wdot), good = savgol_runs(vel, ok & ~stale, s.window("surge"), s.order, (0, 1), s.dt_s)
            axes["heave"] = AxisSignal(w, wdot, good & below, "DVL body velocity w")
        else:
            (w, wdot), good = savgol_runs(depth, depth_ok & ~stale, s.window("heave"), s.order, (1, 2), s.dt_s)
            axes["heave"] = AxisSignal(w, wdot, good & below, "depth sensor, differentiated")
    else:
        missing["heave"] = "no depth reading in the log"
    if len(log.dvl) >= 2:
        for axis, col in (("surge", 0), ("sway", 1)):
            vel, ok = resample(log.dvl, t, s.max_gap_s, col)
            (v, vdot), good = savgol_runs(vel, ok & ~stale, s.window(axis), s.order, (0, 1), s.dt_s)
            axes[axis] = AxisSignal(v, vdot, good, "DVL body velocity")
    else:
        for axis in ("surge", "sway"):
            missing[axis] = "no body velocity in the log (no valid DVL report)"
    roll = np.full(t.shape, np.nan)
    pitch = np.full(t.shape, np.nan)
    if len(log.attitude) >= 2:
        roll, _ = resample(log.attitude, t, s.max_gap_s, 0)
        pitch, _ = resample(log.attitude, t, s.max_gap_s, 1)
        limit = np.radians(s.max_tilt_deg)
        level = ~((np.abs(roll) > limit) | (np.abs(pitch) > limit))  # NaN (unknown) counts as level
        # a window either side of every tilted point: the smoothed signals there saw it too
        tilted = np.convolve((~level).astype(float), np.ones(s.window("heave")), mode="same") > 0
        axes = {a: AxisSignal(sig.velocity, sig.acceleration, sig.good & ~tilted, sig.source) for a, sig in axes.items()}
    return Prepared(log, t, stale, heading, depth, axes, missing, roll, pitch)
