"""Fault injection as a driver wrapper: any driver, the faults of a :class:`FaultPlan`.

:class:`FaultyDriver` sits between the station and a real driver (sim, MAVLink, CAN) and
changes what crosses the seam while a fault is active: measurements go stale, NaN, frozen
or spiky; the DVL drops out in bursts; the heading jumps; every measurement arrives late;
the link is lost in either direction; read or write raise; the vehicle's clock stalls; a
read hangs. Rehearsals (``[faults]`` in a station file, ``--faults F.toml``) and the tests
use this one mechanism. Each fault's start and end is an event the loop logs
(:meth:`drain_events`); health counters count what was injected.

Times: station clock seconds; a plan's times are from the first read the wrapper sees.
"""

from __future__ import annotations

import dataclasses
import math
import random
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from drivers.base import Driver, DriverBase
from drivers.fault_plan import FaultPlan, FaultSpec
from drivers.messages import DriverError, Health, Measurement, ThrusterCommands

# The fields of each signal: (values, receive time fields, sample time field: the sender's own
# time stamp, held with the receive times when the signal goes stale). The heading has two
# receive times: the attitude's (its age) and the heading's own (its checks; drivers/messages.py)
SIGNAL_FIELDS: dict[str, tuple[tuple[str, ...], tuple[str, ...], str]] = {
    "depth": (("depth_m",), ("depth_time_s",), "depth_sample_s"),
    "heading": (("heading_rad", "roll_rad", "pitch_rad", "yaw_rate_rad_s"), ("attitude_time_s", "heading_time_s"),
                "attitude_sample_s"),
    "dvl": (("dvl_velocity_m_s", "dvl_valid", "altitude_m"), ("dvl_time_s",), "dvl_sample_s"),
}
TIME_FIELDS = tuple(f for _, times, sample in SIGNAL_FIELDS.values() for f in (*times, sample))
NAN3 = (math.nan, math.nan, math.nan)


