"""The ``[driver]`` table of a station file for ``name = "mavlink"``.

A plain pydantic model (drivers do not import the station): frozen, unknown keys rejected,
finite numbers only, so ``rov-station check-config`` can validate a station file without
opening a socket.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from drivers.mavlink.wire import mavlink, parse_endpoint

DEFAULT_RATES_HZ = {
    "ATTITUDE": 20.0,
    "GLOBAL_POSITION_INT": 10.0,
    "VFR_HUD": 10.0,
    "SCALED_PRESSURE2": 10.0,
    "LOCAL_POSITION_NED": 10.0,
    "SERVO_OUTPUT_RAW": 10.0,
    "SYS_STATUS": 2.0,
    "BATTERY_STATUS": 2.0,
}
MODES = ("MANUAL", "STABILIZE", "ALT_HOLD")


def message_id(name: str) -> int:
    """The ardupilotmega message id of a message name; ValueError for an unknown name."""
    value = getattr(mavlink, f"MAVLINK_MSG_ID_{name}", None)
    if not isinstance(value, int) or name != name.upper():
        raise ValueError(f"{name!r}: expected a MAVLink message name such as ATTITUDE")
    return value


class FullScale(BaseModel):
    """Wrench (N, N m) that maps to full MANUAL_CONTROL deflection (+-1000) per axis; a key left
    out is derived from the vehicle (see drivers.mavlink.output.derived_full_scale)."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    surge_n: float | None = Field(default=None, gt=0.0)
    sway_n: float | None = Field(default=None, gt=0.0)
    heave_n: float | None = Field(default=None, gt=0.0)
    yaw_n_m: float | None = Field(default=None, gt=0.0)


class MavlinkSettings(BaseModel):
    """MAVLink driver settings. Ids, rates and timeouts in the units their names say."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    connection: str = "udpin:127.0.0.1:14550"
    system_id: int = Field(255, ge=1, le=255)  # ours; must equal the vehicle's MAV_GCS_SYSID (older: SYSID_MYGCS)
    component_id: int = Field(190, ge=0, le=255)  # MAV_COMP_ID_MISSIONPLANNER, as QGC
    target_system: int = Field(1, ge=1, le=255)  # the vehicle's SYSID_THISMAV
    target_component: int = Field(1, ge=0, le=255)  # MAV_COMP_ID_AUTOPILOT1
    output: Literal["passthrough", "manual_control"] = "manual_control"
    thruster_channels: tuple[int, ...] | None = None  # passthrough: RC channel per thruster, vehicle order
    pilot_gain: float = Field(0.5, gt=0.0, le=1.0)  # the vehicle's pilot gain (JS_GAIN_DEFAULT)
    full_scale: FullScale = FullScale()
    manual_control_shaping: Literal["linear", "thrust_curve"] = "linear"
    mode: Literal["MANUAL", "STABILIZE", "ALT_HOLD"] | None = "MANUAL"  # set on open; None: leave it
    depth_source: Literal["global_position_int", "vfr_hud", "scaled_pressure2"] = "global_position_int"
    fluid_density_kg_m3: float = Field(997.0, ge=900.0, le=1100.0)  # scaled_pressure2 only
    surface_pressure_pa: float = Field(101325.0, ge=80000.0, le=110000.0)  # scaled_pressure2 only
    dvl_source: Literal["none", "local_position_ned", "vision_speed_estimate"] = "local_position_ned"
    message_rates_hz: dict[str, float] = Field(default_factory=lambda: dict(DEFAULT_RATES_HZ))
    rate_tolerance: float = Field(0.8, gt=0.0, le=1.0)  # re-request a stream below this share of its rate
    rate_check_period_s: float = Field(3.0, ge=0.5, le=60.0)
    heartbeat_period_s: float = Field(1.0, gt=0.0, le=1.0)  # GCS heartbeat, ArduSub needs >= 1 Hz
    link_timeout_s: float = Field(1.0, gt=0.0, le=30.0)  # nothing valid for this long: link_lost
    heartbeat_timeout_s: float = Field(3.5, gt=0.0, le=60.0)
    connect_timeout_s: float = Field(10.0, gt=0.0, le=120.0)
    command_timeout_s: float = Field(1.0, gt=0.0, le=30.0)  # per attempt, waiting for COMMAND_ACK
    command_retries: int = Field(3, ge=1, le=10)
    state_timeout_s: float = Field(3.0, gt=0.0, le=30.0)  # ACK seen, waiting for the heartbeat to agree
    timesync_period_s: float = Field(1.0, ge=0.1, le=60.0)
    param_timeout_s: float = Field(1.0, gt=0.0, le=30.0)  # per PARAM_REQUEST_READ attempt
    param_retries: int = Field(3, ge=1, le=10)
    signing_key_file: str | None = None
    accept_unsigned: bool = False

    @field_validator("connection")
    @classmethod
    def _connection(cls, value: str) -> str:
        parse_endpoint(value)
        return value

    @field_validator("thruster_channels")
    @classmethod
    def _channels(cls, value: tuple[int, ...] | None) -> tuple[int, ...] | None:
        if value is None:
            return None
        if any(not 1 <= c <= 18 for c in value):
            raise ValueError(f"expected RC channels 1..18, got {list(value)}")
        if len(set(value)) != len(value):
            raise ValueError(f"expected each thruster on its own channel, got {list(value)}")
        return value

    @field_validator("message_rates_hz")
    @classmethod
    def _rates(cls, value: dict[str, float]) -> dict[str, float]:
        for name, rate in value.items():
            message_id(name)
            if not 0.0 < rate <= 200.0:
                raise ValueError(f"{name} = {rate}: expected a rate in (0, 200] Hz")
        return value

    @model_validator(mode="after")
    def _output_needs(self) -> MavlinkSettings:
        if self.output == "passthrough" and self.thruster_channels is None:
            raise ValueError(
                "thruster_channels = None: expected the RC channel of each thruster for output = passthrough"
            )
        if self.system_id == self.target_system:
            raise ValueError(f"system_id = {self.system_id}: expected a ground-station id other than the vehicle's")
        return self

    def rate_ids(self) -> dict[int, float]:
        return {message_id(name): rate for name, rate in self.message_rates_hz.items()}
