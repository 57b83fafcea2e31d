"""The simulator behind the driver protocol.

Sensors arrive at their own rates (the simulator's sensor models decide when a sample
exists); commands go through the simulated thrusters (curve, lag, saturation). Two ways to
keep time: in lockstep the station's LockstepClock calls :meth:`SimDriver.advance_to`, so
the physics advances exactly to each tick; in real time, :meth:`read` first steps the
physics up to the station clock's ``now``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from drivers.base import DriverBase
from drivers.messages import NAN, DriverError, Health, Measurement, ThrusterCommands
from drivers.positional import positional_maker
from sim.floor import FloorParams
from sim.sensors import AttitudeSample, DepthSample, DvlSample
from sim.vehicle import SimVehicle
from vehicle.params import CurrentParams, VehicleParams

# Measurement's fields: _collect builds them in this order (the sender's sample times, last
# three, stay NaN: the simulator's samples are stamped when measured, so receive time is sample
# time), health() builds Health's; tests/drivers/test_positional_order.py holds both orders
_FIELDS = tuple(f.name for f in dataclasses.fields(Measurement))
_make_measurement = positional_maker(Measurement)
_make_health = positional_maker(Health)


class SimDriverSettings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    seed: int = 0
    plant: Literal["6dof", "4dof"] = "6dof"
    physics_dt_s: float = Field(0.01, gt=0.0, le=0.05)
    current_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    current_random_sd_m_s: float = Field(0.0, ge=0.0)
    start_north_m: float = 0.0
    start_east_m: float = 0.0
    start_depth_m: float = Field(0.0, ge=0.0)
    start_heading_deg: float = 0.0
    lockstep: bool = True  # the station's LockstepClock drives the physics
    # an optional flat floor (sim.floor: a stiff spring-damper with friction, never a pass-through);
    # None: no floor, the plant as before
    floor_depth_m: float | None = Field(None, gt=0.0, le=11000.0)
    floor_stiffness_n_m: float = Field(2.0e4, gt=0.0)
    floor_friction: float = Field(0.5, ge=0.0, le=2.0)


class SimDriver(DriverBase):
    """A simulated vehicle in this process."""

    Settings = SimDriverSettings

    def __init__(
        self,
        settings: Mapping[str, object] | SimDriverSettings | None = None,
        *,
        vehicle: VehicleParams,
        now: Callable[[], float],
    ) -> None:
        if isinstance(settings, SimDriverSettings):
            self.settings = settings
        else:
            self.settings = SimDriverSettings.model_validate(dict(settings or {}))
        self.vehicle_params = vehicle
        self.n_thrusters = vehicle.n_thrusters
        self._now = now
        self.armed = False
        self._open = False
        self._latest = Measurement()
        self._values = tuple(getattr(self._latest, name) for name in _FIELDS[:12])  # all but armed, mode and the sample times
        self._writes = 0
        self._samples = 0
        self.sim: SimVehicle | None = None
        self._offset_s = 0.0  # station time = sim time + offset

    # -- lifecycle -----------------------------------------------------------------------
    def open(self) -> None:
        s = self.settings
        eta = (
            s.start_north_m,
            s.start_east_m,
            s.start_depth_m,
            0.0,
            0.0,
            math.radians(s.start_heading_deg),
        )
        current = CurrentParams(
            velocity_ned_m_s=tuple(s.current_ned_m_s),  # type: ignore[arg-type]
            random_sd_m_s=s.current_random_sd_m_s,
        )
        floor = (
            None
            if s.floor_depth_m is None
            else FloorParams(depth_m=s.floor_depth_m, stiffness_n_m=s.floor_stiffness_n_m, friction=s.floor_friction)
        )
        self.sim = SimVehicle(
            self.vehicle_params,
            seed=s.seed,
            current=current,
            physics_dt_s=s.physics_dt_s,
            model=s.plant,
            initial_eta=eta,
            floor=floor,
        )
        self._offset_s = self._now() - self.sim.time_s
        self._open = True
        self._collect()

    def close(self) -> None:
        if self.sim is not None:
            self.sim.set_commands([0.0] * self.n_thrusters)
        self.armed = False
        self._open = False

    # -- time ----------------------------------------------------------------------------
    def advance_to(self, t_s: float) -> None:
        """Step the physics to station time ``t_s`` (called by the LockstepClock)."""
        sim = self._require_open()
        dt = t_s - self._offset_s - sim.time_s
        if dt > 1e-12:
            sim.step(dt)

    # -- the protocol --------------------------------------------------------------------
    def read(self, now_s: float) -> Measurement:
        self._require_open()
        if not self.settings.lockstep:
            self.advance_to(now_s)
        self._collect()
        return self._latest

    def write(self, commands: ThrusterCommands) -> None:
        sim = self._require_open()
        if len(commands.normalised) != self.n_thrusters:
            raise DriverError(
                f"sim driver: expected {self.n_thrusters} thruster commands, got {len(commands.normalised)}"
            )
        sim.set_commands(commands.normalised if self.armed else (0.0,) * self.n_thrusters)
        self._writes += 1

    def arm(self) -> None:
        self._require_open()
        self.armed = True

    def disarm(self) -> None:
        self.armed = False
        if self.sim is not None:
            self.sim.set_commands([0.0] * self.n_thrusters)

    def health(self, now_s: float) -> Health:
        is_open = self._open
        return _make_health(is_open, 0.0, () if is_open else ("closed",),
                            {"writes": self._writes, "samples": self._samples}, NAN, NAN, "",
                            () if is_open else ("the simulator is not open",))

    # -- internals -----------------------------------------------------------------------
    def _require_open(self) -> SimVehicle:
        if self.sim is None or not self._open:
            raise DriverError("sim driver is not open")
        return self.sim

    def _collect(self) -> None:
        """Fold the sensor samples that became available into the latest-value store."""
        assert self.sim is not None
        m = self._latest
        samples = self.sim.poll_sensors()
        if not samples and m.armed == self.armed:
            return
        # the fields in Measurement's order (positional: cheaper than a dict of keywords),
        # kept beside it so that they need not be read back from it
        (depth, depth_t, heading, roll, pitch, yaw_rate, attitude_t, heading_t, dvl_v, dvl_valid, altitude,
         dvl_t) = self._values
        off = self._offset_s
        self._samples += len(samples)
        for sample in samples:
            if type(sample) is DepthSample:
                depth, depth_t = sample.depth_m, sample.time_s + off
            elif type(sample) is AttitudeSample:
                heading, roll, pitch = sample.heading_rad, sample.roll_rad, sample.pitch_rad
                yaw_rate, attitude_t = sample.yaw_rate_rad_s, sample.time_s + off
                heading_t = attitude_t  # one sample carries the attitude
            elif type(sample) is DvlSample:
                dvl_v, dvl_valid = tuple(sample.velocity_m_s), sample.valid
                altitude, dvl_t = sample.altitude_m, sample.time_s + off
        self._values = values = (depth, depth_t, heading, roll, pitch, yaw_rate, attitude_t, heading_t, dvl_v,
                                 dvl_valid, altitude, dvl_t)
        self._latest = _make_measurement(*values, self.armed, "sim", math.nan, math.nan, math.nan)
