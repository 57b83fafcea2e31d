"""State estimation from the latest measurements: what the controller acts on.

Depth and heading are taken as measured (with their ages); north and east come from DVL
dead reckoning, the DVL's body velocity (u, v, w) rotated into NED by the measured roll,
pitch and heading (so a pitched descent does not fold w into the horizontal) and integrated
at the tick rate; heave velocity comes from the DVL when it is valid and otherwise from the
depth derivative, low-pass filtered. Each signal is flagged stale when its age exceeds its
limit; a stale DVL contributes no motion (north/east hold, u/v decay to zero with the
filter's time constant), and the safety monitor decides what staleness means. The DVL's age
is that of its last *valid* report: a report without bottom lock holds the last velocity.

Each new sample passes the plausibility checks first (station/sensor_checks.py): a spike or
jump beyond what the vehicle can do is rejected and the last accepted sample held (its age
grows); a value frozen while the vehicle is driven is a cause. The causes are in
:attr:`EstimatedState.sensor_causes`, the supervisor decides what they mean; the loop tells the
estimator whether the vehicle is being driven (:attr:`Estimator.driven`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from drivers.messages import Measurement, positional_maker
from station.sensor_checks import SensorChecks, SensorCheckSettings


@dataclass(frozen=True, slots=True)
class EstimatorSettings:
    depth_stale_s: float = 0.5
    attitude_stale_s: float = 0.5
    dvl_stale_s: float = 1.0
    depth_rate_cutoff_hz: float = 2.0  # low-pass on the depth derivative (fallback heave speed)
    attitude_rate_cutoff_hz: float = 5.0  # low-pass on the roll and pitch derivatives
    velocity_decay_s: float = 1.0  # u, v decay toward zero while the DVL is stale
    checks: SensorCheckSettings = field(default_factory=SensorCheckSettings)  # spikes, jumps, frozen values


@dataclass(frozen=True, slots=True)
class EstimatedState:
    """The vehicle state for the control law, NED / FRD, SI units.

    north_m, east_m: dead-reckoned position from the start; depth_m positive down;
    heading_rad in (-pi, pi]; u, v, w (m/s) body velocity; r (rad/s) yaw rate.
    """

    time_s: float
    north_m: float
    east_m: float
    depth_m: float
    heading_rad: float
    u_m_s: float
    v_m_s: float
    w_m_s: float
    r_rad_s: float
    depth_age_s: float
    attitude_age_s: float
    dvl_age_s: float
    depth_stale: bool
    heading_stale: bool
    dvl_stale: bool
    heave_source: str  # "dvl" or "depth"
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    roll_rate_rad_s: float = 0.0  # differentiated attitude, low-pass filtered
    pitch_rate_rad_s: float = 0.0
    # persistent sensor faults (station/sensor_checks.py): depth_spike, heading_jump, dvl_spike,
    # depth_frozen, heading_frozen, dvl_frozen, each with its measured value
    sensor_causes: tuple[str, ...] = ()

    @property
    def position(self) -> tuple[float, float, float, float]:
        return (self.north_m, self.east_m, self.depth_m, self.heading_rad)

    @property
    def velocity(self) -> tuple[float, float, float, float]:
        return (self.u_m_s, self.v_m_s, self.w_m_s, self.r_rad_s)

    def is_finite(self) -> bool:
        """Position and velocity all finite (several times a tick: no tuples, no generator)."""
        isfinite = math.isfinite
        return (isfinite(self.north_m) and isfinite(self.east_m) and isfinite(self.depth_m)
                and isfinite(self.heading_rad) and isfinite(self.u_m_s) and isfinite(self.v_m_s)
                and isfinite(self.w_m_s) and isfinite(self.r_rad_s))


_STATE_FIELDS = ("time_s", "north_m", "east_m", "depth_m", "heading_rad", "u_m_s", "v_m_s", "w_m_s", "r_rad_s",
                 "depth_age_s", "attitude_age_s", "dvl_age_s", "depth_stale", "heading_stale", "dvl_stale",
                 "heave_source", "roll_rad", "pitch_rad", "roll_rate_rad_s", "pitch_rate_rad_s", "sensor_causes")
_make_state = positional_maker(EstimatedState)


def body_to_horizontal(u: float, v: float, w: float, roll_rad: float, pitch_rad: float, heading_rad: float) -> tuple[float, float]:
    """North and east velocity (m/s) of a body-frame velocity (u, v, w, m/s) at the attitude
    (roll, pitch, heading in rad; ZYX Euler angles): the first two rows of R_z(psi) R_y(theta)
    R_x(phi). A non-finite roll or pitch counts as level (the heading alone)."""
    phi = roll_rad if math.isfinite(roll_rad) else 0.0
    theta = pitch_rad if math.isfinite(pitch_rad) else 0.0
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(heading_rad), math.sin(heading_rad)
    north = cp * ct * u + (cp * st * sf - sp * cf) * v + (cp * st * cf + sp * sf) * w
    east = sp * ct * u + (sp * st * sf + cp * cf) * v + (sp * st * cf - cp * sf) * w
    return north, east


class Estimator:
    """Latest values with ages; DVL dead reckoning; depth-derivative fallback for heave."""

    def __init__(
        self,
        settings: EstimatorSettings = EstimatorSettings(),
        start_north_m: float = 0.0,
        start_east_m: float = 0.0,
    ) -> None:
        self.settings = settings
        self._north = start_north_m
        self._east = start_east_m
        self._u = 0.0
        self._v = 0.0
        self._w_depth = 0.0  # filtered depth derivative
        self._last_depth: float | None = None
        self._last_depth_time = math.nan
        self._last_time: float | None = None
        self._last_attitude = (math.nan, 0.0, 0.0)  # (time, roll, pitch) of the last sample
        self._dvl_valid_time = math.nan  # station time of the last valid DVL report
        self._dvl_velocity = (0.0, 0.0, 0.0)
        self._roll_rate = 0.0
        self._pitch_rate = 0.0
        self.checks = SensorChecks(settings.checks) if settings.checks.enabled else None
        self.driven = False  # set by the loop: the vehicle is armed and thrust is going out
        self.wrench: tuple[float, ...] = (0.0,) * 6  # set by the loop: the force sent, [X, Y, Z, K, M, N]
        # the samples checked: depth, attitude (heading), DVL; their times and values
        self._seen_t: list[float] = [math.nan] * 3
        self._seen_v: list[object] = [None] * 3
        self._held: list[dict[str, object] | None] = [None, None, None]  # replacements while rejecting

    def reset_position(self, north_m: float, east_m: float) -> None:
        self._north, self._east = north_m, east_m

    def update(self, m: Measurement, now_s: float) -> EstimatedState:
        s = self.settings
        causes: tuple[str, ...] = ()
        if self.checks is not None:
            m = self._checked(m, self.checks)
            causes = self.checks.causes()
        dt = 0.0 if self._last_time is None else max(0.0, now_s - self._last_time)
        self._last_time = now_s
        t = m.depth_time_s  # m.ages_s(now_s), the two used
        depth_age = math.inf if math.isnan(t) else now_s - t
        t = m.attitude_time_s
        attitude_age = math.inf if math.isnan(t) else now_s - t
        depth_stale = depth_age > s.depth_stale_s or not math.isfinite(m.depth_m)
        heading_stale = attitude_age > s.attitude_stale_s or not math.isfinite(m.heading_rad)
        # A DVL report without bottom lock carries no velocity: the last valid one is held
        # until it is older than its limit, so a dropped report or the A50's short periodic
        # gap does not stop the dead reckoning.
        if m.dvl_valid and m.dvl_time_s != self._dvl_valid_time and all(map(math.isfinite, m.dvl_velocity_m_s)):
            self._dvl_valid_time = m.dvl_time_s
            self._dvl_velocity = m.dvl_velocity_m_s
        dvl_age = now_s - self._dvl_valid_time if math.isfinite(self._dvl_valid_time) else math.inf
        dvl_stale = dvl_age > s.dvl_stale_s or (self.checks is not None and bool(self.checks.dvl.frozen_cause))

        self._update_depth_rate(m)
        self._update_attitude_rate(m)

        w_dvl = 0.0
        if not dvl_stale:
            self._u, self._v, w_dvl = self._dvl_velocity
        elif dt > 0.0:
            decay = math.exp(-dt / s.velocity_decay_s)
            self._u *= decay
            self._v *= decay
        if not dvl_stale and not heading_stale and dt > 0.0:
            d_north, d_east = body_to_horizontal(self._u, self._v, w_dvl, m.roll_rad, m.pitch_rad, m.heading_rad)
            self._north += d_north * dt
            self._east += d_east * dt

        if not dvl_stale:
            w, heave_source = w_dvl, "dvl"
        else:
            w, heave_source = self._w_depth, "depth"
        return _make_state(now_s, self._north, self._east, m.depth_m, m.heading_rad, self._u, self._v, w,
                           m.yaw_rate_rad_s, depth_age, attitude_age, dvl_age, depth_stale, heading_stale,
                           dvl_stale, heave_source, m.roll_rad, m.pitch_rad, self._roll_rate, self._pitch_rate,
                           causes)

    def drain_events(self) -> list[tuple[float, str, str]]:
        """What the plausibility checks rejected or found frozen since the last call."""
        return [] if self.checks is None else self.checks.drain_events()

    def _checked(self, m: Measurement, checks: SensorChecks) -> Measurement:
        """``m`` with each new sample checked: a rejected one replaced by the last accepted
        (depth, heading: value and time; DVL: not valid), also on the ticks that follow until a
        sample is accepted again. A new time or a new value is a new sample."""
        seen_t, seen_v, held, driven = self._seen_t, self._seen_v, self._held, self.driven
        cs, w = checks.settings, self.wrench
        force = cs.frozen_min_force_n
        t, v = m.depth_time_s, m.depth_m
        if (t != seen_t[0] or v != seen_v[0]) and math.isfinite(t) and math.isfinite(v):
            seen_t[0], seen_v[0] = t, v
            if checks.depth.check((v,), t, driven, abs(w[2]) >= force, m.depth_sample_s):
                held[0] = None
            else:
                good = checks.depth.good
                held[0] = {"depth_m": good[0] if good else math.nan, "depth_time_s": checks.depth.good_t}
        # the heading's own arrival (CAN: its frame's, not the older of it and the yaw rate's)
        t, v = m.heading_time_s, m.heading_rad
        if t != t:
            t = m.attitude_time_s  # one message carries the attitude
        if (t != seen_t[1] or v != seen_v[1]) and math.isfinite(t) and math.isfinite(v):
            seen_t[1], seen_v[1] = t, v
            if checks.heading.check((v,), t, driven, abs(w[5]) >= cs.frozen_min_moment_n_m, m.attitude_sample_s,
                                    m.yaw_rate_rad_s):
                held[1] = None
            else:
                good = checks.heading.good
                good_t = checks.heading.good_t  # the held heading's arrival: the attitude is no newer
                held[1] = {"heading_rad": good[0] if good else math.nan, "heading_time_s": good_t,
                           "attitude_time_s": m.attitude_time_s if m.attitude_time_s < good_t else good_t}
        t, uvw = m.dvl_time_s, m.dvl_velocity_m_s
        if ((t != seen_t[2] or uvw != seen_v[2]) and m.dvl_valid and math.isfinite(t)
                and all(map(math.isfinite, uvw))):
            seen_t[2], seen_v[2] = t, uvw
            commanded = abs(w[0]) >= force or abs(w[1]) >= force
            held[2] = None if checks.dvl.check(tuple(uvw), t, driven, commanded, m.dvl_sample_s) else {"dvl_valid": False}
        if held[0] is None and held[1] is None and held[2] is None:
            return m
        changes: dict[str, object] = {}
        for h in held:
            if h is not None:
                changes.update(h)
        return dataclasses.replace(m, **changes)  # type: ignore[arg-type]

    def _update_attitude_rate(self, m: Measurement) -> None:
        """Differentiate roll and pitch once per new attitude sample, low-pass filtered."""
        t_last, roll_last, pitch_last = self._last_attitude
        t = m.attitude_time_s
        if not (math.isfinite(t) and math.isfinite(m.roll_rad) and math.isfinite(m.pitch_rad)) or t == t_last:
            return
        if math.isfinite(t_last) and t > t_last:
            dt = t - t_last
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.settings.attitude_rate_cutoff_hz * dt)
            self._roll_rate += alpha * ((m.roll_rad - roll_last) / dt - self._roll_rate)
            self._pitch_rate += alpha * ((m.pitch_rad - pitch_last) / dt - self._pitch_rate)
        self._last_attitude = (t, m.roll_rad, m.pitch_rad)

    def _update_depth_rate(self, m: Measurement) -> None:
        """Differentiate depth once per new depth sample, low-pass filtered (first order)."""
        if not math.isfinite(m.depth_m) or m.depth_time_s == self._last_depth_time:
            return
        if self._last_depth is not None and m.depth_time_s > self._last_depth_time:
            dt = m.depth_time_s - self._last_depth_time
            raw = (m.depth_m - self._last_depth) / dt
            alpha = 1.0 - math.exp(-2.0 * math.pi * self.settings.depth_rate_cutoff_hz * dt)
            self._w_depth += alpha * (raw - self._w_depth)
        self._last_depth = m.depth_m
        self._last_depth_time = m.depth_time_s
