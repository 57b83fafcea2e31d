"""What the simulated autopilot knows about itself: its estimator's view of the plant and its
battery.

Depth, attitude and heading come from the plant's sensors (Bar30, AHRS) with their noise and
latency; the climb rate and the roll/pitch rates from the plant's motion (an EKF fusing the
IMU gets those nearly right). Velocity and north/east position count as known only while the
DVL has had bottom lock within ``VELOCITY_AIDING_TIMEOUT_S``: velocity is the DVL's body
velocity rotated into NED, position the plant's (a DVL-aided EKF drifts slowly; not modelled).
"""

from __future__ import annotations

import math

import numpy as np

from sim.ardusub.modes import NavState
from sim.sensors import AttitudeSample, DepthSample, DvlSample
from sim.vehicle import SimVehicle

VELOCITY_AIDING_TIMEOUT_S = 1.0
IDLE_CURRENT_A = 0.4
INTERNAL_RESISTANCE_OHM = 0.02
GRAVITY_M_S2 = 9.80665


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation body FRD -> NED (Fossen's R(Theta), zyx Euler angles)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, -sy * cr + cy * sp * sr, sy * sr + cy * cr * sp],
            [sy * cp, cy * cr + sr * sp * sy, -cy * sr + sp * sy * cr],
            [-sp, cp * sr, cp * cr],
        ]
    )


class Estimates:
    """Latest sensor samples of one plant, and the battery model."""

    def __init__(self, plant: SimVehicle, *, full_v: float, capacity_mah: float) -> None:
        self.plant = plant
        eta = plant.eta
        self.depth = DepthSample(plant.time_s, float(eta[2]))
        self.attitude = AttitudeSample(plant.time_s, float(eta[3]), float(eta[4]), float(eta[5]), 0.0)
        self.dvl: DvlSample | None = None
        self._full_v = full_v
        self._capacity_mah = capacity_mah
        self.battery_a = IDLE_CURRENT_A
        self.consumed_mah = 0.0

    def take_samples(self) -> None:
        for sample in self.plant.poll_sensors():
            if isinstance(sample, DepthSample):
                self.depth = sample
            elif isinstance(sample, AttitudeSample):
                self.attitude = sample
            elif isinstance(sample, DvlSample) and sample.valid:
                self.dvl = sample

    def battery(self, dt_s: float) -> None:
        """Draw of the thrusters over ``dt_s``: a T200 at 16 V takes about 1.9 A * (kgf)^1.5
        (vehicle-data.md section 3 table), plus the electronics."""
        thrust_kgf = np.abs(self.plant.thrust_n) / GRAVITY_M_S2
        self.battery_a = IDLE_CURRENT_A + float(np.sum(1.9 * thrust_kgf**1.5))
        self.consumed_mah += self.battery_a * dt_s / 3.6

    @property
    def battery_v(self) -> float:
        return self._full_v - INTERNAL_RESISTANCE_OHM * self.battery_a

    @property
    def battery_remaining_pct(self) -> int:
        return max(0, min(100, int(round(100.0 * (1.0 - self.consumed_mah / self._capacity_mah)))))

    def nav(self) -> NavState:
        nu = self.plant.nu
        att = self.attitude
        climb = -float((rotation(att.roll_rad, att.pitch_rad, att.heading_rad) @ nu[0:3])[2])
        return NavState(
            depth_m=self.depth.depth_m,
            climb_m_s=climb,
            roll_rad=att.roll_rad,
            pitch_rad=att.pitch_rad,
            heading_rad=att.heading_rad,
            roll_rate_rad_s=float(nu[3]),
            pitch_rate_rad_s=float(nu[4]),
            yaw_rate_rad_s=att.yaw_rate_rad_s,
        )

    def aided(self, time_s: float) -> tuple[tuple[float, float, float], tuple[float, float]] | None:
        """(NED velocity, north/east position) while DVL-aided, else None."""
        dvl = self.dvl
        if dvl is None or time_s - dvl.time_s >= VELOCITY_AIDING_TIMEOUT_S:
            return None
        att = self.attitude
        v = rotation(att.roll_rad, att.pitch_rad, att.heading_rad) @ np.asarray(dvl.velocity_m_s)
        eta = self.plant.eta
        return (float(v[0]), float(v[1]), float(v[2])), (float(eta[0]), float(eta[1]))
