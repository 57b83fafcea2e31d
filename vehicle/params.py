"""Physical parameters of a vehicle, in SI units, Fossen notation.

Frames: NED earth frame, FRD body frame. Hydrodynamic derivatives carry Fossen's signs
(added-mass and damping derivatives are negative for a passive hull), so the added-mass
matrix is ``M_A = -diag(added_mass)`` and the damping matrix is
``D(nu) = -diag(linear_damping) - diag(quadratic_damping) * |nu|``.

These dataclasses are the vocabulary station, drivers and sim share (the simulator consumes
them, a driver reads its thruster count and directions from them); ``station.config``
builds them from a validated vehicle file. This module imports nothing else of ours.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DOF_NAMES = ("x", "y", "z", "k", "m", "n")  # surge, sway, heave, roll, pitch, yaw
DEFAULT_TIME_CONSTANT_S = 0.15  # thruster lag; a modelling choice, no published T200 figure
DEFAULT_HULL_HEIGHT_M = 0.25  # free-surface band of the buoyancy (see VehicleParams)


@dataclass(frozen=True, slots=True)
class ThrustCurve:
    """Static bollard thrust of one thruster against its normalised command.

    ``command`` is the normalised command in [-1, 1] (PWM: (us - 1500) / 400), strictly
    increasing; ``thrust_n`` the thrust in newtons at each command (monotone non-decreasing,
    zero through the deadband).
    """

    command: tuple[float, ...]
    thrust_n: tuple[float, ...]

    @property
    def max_forward_n(self) -> float:
        return max(self.thrust_n)

    @property
    def max_reverse_n(self) -> float:
        """Largest reverse thrust as a positive number of newtons."""
        return -min(self.thrust_n)


@dataclass(frozen=True, slots=True)
class ThrusterParams:
    """One thruster: where it sits, which way positive thrust pushes, how it responds."""

    name: str
    position_m: tuple[float, float, float]  # body FRD, from the body origin (CO)
    direction: tuple[float, float, float]  # unit vector of positive thrust, body FRD
    reversed: bool = False  # positive command spins it the other way (ESC/propeller handedness)
    time_constant_s: float = DEFAULT_TIME_CONSTANT_S  # first-order lag behind its command


@dataclass(frozen=True, slots=True)
class DepthSensorParams:
    """Bar30-like pressure depth sensor."""

    rate_hz: float = 20.0
    noise_sd_m: float = 0.003
    bias_m: float = 0.0
    latency_s: float = 0.05
    dropout_probability: float = 0.0


@dataclass(frozen=True, slots=True)
class AhrsParams:
    """AHRS-like heading, attitude and yaw-rate source."""

    rate_hz: float = 50.0
    heading_noise_sd_rad: float = 0.01
    heading_bias_rad: float = 0.0
    yaw_rate_noise_sd_rad_s: float = 0.002
    latency_s: float = 0.01
    dropout_probability: float = 0.0
    attitude_noise_sd_rad: float = 0.003  # roll and pitch white noise
    yaw_rate_bias_rad_s: float = 0.0


@dataclass(frozen=True, slots=True)
class DvlParams:
    """Water Linked A50-like DVL: body velocity over ground, valid only with bottom lock."""

    rate_hz: float = 8.0
    noise_sd_m_s: float = 0.003
    bias_m_s: float = 0.0
    latency_s: float = 0.05
    min_altitude_m: float = 0.05
    max_altitude_m: float = 50.0
    min_depth_m: float = 0.15  # transducers must be submerged
    dropout_probability: float = 0.01  # per report
    burst_period_s: float = 10.0  # periodic cycling: a short gap every period
    burst_length_s: float = 0.25
    water_depth_m: float = 4.0  # flat bottom at this depth (pool)
    altitude_noise_sd_m: float = 0.01


@dataclass(frozen=True, slots=True)
class SensorSuiteParams:
    depth: DepthSensorParams = field(default_factory=DepthSensorParams)
    ahrs: AhrsParams = field(default_factory=AhrsParams)
    dvl: DvlParams = field(default_factory=DvlParams)


@dataclass(frozen=True, slots=True)
class CurrentParams:
    """Water current in the NED frame: a constant part plus a slow first-order random walk."""

    velocity_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    random_sd_m_s: float = 0.0  # stationary standard deviation of the slow part
    random_time_constant_s: float = 30.0


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Rigid body, hydrodynamics, restoring forces and thrusters of one vehicle.

    Vectors over the six DOF are ordered (surge, sway, heave, roll, pitch, yaw).
    """

    name: str
    mass_kg: float
    inertia_kg_m2: tuple[float, float, float]  # Ixx, Iyy, Izz about the body origin
    r_g_m: tuple[float, float, float]  # centre of gravity, body FRD
    r_b_m: tuple[float, float, float]  # centre of buoyancy, body FRD
    weight_n: float
    buoyancy_n: float
    added_mass: tuple[float, ...]  # X_udot, Y_vdot, Z_wdot, K_pdot, M_qdot, N_rdot (Fossen sign, <= 0)
    linear_damping: tuple[float, ...]  # X_u, Y_v, Z_w, K_p, M_q, N_r (Fossen sign, <= 0)
    quadratic_damping: tuple[float, ...]  # X_u|u|, ..., N_r|r| (Fossen sign, <= 0)
    thrusters: tuple[ThrusterParams, ...]
    thrust_curve: ThrustCurve
    # tau = allocation_matrix @ f, shape (6, n_thrusters); f is the thrust along each
    # thruster's direction (after its `reversed` flag is applied to the command).
    allocation_matrix: tuple[tuple[float, ...], ...]
    sensors: SensorSuiteParams = field(default_factory=SensorSuiteParams)
    # Free surface: buoyancy scales with the submerged fraction clip(0.5 + down / hull_height,
    # 0, 1), so a positively buoyant vehicle floats at the surface; 0 disables it (always
    # fully submerged).
    hull_height_m: float = DEFAULT_HULL_HEIGHT_M

    @property
    def n_thrusters(self) -> int:
        return len(self.thrusters)

    def allocation_array(self) -> np.ndarray:
        """The allocation matrix B as a (6, n) float array."""
        return np.asarray(self.allocation_matrix, dtype=float)
