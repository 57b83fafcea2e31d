"""Simulated depth sensor, AHRS and DVL, each with its own rate, noise, bias, latency and
dropouts, driven by its own seeded ``numpy.random.Generator``.

Each sensor measures at the instants k / rate_hz (k = 1, 2, ...) of sim time. The state at
an instant is interpolated linearly between the physics steps around it, so ``time_s`` of a
sample is exactly the instant it describes; the sample becomes available ``latency_s``
later. Every instant draws the same count of random numbers whatever the state, so a run
is reproducible from its seed and the sequence of calls.

Dropouts: a depth or AHRS instant is lost (no sample) with ``dropout_probability``. The
DVL always reports, but its report is invalid (``valid=False``, velocity, altitude and
figure of merit NaN) when the transducers are near the surface (depth < ``min_depth_m``),
when the altitude above the flat bottom is outside [``min_altitude_m``, ``max_altitude_m``],
in a random single dropout, and in the last ``burst_length_s`` of every
``burst_period_s`` (the A50's periodic cycling).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vehicle.params import AhrsParams, DepthSensorParams, DvlParams, SensorSuiteParams

NAN = math.nan
_EPS_S = 1e-9


@dataclass(frozen=True, slots=True)
class DepthSample:
    """Depth below the surface (m, positive down) measured at sim time ``time_s``."""

    time_s: float
    depth_m: float


@dataclass(frozen=True, slots=True)
class AttitudeSample:
    """Roll, pitch, heading (rad, NED; heading in (-pi, pi]) and body yaw rate (rad/s)."""

    time_s: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    yaw_rate_rad_s: float


@dataclass(frozen=True, slots=True)
class DvlSample:
    """Body-frame (FRD) velocity over ground (m/s), bottom-lock flag, altitude above the
    bottom (m) and figure of merit (m/s); the numbers are NaN when ``valid`` is False."""

    time_s: float
    velocity_m_s: tuple[float, float, float]
    valid: bool
    altitude_m: float
    fom_m_s: float


Sample = DepthSample | AttitudeSample | DvlSample


def wrap_angle(angle: float) -> float:
    """Wrap an angle (rad) to (-pi, pi]."""
    return math.pi - (math.pi - angle) % (2.0 * math.pi)


class _Draws:
    """Random numbers drawn in blocks from one generator and consumed a fixed count per
    instant: one uniform (the dropout draw) and ``normals`` standard normals."""

    __slots__ = ("_block", "_gauss", "_i", "_normals", "_rng", "_uniform")

    def __init__(self, rng: np.random.Generator, normals: int, block: int = 256) -> None:
        self._rng, self._normals, self._block = rng, normals, block
        self._uniform: list[float] = []
        self._gauss: list[list[float]] = []
        self._i = block

    def next(self) -> tuple[float, list[float]]:
        if self._i >= self._block:
            self._uniform = self._rng.random(self._block).tolist()
            self._gauss = self._rng.standard_normal((self._block, self._normals)).tolist()
            self._i = 0
        i = self._i
        self._i = i + 1
        return self._uniform[i], self._gauss[i]


def _lerp(y0: Sequence[float], y1: Sequence[float], a: float, i: int) -> float:
    return y0[i] + a * (y1[i] - y0[i])


def _check(name: str, value: float, ok: bool, expected: str) -> None:
    if not ok or not math.isfinite(value):
        raise ValueError(f"{name} = {value!r}: expected {expected}")


def _check_common(prefix: str, rate_hz: float, latency_s: float, dropout: float) -> None:
    _check(f"{prefix}.rate_hz", rate_hz, rate_hz > 0.0, "a rate > 0 Hz")
    _check(f"{prefix}.latency_s", latency_s, latency_s >= 0.0, "a latency >= 0 s")
    _check(f"{prefix}.dropout_probability", dropout, 0.0 <= dropout <= 1.0, "a probability in [0, 1]")


class DepthSensor:
    """Bar30-like: depth + bias + white noise."""

    def __init__(self, params: DepthSensorParams, rng: np.random.Generator) -> None:
        _check_common("depth", params.rate_hz, params.latency_s, params.dropout_probability)
        self.params, self._draws = params, _Draws(rng, 1)
        self.rate_hz, self.latency_s = params.rate_hz, params.latency_s

    def measure(
        self, time_s: float, y0: Sequence[float], y1: Sequence[float], a: float
    ) -> DepthSample | None:
        """The sample at ``time_s``, the state a fraction ``a`` of the way from y0 to y1."""
        p = self.params
        uniform, (noise,) = self._draws.next()
        if uniform < p.dropout_probability:
            return None
        return DepthSample(time_s, _lerp(y0, y1, a, 2) + p.bias_m + p.noise_sd_m * noise)


class Ahrs:
    """AHRS-like: roll, pitch, heading and yaw rate with white noise and constant biases."""

    def __init__(self, params: AhrsParams, rng: np.random.Generator) -> None:
        _check_common("ahrs", params.rate_hz, params.latency_s, params.dropout_probability)
        self.params, self._draws = params, _Draws(rng, 4)
        self.rate_hz, self.latency_s = params.rate_hz, params.latency_s

    def measure(
        self, time_s: float, y0: Sequence[float], y1: Sequence[float], a: float
    ) -> AttitudeSample | None:
        """The sample at ``time_s``, the state a fraction ``a`` of the way from y0 to y1."""
        p = self.params
        uniform, (n_roll, n_pitch, n_head, n_rate) = self._draws.next()
        if uniform < p.dropout_probability:
            return None
        yaw = y0[5] + a * wrap_angle(y1[5] - y0[5])  # across the wrap the short way
        return AttitudeSample(
            time_s,
            _lerp(y0, y1, a, 3) + p.attitude_noise_sd_rad * n_roll,
            _lerp(y0, y1, a, 4) + p.attitude_noise_sd_rad * n_pitch,
            wrap_angle(yaw + p.heading_bias_rad + p.heading_noise_sd_rad * n_head),
            _lerp(y0, y1, a, 11) + p.yaw_rate_bias_rad_s + p.yaw_rate_noise_sd_rad_s * n_rate,
        )


class Dvl:
    """Water Linked A50-like DVL over a flat bottom at ``water_depth_m``."""

    def __init__(self, params: DvlParams, rng: np.random.Generator) -> None:
        _check_common("dvl", params.rate_hz, params.latency_s, params.dropout_probability)
        _check("dvl.burst_period_s", params.burst_period_s, params.burst_period_s > 0.0, "a period > 0 s")
        _check(
            "dvl.burst_length_s",
            params.burst_length_s,
            0.0 <= params.burst_length_s < params.burst_period_s,
            "a length >= 0 s and shorter than burst_period_s",
        )
        self.params, self._draws = params, _Draws(rng, 4)
        self.rate_hz, self.latency_s = params.rate_hz, params.latency_s

    def in_burst(self, time_s: float) -> bool:
        """True in the periodic-cycling gap: the last burst_length_s of each burst_period_s."""
        p = self.params
        if p.burst_length_s <= 0.0:
            return False
        phase = math.fmod(time_s + _EPS_S, p.burst_period_s)
        return phase >= p.burst_period_s - p.burst_length_s

    def measure(self, time_s: float, y0: Sequence[float], y1: Sequence[float], a: float) -> DvlSample:
        """The report at ``time_s``, the state a fraction ``a`` of the way from y0 to y1."""
        p = self.params
        uniform, (nu_, nv, nw, na) = self._draws.next()
        depth = _lerp(y0, y1, a, 2)
        altitude = p.water_depth_m - depth
        valid = (
            uniform >= p.dropout_probability
            and depth >= p.min_depth_m
            and p.min_altitude_m <= altitude <= p.max_altitude_m
            and not self.in_burst(time_s)
        )
        if not valid:
            return DvlSample(time_s, (NAN, NAN, NAN), False, NAN, NAN)
        sd, bias = p.noise_sd_m_s, p.bias_m_s
        velocity = (
            _lerp(y0, y1, a, 6) + bias + sd * nu_,
            _lerp(y0, y1, a, 7) + bias + sd * nv,
            _lerp(y0, y1, a, 8) + bias + sd * nw,
        )
        return DvlSample(time_s, velocity, True, altitude + p.altitude_noise_sd_m * na, sd)


class SensorSuite:
    """The three sensors of one vehicle, fed after every physics step, polled by the driver."""

    def __init__(self, params: SensorSuiteParams, rngs: Sequence[np.random.Generator]) -> None:
        depth_rng, ahrs_rng, dvl_rng = rngs
        self._sensors: tuple[DepthSensor | Ahrs | Dvl, ...] = (
            DepthSensor(params.depth, depth_rng),
            Ahrs(params.ahrs, ahrs_rng),
            Dvl(params.dvl, dvl_rng),
        )
        self._index = [1, 1, 1]  # next instant of each sensor is index / rate_hz
        self._next = [1.0 / s.rate_hz for s in self._sensors]
        self._next_any = min(self._next)
        self._pending: list[tuple[float, float, int, Sample]] = []  # heap on availability
        self._seq = 0

    def observe(self, t0: float, y0: Sequence[float], t1: float, y1: Sequence[float]) -> None:
        """Take every measurement whose instant lies in (t0, t1], the state interpolated
        between (t0, y0) and (t1, y1)."""
        if t1 + _EPS_S < self._next_any:
            return
        span = t1 - t0
        for i, sensor in enumerate(self._sensors):
            while self._next[i] <= t1 + _EPS_S:
                instant = self._next[i]
                a = min(1.0, max(0.0, (instant - t0) / span)) if span > 0.0 else 1.0
                sample = sensor.measure(instant, y0, y1, a)
                if sample is not None:
                    heapq.heappush(self._pending, (instant + sensor.latency_s, instant, self._seq, sample))
                    self._seq += 1
                self._index[i] += 1
                self._next[i] = self._index[i] / sensor.rate_hz
        self._next_any = min(self._next)

    def poll(self, now_s: float) -> list[Sample]:
        """Samples available at ``now_s`` not yet returned, oldest measurement first."""
        ready: list[tuple[float, int, Sample]] = []
        pending = self._pending
        while pending and pending[0][0] <= now_s + _EPS_S:
            _, instant, seq, sample = heapq.heappop(pending)
            ready.append((instant, seq, sample))
        ready.sort(key=lambda item: (item[0], item[1]))
        return [sample for _, _, sample in ready]
