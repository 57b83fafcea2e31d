"""Settings of the SocketCAN driver: the ``[driver]`` table of a station file (minus ``name``).

The defaults describe the shipped ``configs/can/rov.dbc``. Every signal named in the maps is
checked against the DBC when the settings are validated, so ``rov-station check-config``
reports a misspelt signal or a unit that does not fit before any bus is opened.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Literal

import can
from cantools.database.can import Database, Signal
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.dbc import DbcError, SignalRef

# interfaces whose bitrate is not chosen by the python-can client
NO_BITRATE = {"socketcan": "set it with `ip link set can0 type can bitrate N`",
              "virtual": "a virtual bus has no bitrate",
              "socketcand": "the remote socketcand host sets it on its own interface"}

# Measurement field -> physical kind its signal must carry
MEASUREMENT_KINDS = {
    "depth_m": "length",
    "heading_rad": "angle",
    "roll_rad": "angle",
    "pitch_rad": "angle",
    "yaw_rate_rad_s": "angular_rate",
    "dvl_velocity_m_s": "velocity",
    "dvl_valid": "any",
    "dvl_fom_m_s": "velocity",
    "altitude_m": "length",
    "altitude_valid": "any",
}


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class MeasurementMap(_Frozen):
    """Which DBC signal feeds each Measurement field (None: the vehicle does not send it)."""

    depth_m: str | None = "DEPTH.Depth"
    heading_rad: str | None = "ATTITUDE.Heading"
    roll_rad: str | None = "ATTITUDE.Roll"
    pitch_rad: str | None = "ATTITUDE.Pitch"
    yaw_rate_rad_s: str | None = "ATTITUDE.YawRate"
    dvl_velocity_m_s: tuple[str, str, str] | None = (
        "DVL_VELOCITY.VelX",
        "DVL_VELOCITY.VelY",
        "DVL_VELOCITY.VelZ",
    )
    dvl_valid: str | None = "DVL_VELOCITY.Valid"
    dvl_fom_m_s: str | None = "DVL_VELOCITY.Fom"
    altitude_m: str | None = "DVL_ALTITUDE.Altitude"
    altitude_valid: str | None = "DVL_ALTITUDE.Valid"

    def refs(self) -> dict[str, SignalRef]:
        """Flat map ``field`` (``dvl_velocity_m_s[0]`` for the vector) -> signal."""
        out: dict[str, SignalRef] = {}
        for name in MEASUREMENT_KINDS:
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, tuple):
                for i, text in enumerate(value):
                    out[f"{name}[{i}]"] = SignalRef.parse(text)
            else:
                out[name] = SignalRef.parse(value)
        return out


class StatusMap(_Frozen):
    """The vehicle's heartbeat/status frame. ``faults`` are active while their signal is
    non-zero; ``armed_faults`` count only while the station is armed (a vehicle that holds
    neutral for lack of commands is a fault then, and expected before arming)."""

    message: str = "VEHICLE_STATUS"
    armed: str | None = "VEHICLE_STATUS.Armed"
    battery_v: str | None = "VEHICLE_STATUS.BatteryVoltage"
    faults: dict[str, str] = Field(
        default_factory=lambda: {
            "leak": "VEHICLE_STATUS.Leak",
            "thruster_fault": "VEHICLE_STATUS.FaultThruster",
            "sensor_fault": "VEHICLE_STATUS.FaultSensor",
            "overtemp": "VEHICLE_STATUS.FaultOvertemp",
            "vehicle_heartbeat_lost": "VEHICLE_STATUS.HeartbeatLost",
        }
    )
    armed_faults: dict[str, str] = Field(
        default_factory=lambda: {"vehicle_command_timeout": "VEHICLE_STATUS.CommandTimeout"}
    )


class CommandMap(_Frozen):
    """What the station sends: one setpoint signal per thruster (vehicle file order),
    the heartbeat's state signal, and the arm request/acknowledgement signals."""

    thrusters: tuple[str, ...] = tuple(
        f"THR_CMD_{'1_4' if i < 4 else '5_8'}.T{i + 1}" for i in range(8)
    )
    heartbeat_state: str = "STATION_HEARTBEAT.State"
    arm_request: str = "ARM_REQUEST.Request"
    arm_token: str = "ARM_REQUEST.Token"
    ack_token: str = "ARM_ACK.Token"
    ack_armed: str = "ARM_ACK.Armed"
    ack_result: str = "ARM_ACK.Result"


