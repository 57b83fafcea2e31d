"""Plausibility of each sensor sample: spikes, jumps and frozen values (docs/safety.md, "Sensors").

A stale or NaN signal shows in its age; a sensor that keeps sending fresh time stamps with a
wrong value does not. Each new sample of depth, heading and DVL velocity is checked here,
before the estimator takes it in:

- **spike / jump**: the step from the last accepted sample is more than the vehicle can do in
  the time between them: ``max_rate * dt + tolerance`` (depth rate in m/s, yaw rate in deg/s,
  DVL acceleration in m/s^2). For the heading, ``max_rate`` follows the vehicle's own yaw rate
  (the gyro, ``Measurement.yaw_rate_rad_s``, at this sample and the last accepted one):
  ``RATE_MARGIN`` times the faster of the two, at least ``max_yaw_rate_deg_s`` and at most
  ``max_spin_rate_deg_s``. A BlueROV2 (Heavy) at full yaw turns at 269-275 deg/s in the
  simulator: a fixed 120 deg/s band tripped it, a fixed 360 deg/s band would let a compass jump
  of 82 deg in; a compass that jumps while the gyro says the vehicle is still is held to 120.
  After a gap all of ``dt`` counts (the vehicle may have moved that
  far); within a run of rejections ``dt`` grows by at most ``persist_s`` beyond its value at the
  first rejection, so a lasting offset is not let in just because time passed. The sample is
  **rejected** and the last accepted one held (its age grows: a signal rejected for long goes
  stale as well). Rejected for ``persist_s`` in a row:
  the signal's cause (``depth_spike``, ``heading_jump``, ``dvl_spike``), with the measured value.
- **frozen**: new samples (fresh time stamps) whose value repeats bit for bit for at least
  ``frozen_min_samples`` samples and ``frozen_s`` of time in which the vehicle was driven and
  commanded to move on that signal's axes (the station's force: |Z| for depth, |N| for heading,
  |X| or |Y| for the DVL at least ``frozen_min_force_n`` / ``frozen_min_moment_n_m``): a sensor
  with noise, on a vehicle pushed to move, never does that. (A quantised sensor on a vehicle at
  rest may repeat itself: hence the commanded force.) The signal's cause (``depth_frozen``,
  ``heading_frozen``, ``dvl_frozen``), with the value and for how long.

While the vehicle is not being driven every sample is accepted (it may be turned by hand on
deck) and the checks start afresh from the next sample. Events (:meth:`SensorChecks.drain_events`)
say what was rejected: the first sample of a run of rejections, then at most one count a second,
and when samples are accepted again. A sample is implausible when its step from the last good
one (:func:`step_size`) is beyond ``max_rate * dt + tolerance``, ``dt`` capped within a run of
rejections (:meth:`SignalCheck.check`).

Two clocks: ages, persistence and the frozen check run on the station's receive time; the
rate limits run on the **sample time** the sender stamped on each sample (MAVLink
``ATTITUDE.time_boot_ms`` and the like), when it has one. Both are the sample's own: the
heading's arrival is ``Measurement.heading_time_s`` (a CAN heading frame's, not the older of
it and a slower yaw-rate frame's, which the attitude's age uses). A burst of queued samples delivered
together (a link hiccup, a starved receive thread) has receive times a few microseconds apart
but sample times as far apart as they were measured: judged by receive time, honest motion
would look like a jump. Sample times are untrusted bytes on another clock (:class:`SampleClock`):
each is mapped onto the receive clock by the smallest receive-minus-sample offset seen so
far and never later than its own receive time; a missing, repeated or backward sample time
(a reboot, a wrap of ``time_boot_ms``, a reordered packet) falls back to the receive time for
that sample and re-anchors the offset. A mapped time never lags its receipt by more than
``MAX_SAMPLE_LAG_S`` (0.5 s): so a sender can never widen a band beyond the receive time
elapsed since the last accepted sample's receipt plus that lag (stamps advancing at half speed
for 10 s, then catching up with a 90 deg step, open it by 0.5 s, not 5 s: the step is rejected).

What it cannot see: a lasting offset smaller than ``max_rate * (interval + persist_s) + tolerance``
(heading at 50 Hz: 120 deg/s x 0.22 s + 3 deg = 29.4 deg) is let in once ``(offset - tolerance) / max_rate`` has passed,
and a spike within the tolerance band is flown on. A sender that shapes its stamps (lagging them
by ``MAX_SAMPLE_LAG_S``, then catching up) adds that lag to the interval: 120 deg/s x 0.72 s + 3 deg
= 89.4 deg.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SUMMARY_INTERVAL_S = 1.0  # at most one "N more rejected" event per signal per second
RATE_MARGIN = 1.25  # the heading band's rate over the gyro's: its noise, bias and the turn's acceleration
# The most a sample's mapped time lags its receipt (s): the longest backlog whose samples are
# still judged on their own intervals (0.4 s in tests/station/test_sensor_sample_time.py), and
# the most a sender's stamps can widen a band beyond the receive time since the last accepted sample.
MAX_SAMPLE_LAG_S = 0.5


@dataclass(frozen=True, slots=True)
class SensorCheckSettings:
    """``[safety.sensors]`` of the station file (station.config.station.SensorChecksSection)."""

    max_depth_rate_m_s: float = 2.0
    depth_tolerance_m: float = 0.05
    max_yaw_rate_deg_s: float = 120.0  # the heading band while the gyro reports a slower turn (or none)
    max_spin_rate_deg_s: float = 360.0  # the most the gyro can widen it to (top rate 275 deg/s, x 1.3)
    heading_tolerance_deg: float = 3.0
    max_acceleration_m_s2: float = 5.0
    dvl_tolerance_m_s: float = 0.1
    persist_s: float = 0.2
    frozen_s: float = 2.0  # 0: no frozen check
    frozen_min_samples: int = 5
    frozen_min_force_n: float = 10.0  # |Z| (depth), max |X|, |Y| (DVL): the axis is commanded to move
    frozen_min_moment_n_m: float = 2.0  # |N| (heading)
    enabled: bool = True


def wrapped(d: float) -> float:
    """An angle difference wrapped to (-pi, pi]."""
    w = math.remainder(d, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


def step_size(previous: tuple[float, ...], value: tuple[float, ...], angle: bool = False) -> float:
    """The largest component of the step from ``previous`` to ``value`` (wrapped for an angle)."""
    if len(value) == 1:  # depth, heading: every tick, kept cheap
        d = value[0] - previous[0]
        return abs(wrapped(d) if angle else d)
    if angle:
        return max(abs(wrapped(v - p)) for p, v in zip(previous, value))
    return max(abs(v - p) for p, v in zip(previous, value))


class SampleClock:
    """One sender's sample times (seconds on its own clock) mapped onto the receive clock.

    ``judged(sample_s, recv_s)``: ``sample_s + offset`` with ``offset`` the smallest
    ``recv - sample`` seen since the last re-anchor (the delivery with the least latency), so
    the mapped time is never after ``recv_s``; differences between mapped times are the
    sender's own sample intervals. Never more than ``MAX_SAMPLE_LAG_S`` before ``recv_s``
    either: a sample that would lag further raises the offset to that lag (a sender whose
    stamps advance slower than time, then catch up, would otherwise open the band by the lag
    it built). ``recv_s`` itself when ``sample_s`` is not a finite number,
    or is not after the previous sample time (reboot, wrap, reordering, a stuck clock): the
    offset is then re-anchored on this sample.
    """

    __slots__ = ("offset", "last_sample_s")

    def __init__(self) -> None:
        self.offset = math.nan
        self.last_sample_s = math.nan

    def judged(self, sample_s: float, recv_s: float) -> float:
        if not (math.isfinite(sample_s) and math.isfinite(recv_s)):
            self.offset = self.last_sample_s = math.nan
            return recv_s
        offset = recv_s - sample_s
        last = self.last_sample_s
        self.last_sample_s = sample_s
        if not sample_s > last or self.offset != self.offset:  # backward, repeated, or no anchor yet
            self.offset = offset
            return recv_s
        if offset < self.offset:
            self.offset = offset
            return recv_s
        if offset - self.offset > MAX_SAMPLE_LAG_S:  # lagging its receipt too far: slid along
            self.offset = offset - MAX_SAMPLE_LAG_S
        return sample_s + self.offset


@dataclass(frozen=True, slots=True)
class _Spec:
    name: str  # depth | heading | dvl
    spike_cause: str
    frozen_cause: str
    unit: str  # of the value and the step
    rate_unit: str
    scale: float  # display scale (rad -> deg)
    angle: bool


SPECS = {
    "depth": _Spec("depth", "depth_spike", "depth_frozen", "m", "m/s", 1.0, False),
    "heading": _Spec("heading", "heading_jump", "heading_frozen", "deg", "deg/s", 180.0 / math.pi, True),
    "dvl": _Spec("dvl", "dvl_spike", "dvl_frozen", "m/s", "m/s^2", 1.0, False),
}


class SignalCheck:
    """The checks of one signal over its samples; ``check`` says whether to accept a sample."""

    def __init__(self, spec: _Spec, max_rate: float, tolerance: float, settings: SensorCheckSettings,
                 max_spin: float = 0.0) -> None:
        self.spec = spec
        self.max_rate = max_rate  # in the signal's own units (rad/s for the heading)
        self.max_spin = max_spin  # the most a measured rate widens the band to (0: never)
        self.tolerance = tolerance
        self.settings = settings
        self._cap = settings.persist_s
        self.clock = SampleClock()  # kept across resets: it is about the sender's clock
        self.reset()
        self.events: list[tuple[float, str, str]] = []

    def reset(self) -> None:
        self.good: tuple[float, ...] | None = None  # the last accepted value and its time
        self.good_t = math.nan
        self.good_tj = math.nan  # its sample time on the receive clock (SampleClock): the rate limits
        self.good_rate = 0.0  # |measured rate| at it (gyro), for the band
        self._reject_since: float | None = None  # receive time of the first rejection of the run
        self._reject_since_j = math.nan  # the same, sample time (SampleClock)
        self._rejected = 0  # in this run
        self._unsummarised = 0
        self._summary_t = math.nan
        self._last_reject = ""  # what the last rejected sample was, for the cause
        self._same_since: float | None = None  # first sample time of a run of identical values
        self._same_count = 0
        self._same_t = math.nan
        self._same_commanded_s = 0.0  # of the run, the time the axis was commanded to move
        self._last_value: tuple[float, ...] | None = None
        self.spike_cause = ""
        self.frozen_cause = ""
        self._dirty = False  # anything to reset when the vehicle stops being driven

    def _fmt(self, value: tuple[float, ...]) -> str:
        s = self.spec.scale
        if len(value) == 1:
            return f"{value[0] * s:.3f} {self.spec.unit}"
        return "(" + ", ".join(f"{v * s:.3f}" for v in value) + f") {self.spec.unit}"

    def check(self, value: tuple[float, ...], t_s: float, driven: bool, commanded: bool = True,
              sample_s: float = math.nan, rate: float = math.nan) -> bool:
        """One new sample ``value`` received at ``t_s``; True to accept it. ``driven``: the
        vehicle is armed and thrust is going out; ``commanded``: its force on this signal's
        axes is at least the frozen check's minimum (the signal must change); ``sample_s``: the
        sender's own time stamp of the sample (its clock, seconds; NaN: none), for the rate
        limits (module docstring, "Two clocks"); ``rate``: the signal's own measured rate of
        change (the gyro's yaw rate for the heading; NaN: none), which widens the band up to
        ``max_spin``."""
        # through the clock even unstamped (NaN): it then re-anchors, so that a stamp after a gap is
        # not mapped by an offset from before it to a time before the last accepted sample's
        tj = self.clock.judged(sample_s, t_s)
        r = abs(rate) if rate == rate else 0.0
        if not driven:
            if self._dirty:
                if self._reject_since is not None:
                    self._recovered(t_s, "not driven")
                self.reset()
            self.good, self.good_t, self.good_tj, self.good_rate = value, t_s, tj, r
            return True
        self._dirty = True
        accept = True
        good = self.good
        if good is not None:
            dt = tj - self.good_tj
            if dt < 0.0:  # an older sample (latency): nothing to judge it against
                return True
            # beyond max_rate * dt + tolerance? The time the band grows with: all of it after
            # a gap (the vehicle may have moved that far), within a run of rejections at most
            # persist_s more than at its first (a lasting offset is not let in as time passes)
            cap = dt if self._reject_since is None else self._reject_since_j - self.good_tj + self._cap
            step = step_size(good, value, self.spec.angle)
            max_rate = self.max_rate
            if self.max_spin > max_rate:  # the gyro widens the band (heading)
                fast = RATE_MARGIN * (r if r > self.good_rate else self.good_rate)
                if fast > max_rate:
                    max_rate = fast if fast < self.max_spin else self.max_spin
            if step > max_rate * (dt if dt < cap else cap) + self.tolerance:
                accept = False
                self._reject(value, t_s, tj, step, dt if dt < cap else cap, max_rate)
        if accept:
            if self._reject_since is not None:
                self._recovered(t_s, "within limits")
            if self._unsummarised:
                self._summarise(t_s)
            self.good, self.good_t, self.good_tj, self.good_rate = value, t_s, tj, r
        self._check_frozen(value, t_s, commanded)
        return accept

    def _reject(self, value: tuple[float, ...], t_s: float, tj: float, step: float, band_dt: float,
                max_rate: float) -> None:
        s, spec = self.spec.scale, self.spec
        dt = tj - self.good_tj
        allowed = (max_rate * band_dt + self.tolerance) * s
        what = (f"{self._fmt(value)}, a step of {step * s:.3g} {spec.unit} in {dt:.2f} s "
                f"(at most {allowed:.3g} {spec.unit} at {max_rate * s:.4g} {spec.rate_unit})")
        self._rejected += 1
        if self._reject_since is None:
            self._reject_since, self._reject_since_j = t_s, tj
        if not t_s - self._summary_t < SUMMARY_INTERVAL_S:  # never reported, or a second ago
            more = f" ({self._unsummarised} more since the last report)" if self._unsummarised else ""
            assert self.good is not None
            self.events.append((t_s, "warning", f"{spec.name} sample rejected: {what}; holding "
                                                f"{self._fmt(self.good)}{more}"))
            self._unsummarised = 0
            self._summary_t = t_s
        else:
            self._unsummarised += 1
        held = t_s - self._reject_since
        if held >= self.settings.persist_s:
            self.spike_cause = f"{spec.spike_cause}: {what}; rejected for {held:.2f} s ({self._rejected} samples)"

    def _recovered(self, t_s: float, why: str) -> None:
        """A sample accepted after rejected ones: an event when the run had become a cause."""
        assert self._reject_since is not None
        if self.spike_cause:
            self.events.append((t_s, "info", f"{self.spec.name} samples accepted again ({why}) after "
                                             f"{self._rejected} rejected over {t_s - self._reject_since:.2f} s"))
        self._reject_since = None
        self._rejected = 0
        self.spike_cause = ""

    def _summarise(self, t_s: float) -> None:
        """The rejections not reported one by one, once a second at most."""
        if self._unsummarised and t_s - self._summary_t >= SUMMARY_INTERVAL_S:
            self.events.append((t_s, "warning", f"{self.spec.name}: {self._unsummarised} more samples rejected "
                                                f"in {t_s - self._summary_t:.1f} s"))
            self._unsummarised = 0
            self._summary_t = t_s

    def _check_frozen(self, value: tuple[float, ...], t_s: float, commanded: bool) -> None:
        """A run of bit-identical samples; its clock runs only while the axis is commanded (a
        quantised sensor on a vehicle at rest may well repeat itself)."""
        st = self.settings
        if st.frozen_s <= 0.0:
            return
        if value != self._last_value or self._same_since is None:
            self._last_value = value
            self._same_since = self._same_t = t_s
            self._same_count = 1
            self._same_commanded_s = 0.0
            if self.frozen_cause:
                self.events.append((t_s, "info", f"{self.spec.name} is changing again"))
            self.frozen_cause = ""
            return
        self._same_count += 1
        if commanded:
            self._same_commanded_s += t_s - self._same_t
        self._same_t = t_s
        held = self._same_commanded_s
        if held >= st.frozen_s and self._same_count >= st.frozen_min_samples:
            if not self.frozen_cause:
                self.events.append((t_s, "error", f"{self.spec.name} frozen at {self._fmt(value)}"))
            self.frozen_cause = (f"{self.spec.frozen_cause}: {self._fmt(value)} unchanged over {self._same_count} "
                                 f"samples, {held:.2f} s of them commanded to move (limit {st.frozen_s:g} s)")


class SensorChecks:
    """The checks of depth, heading and DVL velocity (see the module's docstring)."""

    def __init__(self, settings: SensorCheckSettings = SensorCheckSettings()) -> None:
        self.settings = s = settings
        self.depth = SignalCheck(SPECS["depth"], s.max_depth_rate_m_s, s.depth_tolerance_m, s)
        self.heading = SignalCheck(SPECS["heading"], math.radians(s.max_yaw_rate_deg_s),
                                   math.radians(s.heading_tolerance_deg), s, math.radians(s.max_spin_rate_deg_s))
        self.dvl = SignalCheck(SPECS["dvl"], s.max_acceleration_m_s2, s.dvl_tolerance_m_s, s)
        self.signals = (self.depth, self.heading, self.dvl)

    def causes(self) -> tuple[str, ...]:
        """The failsafe causes now: persistent rejections and frozen signals."""
        depth, heading, dvl = self.signals
        if not (depth.spike_cause or depth.frozen_cause or heading.spike_cause or heading.frozen_cause
                or dvl.spike_cause or dvl.frozen_cause):
            return ()  # the common tick (once a tick: no generator for nothing)
        return tuple(c for sig in self.signals for c in (sig.spike_cause, sig.frozen_cause) if c)

    def drain_events(self) -> list[tuple[float, str, str]]:
        out: list[tuple[float, str, str]] = []
        for sig in self.signals:
            if sig.events:
                out.extend(sig.events)
                sig.events = []
        return out
