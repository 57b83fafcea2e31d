"""Outcome monitors: failsafes that watch what the vehicle does, not what the station sends.

The supervisor's own checks (station/safety.py) look at the inputs: stale or NaN signals,
driver faults, overruns. A vehicle can be in danger with every input healthy: thrusters that
push the other way (it rolls and spins), a vehicle less damped than its file (a limit cycle),
a controller that cannot keep up (thrusters saturated, the tracking error growing). Each
monitor here watches one outcome, with a limit, a duration or window, and an action:

- ``attitude``: roll or pitch beyond ``limit_deg`` for ``duration_s``;
- ``spin``: heading rate beyond ``limit_deg_s`` for ``duration_s``;
- ``depth``: deeper than ``max_m``, or within ``floor_margin_m`` of ``floor_m`` (when set),
  for ``duration_s``;
- ``tracking``: a position error (surge, sway, heave in m, yaw in deg, the controller's own
  body-frame e1) beyond its limit for ``duration_s``;
- ``oscillation`` (a limit cycle): over ``window_s``, an axis's error (surge, sway, heave,
  yaw) or the roll or pitch angle spans more than its peak-to-peak limit and crosses zero
  (with a hysteresis of a quarter of that limit) at least ``min_crossings`` times;
- ``saturation``: a thruster saturated in more than ``share`` of the ticks of ``window_s``.

Every monitor costs O(1) per tick: timers, running counters, fixed ring buffers allocated
once (no arrays built per tick). ``update`` returns the trips of this tick as
(cause, action): the cause names the measured value and the limit, e.g.
``attitude: roll 47.9 deg beyond 35 deg for 0.50 s``. The action is a failsafe action
(``neutral``, ``hold_depth``, ``surface``), ``warn`` (an event only) or ``off``.

Units: radians, metres and seconds inside; degrees only in settings names and messages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from station.estimator import EstimatedState

AXES = ("surge", "sway", "heave", "yaw")
OSC_AXES = AXES + ("roll", "pitch")  # the errors of the four controlled axes, and the two levelled angles
_TRACKING_KEYS = tuple(f"tracking.{a}" for a in AXES)  # keys of OutcomeMonitor.peaks, built once
_OSCILLATION_KEYS = tuple(f"oscillation.{a}" for a in OSC_AXES)
ACTIONS = ("neutral", "hold_depth", "surface", "warn", "off")


@dataclass(frozen=True, slots=True)
class AttitudeLimit:
    limit_deg: float = 35.0
    duration_s: float = 0.3
    action: str = "neutral"


@dataclass(frozen=True, slots=True)
class SpinLimit:
    limit_deg_s: float = 120.0
    duration_s: float = 1.0
    action: str = "neutral"


@dataclass(frozen=True, slots=True)
class DepthLimit:
    max_m: float = 5.0
    floor_m: float | None = None  # the bottom (pool floor), m below the surface; None: not known
    floor_margin_m: float = 0.3
    duration_s: float = 0.2
    action: str = "surface"


@dataclass(frozen=True, slots=True)
class TrackingLimit:
    """Limits per axis on the controller's position error: (surge m, sway m, heave m, yaw deg)."""

    limits: tuple[float, float, float, float] = (3.0, 3.0, 1.0, 90.0)
    duration_s: float = 5.0
    action: str = "hold_depth"


@dataclass(frozen=True, slots=True)
class OscillationLimit:
    """Peak-to-peak limits per axis (surge m, sway m, heave m, yaw deg, roll deg, pitch deg)
    over ``window_s``."""

    peak_to_peak: tuple[float, float, float, float, float, float] = (1.0, 1.0, 1.5, 30.0, 40.0, 40.0)
    window_s: float = 10.0
    min_crossings: int = 3
    action: str = "neutral"


@dataclass(frozen=True, slots=True)
class SaturationLimit:
    share: float = 0.5
    window_s: float = 5.0
    action: str = "neutral"


@dataclass(frozen=True, slots=True)
class OutcomeSettings:
    attitude: AttitudeLimit = field(default_factory=AttitudeLimit)
    spin: SpinLimit = field(default_factory=SpinLimit)
    depth: DepthLimit = field(default_factory=DepthLimit)
    tracking: TrackingLimit = field(default_factory=TrackingLimit)
    oscillation: OscillationLimit = field(default_factory=OscillationLimit)
    saturation: SaturationLimit = field(default_factory=SaturationLimit)


def _axis_scale(i: int) -> float:
    """Settings units -> radians for yaw, roll and pitch (index 3 and up), metres otherwise."""
    return math.radians(1.0) if i >= 3 else 1.0