class DroneCanOutput(_Frozen):
    """DroneCAN ESC RawCommand profile (``output = "dronecan"``): thrusters are driven by
    ``uavcan.equipment.esc.RawCommand`` broadcasts instead of the DBC setpoint frames."""

    node_id: int = Field(default=100, ge=1, le=127)
    priority: int = Field(default=16, ge=0, le=31)
    esc_index: tuple[int, ...] | None = None  # per thruster; default 0, 1, ..., n-1

    @field_validator("esc_index")
    @classmethod
    def _unique(cls, value: tuple[int, ...] | None) -> tuple[int, ...] | None:
        if value is not None:
            if any(not 0 <= i < 20 for i in value):
                raise ValueError("expected ESC indices in 0..19 (RawCommand carries at most 20)")
            if len(set(value)) != len(value):
                raise ValueError("expected each ESC index once")
        return value


class SocketCanSettings(_Frozen):
    interface: str = "socketcan"  # any python-can interface: socketcan, virtual, socketcand, ...
    channel: str = "can0"
    bitrate: int | None = Field(None, gt=0, le=1_000_000)
    host: str = "127.0.0.1"  # socketcand only
    port: int = Field(29536, ge=1, le=65535)  # socketcand only
    dbc: str = "rov"  # shipped name, or a path (relative to the working directory)
    counter_signal: str = "Counter"  # rolling counter signal, in every message that has one
    output: Literal["dbc", "dronecan"] = "dbc"
    dronecan: DroneCanOutput = DroneCanOutput()
    heartbeat_period_s: float | None = Field(None, gt=0.0, le=1.0)  # None: the DBC cycle time
    link_timeout_s: float = Field(0.5, gt=0.0, le=10.0)  # nothing valid from the vehicle
    status_timeout_s: float = Field(1.0, gt=0.0, le=10.0)  # no vehicle heartbeat/status
    arm_timeout_s: float = Field(1.0, gt=0.0, le=10.0)
    # arming waits while the status, depth or attitude frames arrive below this share of
    # their DBC cycle rate (GenMsgCycleTime), measured over rate_window_s
    rate_floor: float = Field(0.5, gt=0.0, le=1.0)
    rate_window_s: float = Field(0.5, gt=0.0, le=10.0)
    altitude_max_age_s: float = Field(1.0, gt=0.0)
    dvl_max_fom_m_s: float | None = Field(None, gt=0.0)  # DVL invalid above this figure of merit
    battery_min_v: float | None = Field(None, gt=0.0)
    error_frames_limit: int = Field(10, ge=1)  # error frames within error_window_s -> fault
    error_window_s: float = Field(1.0, gt=0.0)
    tx_fail_limit: int = Field(5, ge=1)  # consecutive failed sends -> fault
    candump: str | None = None  # write every frame to this file in candump -L format
    measurement: MeasurementMap = MeasurementMap()
    status: StatusMap = StatusMap()
    commands: CommandMap = CommandMap()

    @field_validator("interface")
    @classmethod
    def _known_interface(cls, value: str) -> str:
        if value not in can.interfaces.VALID_INTERFACES:
            raise ValueError(
                f"expected a python-can interface, one of {', '.join(sorted(can.interfaces.VALID_INTERFACES))}"
            )
        return value

    @field_validator("bitrate")
    @classmethod
    def _bitrate_where_it_applies(cls, value: int | None, info: ValidationInfo) -> int | None:
        interface = info.data.get("interface")
        if value is not None and interface in NO_BITRATE:
            raise ValueError(
                f"not used with interface {interface!r} ({NO_BITRATE[interface]}); leave bitrate out"
            )
        return value

    @field_validator("dbc")
    @classmethod
    def _dbc_loads(cls, value: str) -> str:
        try:
            dbcmod.load_dbc(dbcmod.dbc_path(value))
        except DbcError as exc:
            raise ValueError(f"expected a readable DBC file: {exc}") from None
        return value

    @field_validator("measurement")
    @classmethod
    def _measurement_signals(cls, value: MeasurementMap, info: ValidationInfo) -> MeasurementMap:
        db = _db(info)
        if db is not None:
            for name in MEASUREMENT_KINDS:
                texts = getattr(value, name)
                if texts is None:
                    continue
                for i, text in enumerate(texts) if isinstance(texts, tuple) else [(None, texts)]:
                    field = name if i is None else f"{name}[{i}]"
                    _check(db, field, text, MEASUREMENT_KINDS[name])
        return value

    @field_validator("status")
    @classmethod
    def _status_signals(cls, value: StatusMap, info: ValidationInfo) -> StatusMap:
        db = _db(info)
        if db is None:
            return value
        _problem("message", value.message, lambda: dbcmod.message(db, value.message))
        named: list[tuple[str, str, str]] = []
        if value.armed is not None:
            named.append(("armed", value.armed, "any"))
        if value.battery_v is not None:
            named.append(("battery_v", value.battery_v, "voltage"))
        for table in ("faults", "armed_faults"):
            named += [(f"{table}.{name}", text, "any") for name, text in getattr(value, table).items()]
        for field, text, kind in named:
            ref = _check(db, field, text, kind)
            if ref.message != value.message:
                raise ValueError(f"{field} = {text!r}: expected a signal of the status message {value.message}")
        return value

    @field_validator("commands")
    @classmethod
    def _command_signals(cls, value: CommandMap, info: ValidationInfo) -> CommandMap:
        db = _db(info)
        if db is None:
            return value
        if not value.thrusters:
            raise ValueError("thrusters = []: expected one setpoint signal per thruster")
        seen: set[SignalRef] = set()
        for i, text in enumerate(value.thrusters):
            ref = _check(db, f"thrusters[{i}]", text, "any")
            if ref in seen:
                raise ValueError(f"thrusters[{i}] = {text!r}: expected each signal once")
            seen.add(ref)
            sig = dbcmod.signal(db, ref)
            _problem(f"thrusters[{i}]", text, lambda: dbcmod.thruster_unit(sig))
        for name in ("heartbeat_state", "arm_request", "arm_token", "ack_token", "ack_armed", "ack_result"):
            _check(db, name, getattr(value, name), "any")
        sent = {SignalRef.parse(t).message for t in value.thrusters}
        sent |= {SignalRef.parse(getattr(value, n)).message for n in ("heartbeat_state", "arm_request", "arm_token")}
        for name in ("ack_token", "ack_armed", "ack_result"):
            if SignalRef.parse(getattr(value, name)).message in sent:
                raise ValueError(f"{name} = {getattr(value, name)!r}: expected a signal of a frame the vehicle sends")
        return value

    @property
    def dbc_file(self) -> Path:
        return dbcmod.dbc_path(self.dbc)


def _db(info: ValidationInfo) -> Database | None:
    """The already-validated DBC (None when ``dbc`` itself failed: that error is reported)."""
    name = info.data.get("dbc")
    return None if name is None else dbcmod.load_dbc(dbcmod.dbc_path(name))


def _problem(field: str, text: object, check: Callable[[], object]) -> object:
    """Run a DBC check; its failure becomes ``field = value: expected ...``."""
    try:
        return check()
    except DbcError as exc:
        raise ValueError(f"{field} = {text!r}: {exc}") from None


def _check(db: Database, field: str, text: str, kind: str) -> SignalRef:
    """``text`` names a signal of the DBC whose unit fits ``kind``."""
    ref: SignalRef = _problem(field, text, lambda: SignalRef.parse(text))  # type: ignore[assignment]
    sig: Signal = _problem(field, text, lambda: dbcmod.signal(db, ref))  # type: ignore[assignment]
    _problem(field, text, lambda: dbcmod.si_factor(sig, kind))
    return ref
