"""Sensors and the station's estimator for N vehicles at once, for the batch Monte Carlo.

Sensors (as sim.sensors models them, on the control tick grid): each sensor samples at its
own rate from the vehicle file, the first tick at or after each multiple of its period; a
sample describes the state at that tick, carries its bias and white noise, and is read on
the first tick at or after its instant plus ``latency_s``. A depth or AHRS sample is lost with its
dropout probability; a DVL report is invalid near the surface, outside its altitude range,
in a random dropout and in the periodic-cycling gap (the last ``burst_length_s`` of every
``burst_period_s``). Every vehicle draws its random numbers from its own generator, a fixed
count per tick, so a vehicle gets the same sensor stream alone or in any batch.

Estimator: station.estimator.Estimator's rules on (N,) arrays: depth, heading and yaw rate
as last received; u, v from the last valid DVL report while it is fresher than its limit, else
decaying to zero;
north/east dead reckoned from the DVL's (u, v, w) rotated by roll, pitch and heading while
the DVL and the attitude are fresh; heave
speed from the DVL, else from the low-passed depth derivative; roll and pitch rates from
the low-passed attitude derivative. The sensors are taken as warm at t = 0 (the first
samples are the initial state).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from station.estimator import EstimatorSettings
from vehicle.params import SensorSuiteParams

# random numbers per tick and vehicle: depth (1 normal), AHRS roll, pitch, heading, yaw
# rate (4), DVL u, v, w (3), then one uniform each for the depth, AHRS and DVL dropouts
NORMALS = 8
UNIFORMS = 3
BLOCK_TICKS = 256


def due_ticks(rate_hz: float, control_hz: float, steps: int) -> np.ndarray:
    """(steps,) True where a sensor of ``rate_hz`` takes a sample (every tick if faster)."""
    k = np.arange(steps)
    index = np.floor(k * rate_hz / control_hz + 1e-9)
    due = np.ones(steps, dtype=bool)
    due[1:] = index[1:] != index[:-1]
    return due


def _wrap(angle: np.ndarray) -> np.ndarray:
    return math.pi - np.mod(math.pi - angle, 2.0 * math.pi)


def body_to_horizontal(
    u: np.ndarray, v: np.ndarray, w: np.ndarray, roll: np.ndarray, pitch: np.ndarray, heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """station.estimator.body_to_horizontal on (N,) arrays: north and east velocity (m/s) of a
    body velocity (m/s) at roll, pitch, heading (rad); a non-finite roll or pitch counts as level."""
    phi = np.where(np.isfinite(roll), roll, 0.0)
    theta = np.where(np.isfinite(pitch), pitch, 0.0)
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(heading), np.sin(heading)
    north = cp * ct * u + (cp * st * sf - sp * cf) * v + (cp * st * cf + sp * sf) * w
    east = sp * ct * u + (sp * st * sf + cp * cf) * v + (sp * st * cf - cp * sf) * w
    return north, east


class BatchSensing:
    """Per tick: ``update(k, eta, nu)`` with the true (N, 6) state of tick k returns what the
    controller sees: position (N, 4) [north, east, depth, heading], velocity (N, 4)
    [u, v, w, r], and attitude (N, 4) [roll, pitch, roll rate, pitch rate] for the
    leveller."""

    def __init__(
        self,
        sensors: SensorSuiteParams,
        estimator: EstimatorSettings,
        seeds: Sequence[int],
        *,
        rate_hz: float,
        steps: int,
        start_eta: np.ndarray,
        noise: bool = True,
        compiled: bool = False,
    ) -> None:
        """``compiled``: each tick's arithmetic in :mod:`station.review.sensing_numba` (numba;
        the same bits as the numpy form, which stays the reference)."""
        self.sensors, self.est, self.noise = sensors, estimator, noise
        self.compiled = compiled
        self.n, self.dt, self.steps = len(seeds), 1.0 / rate_hz, steps
        self._gens = [np.random.default_rng(s) for s in seeds]
        self._block = np.empty((0,))
        s = sensors
        self._due = {name: due_ticks(p.rate_hz, rate_hz, steps) for name, p in (("depth", s.depth), ("ahrs", s.ahrs), ("dvl", s.dvl))}
        # a sample arrives latency_s after its instant: the first tick at or after that
        self._lag = {
            name: max(0, math.ceil(p.latency_s * rate_hz - 1e-9)) for name, p in (("depth", s.depth), ("ahrs", s.ahrs), ("dvl", s.dvl))
        }
        self._history: list[tuple[np.ndarray, np.ndarray]] = []
        self._draws: list[np.ndarray] = []
        n = self.n
        eta0 = np.broadcast_to(np.asarray(start_eta, dtype=float), (n, 6))
        self.north, self.east = eta0[:, 0].copy(), eta0[:, 1].copy()
        self.depth, self.depth_time = eta0[:, 2].copy(), np.zeros(n)
        self.roll, self.pitch = eta0[:, 3].copy(), eta0[:, 4].copy()
        self.heading, self.yaw_rate, self.ahrs_time = eta0[:, 5].copy(), np.zeros(n), np.zeros(n)
        d = sensors.dvl
        altitude0 = d.water_depth_m - eta0[:, 2]
        valid0 = (eta0[:, 2] >= d.min_depth_m) & (altitude0 >= d.min_altitude_m) & (altitude0 <= d.max_altitude_m)
        self.dvl_uvw, self.dvl_valid, self.dvl_time = np.zeros((n, 3)), valid0, np.zeros(n)
        self.dvl_valid_time = np.where(valid0, 0.0, -np.inf)
        self.u, self.v = np.zeros(n), np.zeros(n)
        # the previous sample each derivative is taken from (station: _last_depth, _last_attitude)
        self._depth_prev, self._depth_prev_time = self.depth.copy(), np.zeros(n)
        self._att_prev = (self.roll.copy(), self.pitch.copy(), np.zeros(n))
        self.w_depth, self.roll_rate, self.pitch_rate = np.zeros(n), np.zeros(n), np.zeros(n)

    def _randoms(self, k: int) -> np.ndarray:
        """(N, NORMALS + UNIFORMS) for tick k, from each vehicle's own stream."""
        i = k % BLOCK_TICKS
        if i == 0:
            ticks = min(BLOCK_TICKS, self.steps - k)
            self._block = np.stack(
                [np.concatenate((g.standard_normal((ticks, NORMALS)), g.random((ticks, UNIFORMS))), axis=1) for g in self._gens],
                axis=1,
            )
        return self._block[i]

    def _arrived(self, name: str, k: int) -> int | None:
        """Tick whose sample of ``name`` arrives at tick k (None: nothing arrives)."""
        j = k - self._lag[name]
        return j if j >= 0 and self._due[name][j] else None

    def update(self, k: int, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.compiled:
            return self._update_compiled(k, eta, nu)
        s, est, dt = self.sensors, self.est, self.dt
        now = k * dt
        self._remember(k, eta, nu)
        on = 1.0 if self.noise else 0.0

        j = self._arrived("depth", k)
        if j is not None:
            e, _ = self._history[j - k - 1]
            r = self._draws[j - k - 1]
            got = r[:, NORMALS] >= (s.depth.dropout_probability if self.noise else 0.0)
            value = e[:, 2] + on * (s.depth.bias_m + s.depth.noise_sd_m * r[:, 0])
            t_s = j * dt
            span = t_s - self._depth_prev_time
            fresh = got & (span > 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                raw = (value - self._depth_prev) / span
                alpha = 1.0 - np.exp(-2.0 * math.pi * est.depth_rate_cutoff_hz * span)
                self.w_depth = np.where(fresh, self.w_depth + alpha * (raw - self.w_depth), self.w_depth)
            self._depth_prev = np.where(fresh, value, self._depth_prev)
            self._depth_prev_time = np.where(fresh, t_s, self._depth_prev_time)
            self.depth = np.where(got, value, self.depth)
            self.depth_time = np.where(got, t_s, self.depth_time)

        j = self._arrived("ahrs", k)
        if j is not None:
            e, v = self._history[j - k - 1]
            r = self._draws[j - k - 1]
            a = s.ahrs
            got = r[:, NORMALS + 1] >= (a.dropout_probability if self.noise else 0.0)
            roll = e[:, 3] + on * a.attitude_noise_sd_rad * r[:, 1]
            pitch = e[:, 4] + on * a.attitude_noise_sd_rad * r[:, 2]
            t_s = j * dt
            roll_prev, pitch_prev, prev_time = self._att_prev
            span = t_s - prev_time
            fresh = got & (span > 0)
            with np.errstate(divide="ignore", invalid="ignore"):
                alpha = 1.0 - np.exp(-2.0 * math.pi * est.attitude_rate_cutoff_hz * span)
                self.roll_rate = np.where(fresh, self.roll_rate + alpha * ((roll - roll_prev) / span - self.roll_rate), self.roll_rate)
                self.pitch_rate = np.where(
                    fresh, self.pitch_rate + alpha * ((pitch - pitch_prev) / span - self.pitch_rate), self.pitch_rate
                )
            self._att_prev = (
                np.where(fresh, roll, roll_prev),
                np.where(fresh, pitch, pitch_prev),
                np.where(fresh, t_s, prev_time),
            )
            heading = _wrap(e[:, 5] + on * (a.heading_bias_rad + a.heading_noise_sd_rad * r[:, 3]))
            rate = v[:, 5] + on * (a.yaw_rate_bias_rad_s + a.yaw_rate_noise_sd_rad_s * r[:, 4])
            self.roll, self.pitch = np.where(got, roll, self.roll), np.where(got, pitch, self.pitch)
            self.heading, self.yaw_rate = np.where(got, heading, self.heading), np.where(got, rate, self.yaw_rate)
            self.ahrs_time = np.where(got, t_s, self.ahrs_time)

        j = self._arrived("dvl", k)
        if j is not None:
            e, v = self._history[j - k - 1]
            r = self._draws[j - k - 1]
            d = s.dvl
            t_s = j * dt
            altitude = d.water_depth_m - e[:, 2]
            valid = (e[:, 2] >= d.min_depth_m) & (altitude >= d.min_altitude_m) & (altitude <= d.max_altitude_m)
            if self.noise:
                valid &= r[:, NORMALS + 2] >= d.dropout_probability
                if d.burst_length_s > 0.0 and math.fmod(t_s + 1e-9, d.burst_period_s) >= d.burst_period_s - d.burst_length_s:
                    valid[:] = False
            uvw = v[:, :3] + on * (d.bias_m_s + d.noise_sd_m_s * r[:, 5:8])
            self.dvl_valid = valid
            self.dvl_time = np.full(self.n, t_s)
            # as the estimator: a report without bottom lock holds the last valid velocity
            self.dvl_uvw = np.where(valid[:, None], uvw, self.dvl_uvw)
            self.dvl_valid_time = np.where(valid, t_s, self.dvl_valid_time)

        # the station estimator's rules (station/estimator.py), on arrays
        dvl_stale = now - self.dvl_valid_time > est.dvl_stale_s
        heading_stale = now - self.ahrs_time > est.attitude_stale_s
        if k > 0:
            decay = math.exp(-dt / est.velocity_decay_s)
            self.u = np.where(dvl_stale, self.u * decay, self.dvl_uvw[:, 0])
            self.v = np.where(dvl_stale, self.v * decay, self.dvl_uvw[:, 1])
            move = ~dvl_stale & ~heading_stale
            d_north, d_east = body_to_horizontal(self.u, self.v, self.dvl_uvw[:, 2], self.roll, self.pitch, self.heading)
            self.north = self.north + np.where(move, d_north * dt, 0.0)
            self.east = self.east + np.where(move, d_east * dt, 0.0)
        w = np.where(dvl_stale, self.w_depth, self.dvl_uvw[:, 2])
        position = np.stack((self.north, self.east, self.depth, self.heading), axis=-1)
        velocity = np.stack((self.u, self.v, w, self.yaw_rate), axis=-1)
        attitude = np.stack((self.roll, self.pitch, self.roll_rate, self.pitch_rate), axis=-1)
        return position, velocity, attitude

    def _remember(self, k: int, eta: np.ndarray, nu: np.ndarray) -> None:
        """Tick k's true state and random draws kept for the sensors' latencies: the last
        max-lag + 1 ticks, tick k - i at index -1 - i."""
        self._history.append((eta, nu))
        self._draws.append(self._randoms(k) if self.noise else np.zeros((self.n, NORMALS + UNIFORMS)))
        if len(self._history) > max(self._lag.values()) + 1:
            del self._history[0]
            del self._draws[0]

    def _update_compiled(self, k: int, eta: np.ndarray, nu: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`update` with each sample's and the estimator's arithmetic compiled
        (station.review.sensing_numba, in place on the state arrays): the same bits."""
        from station.review import sensing_numba as compiled  # numba is imported with the first tick

        s, est, dt = self.sensors, self.est, self.dt
        now = k * dt
        self._remember(k, np.ascontiguousarray(eta, dtype=float), np.ascontiguousarray(nu, dtype=float))
        on = 1.0 if self.noise else 0.0
        j = self._arrived("depth", k)
        if j is not None:
            e, _ = self._history[j - k - 1]
            p = s.depth
            compiled.depth_sample(
                e, self._draws[j - k - 1], j * dt, on, p.bias_m, p.noise_sd_m, p.dropout_probability if self.noise else 0.0,
                -2.0 * math.pi * est.depth_rate_cutoff_hz, self.depth, self.depth_time, self._depth_prev,
                self._depth_prev_time, self.w_depth,
            )
        j = self._arrived("ahrs", k)
        if j is not None:
            e, v = self._history[j - k - 1]
            a = s.ahrs
            roll_prev, pitch_prev, prev_time = self._att_prev
            compiled.ahrs_sample(
                e, v, self._draws[j - k - 1], j * dt, on, a.attitude_noise_sd_rad, a.heading_bias_rad,
                a.heading_noise_sd_rad, a.yaw_rate_bias_rad_s, a.yaw_rate_noise_sd_rad_s,
                a.dropout_probability if self.noise else 0.0, -2.0 * math.pi * est.attitude_rate_cutoff_hz, self.roll,
                self.pitch, self.heading, self.yaw_rate, self.ahrs_time, roll_prev, pitch_prev, prev_time, self.roll_rate,
                self.pitch_rate,
            )
        j = self._arrived("dvl", k)
        if j is not None:
            e, v = self._history[j - k - 1]
            d = s.dvl
            t_s = j * dt
            gap = d.burst_length_s > 0.0 and math.fmod(t_s + 1e-9, d.burst_period_s) >= d.burst_period_s - d.burst_length_s
            compiled.dvl_sample(
                e, v, self._draws[j - k - 1], t_s, on, self.noise, gap, d.water_depth_m, d.min_depth_m, d.min_altitude_m,
                d.max_altitude_m, d.dropout_probability, d.bias_m_s, d.noise_sd_m_s, self.dvl_valid, self.dvl_time,
                self.dvl_uvw, self.dvl_valid_time,
            )
        position, velocity, attitude = np.empty((self.n, 4)), np.empty((self.n, 4)), np.empty((self.n, 4))
        compiled.estimate(
            now, k > 0, dt, math.exp(-dt / est.velocity_decay_s), est.dvl_stale_s, est.attitude_stale_s,
            self.dvl_valid_time, self.ahrs_time, self.dvl_uvw, self.w_depth, self.roll, self.pitch, self.heading,
            self.yaw_rate, self.roll_rate, self.pitch_rate, self.depth, self.north, self.east, self.u, self.v,
            position, velocity, attitude,
        )
        return position, velocity, attitude
