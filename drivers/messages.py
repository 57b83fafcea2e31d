"""Messages that cross the driver seam. Frozen, slotted, SI units, NED/FRD frames.

Every signal carries the station-clock time (seconds, the clock the loop runs on) at which
it was measured, or NaN when it has never arrived; ages are computed by the reader against
its own ``now``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from drivers.positional import positional_maker  # noqa: F401 - its old home (station/estimator.py imports it here)

NAN = math.nan


@dataclass(frozen=True, slots=True)
class Measurement:
    """The latest value of every vehicle signal, as the driver last received it.

    depth_m: positive down, metres below the surface.
    heading_rad: yaw in the NED frame, wrapped to (-pi, pi].
    yaw_rate_rad_s: body z rate (FRD, positive turning to starboard).
    dvl_velocity_m_s: body-frame (u, v, w) over ground, m/s; meaningful only when dvl_valid.
    altitude_m: height above the bottom from the DVL, NaN when unknown.
    *_time_s: station-clock time at which each signal was measured (NaN if never).
    attitude_time_s: of the attitude (heading, roll, pitch, yaw rate): the older arrival when
        they come in several messages (CAN frames), so that its age covers all of them.
    heading_time_s: the heading's own arrival, for the sensor checks (the heading sample's
        receive time); NaN: the same as attitude_time_s (one message carries the attitude).
    *_sample_s: the sender's own time stamp of the same sample (seconds on the vehicle's or
        the bus's clock, e.g. ATTITUDE.time_boot_ms / 1000; NaN when its message has none);
        attitude_sample_s is the heading's (its message's, beside heading_time_s).
        Untrusted and on another clock: only the sensor checks' rate limits use it, through
        station.sensor_checks.SampleClock; ages always use the *_time_s.
    """

    depth_m: float = NAN
    depth_time_s: float = NAN
    heading_rad: float = NAN
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rate_rad_s: float = NAN
    attitude_time_s: float = NAN
    heading_time_s: float = NAN
    dvl_velocity_m_s: tuple[float, float, float] = (NAN, NAN, NAN)
    dvl_valid: bool = False
    altitude_m: float = NAN
    dvl_time_s: float = NAN
    armed: bool = False  # the vehicle's own armed state as it reports it
    mode: str = ""  # the vehicle's own mode name, when it has one
    depth_sample_s: float = NAN
    attitude_sample_s: float = NAN
    dvl_sample_s: float = NAN

    def ages_s(self, now_s: float) -> tuple[float, float, float]:
        """Age in seconds of (depth, attitude, dvl) at ``now_s``; inf for a signal never seen."""
        return tuple(  # type: ignore[return-value]
            math.inf if math.isnan(t) else now_s - t
            for t in (self.depth_time_s, self.attitude_time_s, self.dvl_time_s)
        )


class OutputKind(str, Enum):
    """What a ThrusterCommands carries per thruster."""

    NORMALISED = "normalised"  # [-1, 1], 0 neutral


@dataclass(frozen=True, slots=True)
class ThrusterCommands:
    """One command per thruster in the vehicle file's order.

    normalised: each in [-1, 1] (PWM = 1500 + 400 * value), already through the inverse
    thrust curve and the thruster's reversed flag.
    pwm_us: the same commands as ESC pulse widths, 1100..1900 us.
    wrench: the body wrench [X, Y, Z, K, M, N] (N, N m) the station asked for; drivers whose
    vehicle allocates by itself (ArduSub MANUAL_CONTROL) send this instead.
    time_s: station-clock time of the tick that produced it.
    """

    normalised: tuple[float, ...]
    pwm_us: tuple[int, ...]
    wrench: tuple[float, float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    time_s: float = 0.0

    @staticmethod
    def neutral(n_thrusters: int, time_s: float = 0.0) -> ThrusterCommands:
        return ThrusterCommands(
            normalised=(0.0,) * n_thrusters, pwm_us=(1500,) * n_thrusters, time_s=time_s
        )

    @property
    def is_neutral(self) -> bool:
        return all(c == 0.0 for c in self.normalised) and all(w == 0.0 for w in self.wrench)


@dataclass(frozen=True, slots=True)
class Health:
    """Link and vehicle health as the driver sees it.

    ok: False means the station must go to failsafe (link lost, bus-off, vehicle fault).
    link_age_s: seconds since anything valid arrived from the vehicle (inf if never).
    faults: short machine-readable names of active faults ("link_lost", "leak", "bus_off", ...).
    counters: monotonically increasing counts (frames received, dropped, malformed, ...); a
        dict of its own per Health, never changed once the Health is returned (the log's
        writer thread reads it after the tick: station/telemetry.py keeps it without a copy).
    arm_blockers: conditions the driver knows make arming unsafe right now, one readable line
        each (no vehicle status yet, stream rate below its floor, vehicle parameters that
        contradict the station's files); the pre-arm check refuses while any is present.
    """

    ok: bool = True
    link_age_s: float = 0.0
    faults: tuple[str, ...] = ()
    counters: dict[str, int] = field(default_factory=dict)
    battery_v: float = NAN
    latency_s: float = NAN  # measured round trip, when the driver measures one
    detail: str = ""
    arm_blockers: tuple[str, ...] = ()


class DriverError(RuntimeError):
    """A driver could not do what was asked (open, arm, write); the station fails safe."""