def wrap_angle(a: float) -> float:
    """Wrap radians to (-pi, pi]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


class FaultyDriver(DriverBase):
    """``inner`` with the faults of ``plan`` injected. Anything else the inner driver offers
    (``advance_to``, ``set_mode``, ...) is passed through."""

    def __init__(self, inner: Driver, plan: FaultPlan, *, sleep: Callable[[float], None] = time.sleep) -> None:
        self.inner = inner
        self.plan = plan
        self.n_thrusters = inner.n_thrusters
        self.schedule: list[FaultSpec] = plan.schedule()
        self._sleep = sleep
        self._rng = random.Random(plan.seed)
        self._t0: float | None = None
        self._now = math.nan
        self._next = 0  # index of the next fault to start in the schedule
        self._active: list[tuple[FaultSpec, Measurement]] = []  # with the measurement held at its start
        self._last_raw = Measurement()
        self._history: deque[tuple[float, Measurement]] = deque()
        self._max_delay = max((f.delay_s for f in self.schedule if f.kind == "latency"), default=0.0)
        self._events: list[tuple[float, str, str]] = []
        self._hung: set[int] = set()
        self.counts: dict[str, int] = {"faults_started": 0, "faults_ended": 0, "injected_read_errors": 0,
                                       "injected_write_errors": 0, "writes_dropped": 0}
        self.log: list[tuple[float, str, str]] = []  # every fault start and end: (station time, "start"/"end", label)

    # -- pass-through -----------------------------------------------------------------------
    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def open(self) -> None:
        self.inner.open()

    def close(self) -> None:
        self.inner.close()

    def disarm(self) -> None:
        self.inner.disarm()  # a disarm is always tried: the inner driver says if it failed

    def arm(self) -> None:
        self._advance(self._now)
        for spec, _ in self._active:
            if spec.kind in ("link_down", "link_up"):
                raise DriverError(f"no arm acknowledgement: the link is down (injected fault {spec.label})")
        self.inner.arm()

    # -- the schedule -----------------------------------------------------------------------
    def _advance(self, now_s: float) -> float:
        """Start and end faults up to ``now_s``; returns the time since the run's start."""
        if not math.isfinite(now_s):
            return math.nan if self._t0 is None else self._now - self._t0
        if self._t0 is None:
            self._t0 = now_s
        self._now = now_s
        t = now_s - self._t0
        still = []
        for spec, held in self._active:
            if t >= spec.end_s:
                self._note(now_s, "end", spec)
            else:
                still.append((spec, held))
        self._active = still
        while self._next < len(self.schedule) and self.schedule[self._next].start_s <= t:
            spec = self.schedule[self._next]
            self._next += 1
            if t < spec.end_s:
                self._active.append((spec, self._last_raw))
                self._note(now_s, "start", spec)
        return t

    def _note(self, now_s: float, what: str, spec: FaultSpec) -> None:
        self.counts["faults_started" if what == "start" else "faults_ended"] += 1
        self.log.append((now_s, what, spec.label))
        if what == "start":
            text = f"fault injected: {spec.label} from {spec.start_s:g} s for {spec.duration_s:g} s"
        else:
            text = f"fault ended: {spec.label}"
        self._events.append((now_s, "warning", text))

    def active_labels(self) -> tuple[str, ...]:
        return tuple(spec.label for spec, _ in self._active)

    def drain_events(self) -> list[tuple[float, str, str]]:
        """The inner driver's events, then the faults that started or ended since the last call."""
        inner = getattr(self.inner, "drain_events", None)
        out = list(inner()) if inner is not None else []
        out.extend(self._events)
        self._events = []
        return out

    # -- read ---------------------------------------------------------------------------------
    def read(self, now_s: float) -> Measurement:
        t = self._advance(now_s)
        for spec, _ in self._active:
            if spec.kind == "read_error" and self._rng.random() < spec.probability:
                self.counts["injected_read_errors"] += 1
                raise DriverError(f"injected read fault ({spec.label} at {t:.2f} s)")
            if spec.kind == "hang" and id(spec) not in self._hung:
                self._hung.add(id(spec))
                self._sleep(spec.hang_s)
        raw = self.inner.read(now_s)
        self._last_raw = raw
        m = raw
        if self._max_delay > 0.0:
            self._history.append((now_s, raw))
            while len(self._history) > 1 and self._history[1][0] <= now_s - self._max_delay:
                self._history.popleft()
        for spec, held in self._active:
            m = self._apply(spec, held, m, now_s, t)
        return m

    def _delayed(self, now_s: float, delay_s: float) -> Measurement:
        """The newest measurement read at least ``delay_s`` ago (the oldest kept, if none)."""
        chosen = self._history[0][1]
        for t_read, m in self._history:
            if t_read <= now_s - delay_s:
                chosen = m
            else:
                break
        return chosen

    def _apply(self, spec: FaultSpec, held: Measurement, m: Measurement, now_s: float, t: float) -> Measurement:
        kind = spec.kind
        if kind == "latency":
            return self._delayed(now_s, spec.delay_s)
        if kind == "link_down":
            return held
        if kind == "clock_stall":
            return dataclasses.replace(m, **{f: getattr(held, f) for f in TIME_FIELDS})
        if kind == "heading_jump":
            return dataclasses.replace(m, heading_rad=wrap_angle(m.heading_rad + math.radians(spec.jump_deg)))
        if kind == "dropout":
            if (t - spec.start_s) % spec.period_s < spec.burst_s:
                return dataclasses.replace(m, dvl_valid=False, dvl_velocity_m_s=NAN3)
            return m
        if spec.signal is None:
            return m
        values, time_fields, sample_field = SIGNAL_FIELDS[spec.signal]
        if kind == "stale":
            return dataclasses.replace(m, **{f: getattr(held, f) for f in (*values, *time_fields, sample_field)})
        if kind == "frozen":
            return dataclasses.replace(m, **{f: getattr(held, f) for f in values})
        if kind == "nan":
            if spec.signal == "depth":
                return dataclasses.replace(m, depth_m=math.nan)
            if spec.signal == "heading":
                return dataclasses.replace(m, heading_rad=math.nan, yaw_rate_rad_s=math.nan)
            return dataclasses.replace(m, dvl_velocity_m_s=NAN3)
        if kind == "spike" and self._rng.random() < spec.probability:
            sign = 1.0 if self._rng.random() < 0.5 else -1.0
            if spec.signal == "depth":
                return dataclasses.replace(m, depth_m=m.depth_m + sign * spec.spike_size)
            if spec.signal == "heading":
                return dataclasses.replace(m, heading_rad=wrap_angle(m.heading_rad + sign * math.radians(spec.spike_size)))
            u, v, w = m.dvl_velocity_m_s
            return dataclasses.replace(m, dvl_velocity_m_s=(u + sign * spec.spike_size, v, w))
        return m

    # -- write --------------------------------------------------------------------------------
    def write(self, commands: ThrusterCommands) -> None:
        t = self._advance(self._now)
        for spec, _ in self._active:
            if spec.kind == "write_error" and self._rng.random() < spec.probability:
                self.counts["injected_write_errors"] += 1
                raise DriverError(f"injected write fault ({spec.label} at {t:.2f} s)")
            if spec.kind == "link_up":
                self.counts["writes_dropped"] += 1
                if t - spec.start_s >= spec.vehicle_timeout_s:
                    # the vehicle's own command timeout: it holds neutral until commands return
                    self.inner.write(ThrusterCommands.neutral(self.n_thrusters, commands.time_s))
                return
        self.inner.write(commands)

    # -- health -------------------------------------------------------------------------------
    def health(self, now_s: float) -> Health:
        t = self._advance(now_s)
        h = self.inner.health(now_s)
        counters = {**h.counters, **self.counts}
        for spec, _ in self._active:
            if spec.kind == "link_down":
                age = t - spec.start_s
                if age >= spec.link_timeout_s:
                    return dataclasses.replace(h, ok=False, link_age_s=max(h.link_age_s, age),
                                               faults=(*h.faults, "link_lost"), counters=counters,
                                               detail=f"no data from the vehicle for {age:.1f} s")
                return dataclasses.replace(h, link_age_s=max(h.link_age_s, age), counters=counters)
        return dataclasses.replace(h, counters=counters)


def with_faults(driver: Driver, plan: FaultPlan | None) -> Driver:
    """``driver`` wrapped in the plan's faults, or ``driver`` itself when there are none."""
    if plan is None or plan.empty:
        return driver
    return FaultyDriver(driver, plan)