def _axis_text(i: int, value: float) -> str:
    return f"{math.degrees(value):.1f} deg" if i >= 3 else f"{value:.2f} m"


class Persist:
    """True once a condition has held for ``duration_s`` without a break (station time)."""

    __slots__ = ("duration_s", "since")

    def __init__(self, duration_s: float) -> None:
        self.duration_s = duration_s
        self.since = math.nan

    def update(self, t_s: float, condition: bool) -> bool:
        if not condition:
            self.since = math.nan
            return False
        if math.isnan(self.since):
            self.since = t_s
        return t_s - self.since >= self.duration_s - 1e-9

    def reset(self) -> None:
        self.since = math.nan


class WindowStats:
    """Peak-to-peak and zero crossings of one error signal over a sliding window, O(1) per
    sample (amortised: the window's figures are refreshed once per block).

    The window is ``n_blocks`` blocks of ``block_len`` samples; each block keeps its min, max
    and count of crossings, and the window's figures are those of the last ``n_blocks``
    completed blocks plus the one being filled. A crossing counts when the error goes from
    above +``hysteresis`` to below -``hysteresis``, or back: a tracking error swings about
    zero in a limit cycle, while a step response crosses it once or twice."""

    __slots__ = ("block_len", "n_blocks", "hysteresis", "_min", "_max", "_cross", "_head", "_filled",
                 "_cur_min", "_cur_max", "_cur_cross", "_cur_n", "_win_min", "_win_max", "_win_cross", "_side")

    def __init__(self, window_samples: int, hysteresis: float, n_blocks: int = 10) -> None:
        self.n_blocks = max(1, min(n_blocks, window_samples))
        self.block_len = max(1, window_samples // self.n_blocks)
        self.hysteresis = hysteresis
        self._min = [0.0] * self.n_blocks
        self._max = [0.0] * self.n_blocks
        self._cross = [0] * self.n_blocks
        self.reset()

    def reset(self) -> None:
        self._head = 0
        self._filled = 0
        self._cur_min, self._cur_max, self._cur_cross, self._cur_n = math.inf, -math.inf, 0, 0
        self._win_min, self._win_max, self._win_cross = math.inf, -math.inf, 0
        self._side = 0  # +1 above +h, -1 below -h, 0 not yet known

    @property
    def full(self) -> bool:
        """The window holds ``n_blocks`` completed blocks."""
        return self._filled >= self.n_blocks

    @property
    def peak_to_peak(self) -> float:
        return max(self._win_max, self._cur_max) - min(self._win_min, self._cur_min)

    @property
    def crossings(self) -> int:
        return self._win_cross + self._cur_cross

    def add(self, x: float) -> None:
        if x < self._cur_min:
            self._cur_min = x
        if x > self._cur_max:
            self._cur_max = x
        if x > self.hysteresis:
            if self._side < 0:
                self._cur_cross += 1
            self._side = 1
        elif x < -self.hysteresis:
            if self._side > 0:
                self._cur_cross += 1
            self._side = -1
        self._cur_n += 1
        if self._cur_n >= self.block_len:
            self._close_block()

    def _close_block(self) -> None:
        i = self._head
        self._min[i], self._max[i], self._cross[i] = self._cur_min, self._cur_max, self._cur_cross
        self._head = (i + 1) % self.n_blocks
        self._filled += 1
        k = min(self._filled, self.n_blocks)
        blocks = range(k) if k < self.n_blocks else range(self.n_blocks)
        self._win_min = min(self._min[j] for j in blocks)
        self._win_max = max(self._max[j] for j in blocks)
        self._win_cross = sum(self._cross[j] for j in blocks)
        self._cur_min, self._cur_max, self._cur_cross, self._cur_n = math.inf, -math.inf, 0, 0


class ShareWindow:
    """Share of True among the last ``n`` samples: a ring buffer of flags and a running count."""

    __slots__ = ("n", "_ring", "_head", "_count", "_seen")

    def __init__(self, n: int) -> None:
        self.n = max(1, n)
        self._ring = [False] * self.n
        self.reset()

    def reset(self) -> None:
        for i in range(self.n):
            self._ring[i] = False
        self._head = 0
        self._count = 0
        self._seen = 0

    def add(self, flag: bool) -> None:
        old = self._ring[self._head]
        if old != flag:
            self._count += 1 if flag else -1
            self._ring[self._head] = flag
        self._head = (self._head + 1) % self.n
        self._seen += 1

    @property
    def full(self) -> bool:
        return self._seen >= self.n

    @property
    def share(self) -> float:
        return self._count / self.n


class OutcomeMonitor:
    """All outcome monitors of one loop. :meth:`update` once per tick while thrust is being
    sent; :meth:`reset` when it stops (the windows start afresh at the next arm).

    ``peaks`` keeps the largest value each monitor has measured since the last reset (for
    margins in tests and reviews): attitude (rad), spin (rad/s), depth (m), tracking and
    oscillation per axis (m or rad), saturation (share)."""

    def __init__(self, settings: OutcomeSettings, period_s: float) -> None:
        self.settings = settings
        self.period_s = period_s
        s = settings
        self._attitude = Persist(s.attitude.duration_s)
        self._spin = Persist(s.spin.duration_s)
        self._depth = Persist(s.depth.duration_s)
        self._tracking = [Persist(s.tracking.duration_s) for _ in AXES]
        self._track_limits = tuple(s.tracking.limits[i] * _axis_scale(i) for i in range(4))
        self._ptp_limits = tuple(s.oscillation.peak_to_peak[i] * _axis_scale(i) for i in range(len(OSC_AXES)))
        n_window = max(1, int(round(s.oscillation.window_s / period_s)))
        self._osc = [WindowStats(n_window, limit / 4.0) for limit in self._ptp_limits]
        self._sat = ShareWindow(int(round(s.saturation.window_s / period_s)))
        self._warned: set[str] = set()  # kinds whose "warn" was already given (until they clear)
        # the limits in radians, computed once (the same doubles as converting them each tick)
        self._attitude_limit = math.radians(s.attitude.limit_deg)
        self._spin_limit = math.radians(s.spin.limit_deg_s)
        self.peaks: dict[str, float] = {}
        self.reset()

    def reset(self) -> None:
        self._attitude.reset()
        self._spin.reset()
        self._depth.reset()
        for p in self._tracking:
            p.reset()
        for w in self._osc:
            w.reset()
        self._sat.reset()
        self._warned.clear()
        self.peaks = {"attitude": 0.0, "spin": 0.0, "depth": 0.0, "saturation": 0.0,
                      **{f"tracking.{a}": 0.0 for a in AXES}, **{f"oscillation.{a}": 0.0 for a in OSC_AXES}}

    # -- per tick ------------------------------------------------------------------------
    def update(
        self,
        t_s: float,
        state: EstimatedState,
        e1: Sequence[float] | np.ndarray | None,
        any_saturated: bool,
        *,
        tracking: bool = True,
    ) -> list[tuple[str, str]]:
        """The trips of this tick as (cause, action). ``e1``: the controller's position error
        (surge, sway, heave m, yaw rad), None when no control output was computed;
        ``tracking`` False (a failsafe hold) watches only attitude, spin and depth."""
        s = self.settings
        trips: list[tuple[str, str]] = []
        peaks = self.peaks
        # attitude (a Persist's update with a false condition only clears it: done here inline)
        a = s.attitude
        if a.action != "off":
            roll, pitch = abs(state.roll_rad), abs(state.pitch_rad)
            worst = max(roll, pitch)
            if worst > peaks["attitude"]:
                peaks["attitude"] = worst
            if not worst > self._attitude_limit:
                self._attitude.since = math.nan
            elif self._attitude.update(t_s, True):
                which = "roll" if roll >= pitch else "pitch"
                trips.append((f"attitude: {which} {math.degrees(worst):.1f} deg beyond {a.limit_deg:g} deg "
                              f"for {a.duration_s:.2f} s", a.action))
        # spin
        sp = s.spin
        r = state.r_rad_s
        if sp.action != "off" and math.isfinite(r):
            rate = abs(r)
            if rate > peaks["spin"]:
                peaks["spin"] = rate
            if not rate > self._spin_limit:
                self._spin.since = math.nan
            elif self._spin.update(t_s, True):
                trips.append((f"spin: heading rate {math.degrees(rate):.0f} deg/s beyond {sp.limit_deg_s:g} deg/s "
                              f"for {sp.duration_s:.2f} s", sp.action))
        # depth
        d = s.depth
        depth = state.depth_m
        if d.action != "off" and math.isfinite(depth):
            if depth > peaks["depth"]:
                peaks["depth"] = depth
            too_deep = depth > d.max_m
            near_floor = d.floor_m is not None and depth > d.floor_m - d.floor_margin_m
            if not (too_deep or near_floor):
                self._depth.since = math.nan
            elif self._depth.update(t_s, True):
                if too_deep:
                    text = f"depth: {depth:.2f} m beyond the maximum {d.max_m:g} m"
                else:
                    text = f"depth: {depth:.2f} m within {d.floor_margin_m:g} m of the floor at {d.floor_m:g} m"
                trips.append((text, d.action))
        if tracking:
            if e1 is not None:
                self._watch_errors(t_s, e1, trips)
            if s.oscillation.action != "off":
                self._watch_cycle(4, state.roll_rad, trips)
                self._watch_cycle(5, state.pitch_rad, trips)
            sat = s.saturation
            if sat.action != "off":
                self._sat.add(any_saturated)
                share = self._sat.share
                if share > peaks["saturation"]:
                    peaks["saturation"] = share
                if self._sat.full and share > sat.share:
                    trips.append((f"saturation: a thruster saturated in {100 * share:.0f} % of the last "
                                  f"{sat.window_s:g} s (limit {100 * sat.share:.0f} %)", sat.action))
        if not trips:  # the common tick: what _filter_warnings does with no trip
            if self._warned:
                self._warned.clear()
            return trips
        return self._filter_warnings(trips)

    def _watch_errors(self, t_s: float, e1: Sequence[float] | np.ndarray, trips: list[tuple[str, str]]) -> None:
        s = self.settings
        tr, osc = s.tracking, s.oscillation
        peaks = self.peaks
        track_on, osc_on = tr.action != "off", osc.action != "off"
        values = e1.tolist() if isinstance(e1, np.ndarray) else e1
        limits, persists, isfinite = self._track_limits, self._tracking, math.isfinite
        for i in range(4):
            e = float(values[i])
            if not isfinite(e):
                continue
            if track_on:
                mag = abs(e)
                key = _TRACKING_KEYS[i]
                if mag > peaks[key]:
                    peaks[key] = mag
                if not mag > limits[i]:
                    persists[i].since = math.nan
                elif persists[i].update(t_s, True):
                    trips.append((f"tracking: {AXES[i]} error {_axis_text(i, mag)} beyond "
                                  f"{_axis_text(i, limits[i])} for {tr.duration_s:g} s", tr.action))
            if osc_on:
                self._watch_cycle(i, e, trips)

    def _watch_cycle(self, i: int, x: float, trips: list[tuple[str, str]]) -> None:
        """One sample of axis ``i`` (OSC_AXES) into its window; a limit cycle trips."""
        if not math.isfinite(x):
            return
        osc = self.settings.oscillation
        w = self._osc[i]
        w.add(x)
        crossings = w._win_cross + w._cur_cross  # w.crossings; the span matters only past min_crossings
        if crossings < osc.min_crossings:
            return
        ptp = w.peak_to_peak
        key = _OSCILLATION_KEYS[i]
        if ptp > self.peaks[key]:
            self.peaks[key] = ptp
        if ptp > self._ptp_limits[i]:
            trips.append((f"oscillation: {OSC_AXES[i]} limit cycle, {_axis_text(i, ptp)} peak to peak with "
                          f"{crossings} crossings in {osc.window_s:g} s (limit "
                          f"{_axis_text(i, self._ptp_limits[i])})", osc.action))

    def _filter_warnings(self, trips: list[tuple[str, str]]) -> list[tuple[str, str]]:
        """A ``warn`` is given once per kind until that kind stops tripping."""
        kinds = {cause.split(":")[0] for cause, _ in trips}
        self._warned &= kinds
        out: list[tuple[str, str]] = []
        for cause, action in trips:
            kind = cause.split(":")[0]
            if action == "warn":
                if kind in self._warned:
                    continue
                self._warned.add(kind)
            out.append((cause, action))
        return out

    # -- before arming -------------------------------------------------------------------
    def instant_problems(self, state: EstimatedState) -> list[str]:
        """Outcome limits already exceeded now (arming would trip at once): roll or pitch
        beyond the attitude limit, depth beyond the maximum or at the floor. For the pre-arm
        check; monitors whose action is ``off`` or ``warn`` do not block."""
        s = self.settings
        problems: list[str] = []
        if s.attitude.action not in ("off", "warn"):
            limit = math.radians(s.attitude.limit_deg)
            for name, value in (("roll", state.roll_rad), ("pitch", state.pitch_rad)):
                if abs(value) > limit:
                    problems.append(f"{name} {math.degrees(value):.1f} deg beyond the limit {s.attitude.limit_deg:g} deg")
        d = s.depth
        if d.action not in ("off", "warn") and math.isfinite(state.depth_m):
            if state.depth_m > d.max_m:
                problems.append(f"depth {state.depth_m:.2f} m beyond the maximum {d.max_m:g} m")
            elif d.floor_m is not None and state.depth_m > d.floor_m - d.floor_margin_m:
                problems.append(f"depth {state.depth_m:.2f} m within {d.floor_margin_m:g} m of the floor "
                                f"at {d.floor_m:g} m")
        return problems
