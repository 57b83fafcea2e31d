"""Vehicle files: rigid body, hydrodynamics, thrusters, thrust curve and sensors of one ROV.

A vehicle TOML (see ``configs/vehicles/``) holds, in SI units with Fossen's signs:

    name, description, mass_kg, inertia_kg_m2 = [Ixx, Iyy, Izz], r_g_m, r_b_m, weight_n, buoyancy_n,
    hull_height_m (free surface: buoyancy scales with the submerged part of this height)
    [added_mass]         X_udot Y_vdot Z_wdot K_pdot M_qdot N_rdot    (kg, kg m^2; <= 0)
    [linear_damping]     X_u Y_v Z_w K_p M_q N_r                      (N s/m, N m s/rad; <= 0)
    [quadratic_damping]  X_uu Y_vv Z_ww K_pp M_qq N_rr                (N s^2/m^2, ...; <= 0)
                         (X_uu stands for X_u|u|: the force is X_u|u| u |u|)
    [[thrusters]]        name, position_m, direction, reversed, time_constant_s
    [thrust_curve]       pwm_us (strictly increasing, 1100..1900), thrust_n (same length,
                         non-decreasing, zero at 1500 us)
    allocation_matrix    optional, 6 rows (X Y Z K M N) of one column per thruster; without
                         it the matrix is built from the geometry, column i = [e_i; r_i x e_i]
    [sensors.depth] [sensors.ahrs] [sensors.dvl]   optional overrides of vehicle.params defaults

Positions are metres from the body origin in the FRD body frame; a thruster's ``direction``
is the way positive thrust pushes (normalised on load). Errors raise ConfigError naming the
file, the key, the value and what was expected.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import (
    AfterValidator,
    Field,
    StrictBool,
    StrictFloat,
    StrictStr,
    ValidationInfo,
    field_validator,
    model_validator,
)

from station.config.base import ConfigModel, load_model
from station.paths import shipped
from vehicle.params import (
    DEFAULT_HULL_HEIGHT_M,
    DEFAULT_TIME_CONSTANT_S,
    AhrsParams,
    DepthSensorParams,
    DvlParams,
    SensorSuiteParams,
    ThrustCurve,
    ThrusterParams,
    VehicleParams,
)

GRAVITY_M_S2 = 9.80665
PWM_NEUTRAL_US = 1500.0
PWM_HALF_RANGE_US = 400.0
CONTROLLED_ROWS = (0, 1, 2, 5)  # X, Y, Z, N: the axes the 4-DOF law controls

_FOSSEN_SIGN = (
    "expected a value <= 0: hydrodynamic derivatives use Fossen's sign convention, negative "
    "for a passive hull (the force opposes the motion); write a published magnitude with a minus sign"
)


def _fossen_sign(value: float) -> float:
    if value > 0.0:
        raise ValueError(_FOSSEN_SIGN)
    return value


Fossen = Annotated[StrictFloat, AfterValidator(_fossen_sign)]
Position = Annotated[StrictFloat, Field(ge=-5.0, le=5.0)]
Vec3Position = tuple[Position, Position, Position]
Positive = Annotated[StrictFloat, Field(gt=0.0)]
NonNegative = Annotated[StrictFloat, Field(ge=0.0)]
Probability = Annotated[StrictFloat, Field(ge=0.0, le=1.0)]
Rate = Annotated[StrictFloat, Field(gt=0.0, le=1000.0)]
Latency = Annotated[StrictFloat, Field(ge=0.0, le=2.0)]


def thruster_matrix(positions: np.ndarray | list[Any], directions: np.ndarray | list[Any]) -> np.ndarray:
    """Allocation matrix B (6, n) of thrusters at ``positions`` (n, 3) pushing along
    ``directions`` (n, 3), body FRD, metres: column i = [e_i; r_i x e_i], so tau = B f."""
    r = np.asarray(positions, dtype=float)
    e = np.asarray(directions, dtype=float)
    if r.ndim != 2 or r.shape[1] != 3 or e.shape != r.shape:
        raise ValueError(f"positions {r.shape} and directions {e.shape}: expected two (n, 3) arrays")
    return np.concatenate((e, np.cross(r, e)), axis=1).T


class AddedMass(ConfigModel):
    """Added-mass derivatives (kg, kg m^2), Fossen signs: M_A = -diag(...)."""

    X_udot: Fossen
    Y_vdot: Fossen
    Z_wdot: Fossen
    K_pdot: Fossen
    M_qdot: Fossen
    N_rdot: Fossen

    def values(self) -> tuple[float, ...]:
        return (self.X_udot, self.Y_vdot, self.Z_wdot, self.K_pdot, self.M_qdot, self.N_rdot)


class LinearDamping(ConfigModel):
    """Linear damping derivatives (N s/m, N m s/rad), Fossen signs."""

    X_u: Fossen
    Y_v: Fossen
    Z_w: Fossen
    K_p: Fossen
    M_q: Fossen
    N_r: Fossen

    def values(self) -> tuple[float, ...]:
        return (self.X_u, self.Y_v, self.Z_w, self.K_p, self.M_q, self.N_r)


class QuadraticDamping(ConfigModel):
    """Quadratic damping derivatives X_u|u| ... N_r|r| (written X_uu ... N_rr), Fossen signs."""

    X_uu: Fossen
    Y_vv: Fossen
    Z_ww: Fossen
    K_pp: Fossen
    M_qq: Fossen
    N_rr: Fossen

    def values(self) -> tuple[float, ...]:
        return (self.X_uu, self.Y_vv, self.Z_ww, self.K_pp, self.M_qq, self.N_rr)


def _normalised(direction: tuple[float, float, float]) -> tuple[float, float, float]:
    norm = math.sqrt(sum(c * c for c in direction))
    if norm < 1e-9:
        raise ValueError("expected a non-zero direction vector (the way positive thrust pushes)")
    return (direction[0] / norm, direction[1] / norm, direction[2] / norm)


class ThrusterConfig(ConfigModel):
    name: Annotated[StrictStr, Field(min_length=1)]
    position_m: Vec3Position
    direction: Annotated[tuple[StrictFloat, StrictFloat, StrictFloat], AfterValidator(_normalised)]
    reversed: StrictBool = False
    time_constant_s: Annotated[StrictFloat, Field(gt=0.0, le=5.0)] = DEFAULT_TIME_CONSTANT_S

    def to_params(self) -> ThrusterParams:
        return ThrusterParams(self.name, self.position_m, self.direction, self.reversed, self.time_constant_s)


class ThrustCurveConfig(ConfigModel):
    """Static thrust (N) against ESC pulse width (us); stored as normalised command
    (us - 1500) / 400."""

    pwm_us: Annotated[list[Annotated[StrictFloat, Field(ge=1100.0, le=1900.0)]], Field(min_length=2)]
    thrust_n: list[StrictFloat]

    @field_validator("pwm_us")
    @classmethod
    def _pwm(cls, values: list[float]) -> list[float]:
        if any(b <= a for a, b in itertools.pairwise(values)):
            raise ValueError("expected strictly increasing pulse widths")
        if not values[0] <= PWM_NEUTRAL_US <= values[-1]:
            raise ValueError("expected the table to span the neutral pulse width 1500 us")
        return values

    @field_validator("thrust_n")
    @classmethod
    def _thrust(cls, values: list[float], info: ValidationInfo) -> list[float]:
        pwm = info.data.get("pwm_us")
        if pwm is None:
            return values
        if len(values) != len(pwm):
            raise ValueError(f"expected one thrust per pwm_us entry ({len(pwm)}), got {len(values)}")
        if any(b < a for a, b in itertools.pairwise(values)):
            raise ValueError("expected thrust non-decreasing with pulse width (monotone curve)")
        at_neutral = float(np.interp(PWM_NEUTRAL_US, pwm, values))
        if abs(at_neutral) > 1e-9:
            raise ValueError(f"expected zero thrust at 1500 us, the curve gives {at_neutral:g} N there")
        return values

    def to_curve(self) -> ThrustCurve:
        command = tuple((us - PWM_NEUTRAL_US) / PWM_HALF_RANGE_US for us in self.pwm_us)
        return ThrustCurve(command=command, thrust_n=tuple(self.thrust_n))


_DEPTH, _AHRS, _DVL = DepthSensorParams(), AhrsParams(), DvlParams()


class DepthSensorConfig(ConfigModel):
    rate_hz: Rate = _DEPTH.rate_hz
    noise_sd_m: NonNegative = _DEPTH.noise_sd_m
    bias_m: Annotated[StrictFloat, Field(ge=-5.0, le=5.0)] = _DEPTH.bias_m
    latency_s: Latency = _DEPTH.latency_s
    dropout_probability: Probability = _DEPTH.dropout_probability

    def to_params(self) -> DepthSensorParams:
        return DepthSensorParams(**self.model_dump())


class AhrsConfig(ConfigModel):
    rate_hz: Rate = _AHRS.rate_hz
    heading_noise_sd_rad: NonNegative = _AHRS.heading_noise_sd_rad
    heading_bias_rad: Annotated[StrictFloat, Field(ge=-math.pi, le=math.pi)] = _AHRS.heading_bias_rad
    yaw_rate_noise_sd_rad_s: NonNegative = _AHRS.yaw_rate_noise_sd_rad_s
    latency_s: Latency = _AHRS.latency_s
    dropout_probability: Probability = _AHRS.dropout_probability
    attitude_noise_sd_rad: NonNegative = _AHRS.attitude_noise_sd_rad
    yaw_rate_bias_rad_s: Annotated[StrictFloat, Field(ge=-1.0, le=1.0)] = _AHRS.yaw_rate_bias_rad_s

    def to_params(self) -> AhrsParams:
        return AhrsParams(**self.model_dump())


class DvlConfig(ConfigModel):
    rate_hz: Rate = _DVL.rate_hz
    noise_sd_m_s: NonNegative = _DVL.noise_sd_m_s
    bias_m_s: Annotated[StrictFloat, Field(ge=-1.0, le=1.0)] = _DVL.bias_m_s
    latency_s: Latency = _DVL.latency_s
    min_altitude_m: NonNegative = _DVL.min_altitude_m
    max_altitude_m: Positive = _DVL.max_altitude_m
    min_depth_m: NonNegative = _DVL.min_depth_m
    dropout_probability: Probability = _DVL.dropout_probability
    burst_period_s: Positive = _DVL.burst_period_s
    burst_length_s: NonNegative = _DVL.burst_length_s
    water_depth_m: Positive = _DVL.water_depth_m
    altitude_noise_sd_m: NonNegative = _DVL.altitude_noise_sd_m

    @model_validator(mode="after")
    def _ranges(self) -> DvlConfig:
        if self.max_altitude_m <= self.min_altitude_m:
            raise ValueError(
                f"max_altitude_m = {self.max_altitude_m!r}: expected more than min_altitude_m ({self.min_altitude_m})"
            )
        if self.burst_length_s >= self.burst_period_s:
            raise ValueError(
                f"burst_length_s = {self.burst_length_s!r}: expected less than burst_period_s ({self.burst_period_s})"
            )
        return self

    def to_params(self) -> DvlParams:
        return DvlParams(**self.model_dump())


class SensorsConfig(ConfigModel):
    depth: DepthSensorConfig = DepthSensorConfig()
    ahrs: AhrsConfig = AhrsConfig()
    dvl: DvlConfig = DvlConfig()

    def to_params(self) -> SensorSuiteParams:
        return SensorSuiteParams(self.depth.to_params(), self.ahrs.to_params(), self.dvl.to_params())


def _controllable_rank(matrix: np.ndarray) -> int:
    return int(np.linalg.matrix_rank(matrix[list(CONTROLLED_ROWS)], tol=1e-6))


_SINGULAR = (
    "the rows X, Y, Z, N have rank {rank} < 4 (singular): the vehicle could not be controlled in "
    "surge, sway, heave and yaw"
)


class VehicleConfig(ConfigModel):
    """One vehicle file. ``to_params()`` gives what the simulator consumes."""

    name: Annotated[StrictStr, Field(min_length=1)]
    description: StrictStr = ""
    mass_kg: Annotated[StrictFloat, Field(gt=0.0, le=10000.0)]
    inertia_kg_m2: tuple[Positive, Positive, Positive]
    r_g_m: Vec3Position
    r_b_m: Vec3Position
    weight_n: Positive
    buoyancy_n: Positive
    added_mass: AddedMass
    linear_damping: LinearDamping
    quadratic_damping: QuadraticDamping
    thrusters: Annotated[list[ThrusterConfig], Field(min_length=1, max_length=32)]
    thrust_curve: ThrustCurveConfig
    allocation_matrix: list[list[StrictFloat]] | None = None
    sensors: SensorsConfig = SensorsConfig()
    hull_height_m: Annotated[StrictFloat, Field(ge=0.0, le=10.0)] = DEFAULT_HULL_HEIGHT_M

    @field_validator("thrusters")
    @classmethod
    def _unique_names(cls, thrusters: list[ThrusterConfig]) -> list[ThrusterConfig]:
        names = [t.name for t in thrusters]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ValueError(f"expected unique thruster names, repeated: {', '.join(duplicates)}")
        return thrusters

    @field_validator("allocation_matrix")
    @classmethod
    def _matrix(cls, rows: list[list[float]] | None, info: ValidationInfo) -> list[list[float]] | None:
        if rows is None:
            return None
        thrusters = info.data.get("thrusters")
        n = len(thrusters) if thrusters is not None else len(rows[0]) if rows else 0
        widths = sorted({len(r) for r in rows})
        if len(rows) != 6 or widths != [n]:
            raise ValueError(
                f"expected 6 rows (X, Y, Z, K, M, N) of {n} columns (one per thruster), "
                f"got {len(rows)} rows of {'/'.join(map(str, widths)) or 0} columns"
            )
        rank = _controllable_rank(np.asarray(rows, dtype=float))
        if rank < 4:
            raise ValueError("expected a matrix of full rank in X, Y, Z, N: " + _SINGULAR.format(rank=rank))
        return rows

    @model_validator(mode="after")
    def _cross_checks(self) -> VehicleConfig:
        expected_w = self.mass_kg * GRAVITY_M_S2
        if abs(self.weight_n - expected_w) > 0.05 * expected_w:
            raise ValueError(
                f"weight_n = {self.weight_n!r}: expected about mass_kg * g = {expected_w:.1f} N (within 5 %)"
            )
        if self.allocation_matrix is None:
            rank = _controllable_rank(self.geometry_matrix())
            if rank < 4:
                raise ValueError(
                    f"thrusters = <{len(self.thrusters)} thrusters>: expected a geometry whose matrix "
                    "[e; r x e] has full rank in X, Y, Z, N (or an explicit allocation_matrix): "
                    + _SINGULAR.format(rank=rank)
                )
        return self

    def geometry_matrix(self) -> np.ndarray:
        """B (6, n) from the thrusters' positions and directions."""
        return thruster_matrix([t.position_m for t in self.thrusters], [t.direction for t in self.thrusters])

    def allocation_array(self) -> np.ndarray:
        """B (6, n): the explicit allocation_matrix if the file has one, else the geometry's."""
        if self.allocation_matrix is not None:
            return np.asarray(self.allocation_matrix, dtype=float)
        return self.geometry_matrix()

    def to_params(self) -> VehicleParams:
        return VehicleParams(
            name=self.name,
            mass_kg=self.mass_kg,
            inertia_kg_m2=self.inertia_kg_m2,
            r_g_m=self.r_g_m,
            r_b_m=self.r_b_m,
            weight_n=self.weight_n,
            buoyancy_n=self.buoyancy_n,
            added_mass=self.added_mass.values(),
            linear_damping=self.linear_damping.values(),
            quadratic_damping=self.quadratic_damping.values(),
            thrusters=tuple(t.to_params() for t in self.thrusters),
            thrust_curve=self.thrust_curve.to_curve(),
            allocation_matrix=tuple(tuple(float(x) for x in row) for row in self.allocation_array()),
            sensors=self.sensors.to_params(),
            hull_height_m=self.hull_height_m,
        )


def vehicle_path(path_or_name: str | Path) -> Path:
    """A path as given, or a bare name resolved to ``configs/vehicles/<name>.toml``."""
    return shipped("vehicles", path_or_name)


def load_vehicle(path_or_name: str | Path) -> VehicleConfig:
    """Read and validate a vehicle file (path or shipped name). Raises ConfigError."""
    return load_model(VehicleConfig, vehicle_path(path_or_name))
