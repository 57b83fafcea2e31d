"""The latest value of every vehicle signal, written by the receive thread, read by the station.

Every value carries the station-clock time (``now()``) at which its message was received, so
the station can compute ages, and, when its message has one, the vehicle's own time stamp
(``time_boot_ms``, ``usec``: ``Measurement.*_sample_s``), which the sensor checks' rate limits
use (a burst of queued messages received together was not measured together). Readers get
immutable snapshots; one condition variable lets a command wait for its COMMAND_ACK or for the
heartbeat to show a new state.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace

from drivers.mavlink import telemetry as tm
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.wire import Message, mavlink
from drivers.messages import Measurement

NAN = math.nan
MAX_EVENTS = 1000
MAX_PARAMS = 4096  # parameter names kept (ArduSub has about 1000); more are ignored
RATE_HISTORY = 512
WAIT_SLICE_S = 0.05
EKF_VELOCITY_OK = mavlink.EKF_VELOCITY_HORIZ
ROTATION_PITCH_270 = mavlink.MAV_SENSOR_ROTATION_PITCH_270


SEVERITY_LEVELS = ("fatal", "fatal", "error", "error", "warning", "info", "info", "debug")


def param_name(raw: object) -> str:
    """PARAM_VALUE.param_id (char[16], NUL-padded, untrusted) as text; "" when unusable."""
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    text = text.split("\x00", 1)[0].strip()
    return text if text.isprintable() and 0 < len(text) <= 16 else ""


def severity_level(severity: int) -> str:
    """MAV_SEVERITY (0 EMERGENCY .. 7 DEBUG) as a log level: fatal, error, warning, info, debug."""
    return SEVERITY_LEVELS[severity] if 0 <= severity < len(SEVERITY_LEVELS) else "info"


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    """Vehicle state beyond the Measurement, as last reported. Times: station clock, NaN = never."""

    armed: bool = False
    custom_mode: int = -1
    mode: str = ""
    system_status: int = -1
    heartbeat_time_s: float = NAN
    battery_v: float = NAN
    battery_a: float = NAN
    battery_remaining_pct: int = -1
    battery_time_s: float = NAN
    servo_us: tuple[int, ...] = ()
    servo_time_s: float = NAN


@dataclass(frozen=True, slots=True)
class Ack:
    command: int
    result: int
    time_s: float


class TelemetryStore:
    """Thread-safe latest-value store fed by :meth:`update` (one message at a time)."""

    def __init__(self, settings: MavlinkSettings) -> None:
        self._s = settings
        self._cond = threading.Condition()
        self._m = Measurement()
        self._status = VehicleStatus()
        self._ekf_velocity_ok: bool | None = None
        self._rx_times: dict[str, deque[float]] = {}
        self._rates_cache: dict[float, tuple[float, dict[str, float]]] = {}
        self._events: deque[tuple[float, str, str]] = deque(maxlen=MAX_EVENTS)
        self.events_dropped = 0
        self._acks: list[Ack] = []
        self._params: dict[str, float] = {}
        self.params_version = 0  # bumped by every PARAM_VALUE taken in
        self.last_rx_s = NAN

    # -- writer side (receive thread) ----------------------------------------------------
    def update(self, msg: Message, now_s: float) -> None:
        """Take one message from the vehicle system into the store."""
        mtype = msg.get_type()
        with self._cond:
            self.last_rx_s = now_s
            times = self._rx_times.get(mtype)
            if times is None:
                times = self._rx_times[mtype] = deque(maxlen=RATE_HISTORY)
            times.append(now_s)
            handler = _HANDLERS.get(mtype)
            if handler is not None:
                handler(self, msg, now_s)
            self._cond.notify_all()

    def _heartbeat(self, msg: Message, now_s: float) -> None:
        if msg.get_srcComponent() != self._s.target_component or not tm.is_autopilot_heartbeat(msg):
            return
        armed = bool(msg.base_mode & tm.ARMED_FLAG)
        mode = tm.mode_name(msg.custom_mode)
        self._status = replace(
            self._status, armed=armed, custom_mode=msg.custom_mode, mode=mode,
            system_status=msg.system_status, heartbeat_time_s=now_s,
        )
        self._m = replace(self._m, armed=armed, mode=mode)

    def set_armed_by_ack(self, armed: bool) -> None:
        """The vehicle accepted an arm (or disarm) command: its state until the next heartbeat,
        which is newer (ArduSub sends on one link in order) and overrides it either way."""
        with self._cond:
            self._status = replace(self._status, armed=armed)
            self._m = replace(self._m, armed=armed)
            self._cond.notify_all()

    def _attitude(self, msg: Message, now_s: float) -> None:
        self._m = replace(
            self._m, heading_rad=tm.wrap_pi(msg.yaw), roll_rad=float(msg.roll), pitch_rad=float(msg.pitch),
            yaw_rate_rad_s=float(msg.yawspeed), attitude_time_s=now_s,
            attitude_sample_s=tm.sample_time_s(msg.time_boot_ms, 1e-3),
        )

    def _depth(self, depth_m: float, now_s: float, sample_s: float) -> None:
        self._m = replace(self._m, depth_m=depth_m, depth_time_s=now_s, depth_sample_s=sample_s)

    def _vfr_hud(self, msg: Message, now_s: float) -> None:
        if self._s.depth_source == "vfr_hud":  # VFR_HUD has no time stamp
            self._depth(tm.depth_from_vfr_hud(msg.alt), now_s, NAN)

    def _global_position(self, msg: Message, now_s: float) -> None:
        if self._s.depth_source == "global_position_int":
            self._depth(tm.depth_from_relative_alt(msg.relative_alt), now_s, tm.sample_time_s(msg.time_boot_ms, 1e-3))

    def _pressure2(self, msg: Message, now_s: float) -> None:
        if self._s.depth_source == "scaled_pressure2":
            s = self._s
            self._depth(tm.depth_from_pressure(msg.press_abs, s.surface_pressure_pa, s.fluid_density_kg_m3), now_s,
                        tm.sample_time_s(msg.time_boot_ms, 1e-3))

    def _velocity_ned(self, velocity: tuple[float, float, float], now_s: float, valid: bool, sample_s: float) -> None:
        m = self._m
        if math.isnan(m.heading_rad):
            return  # no attitude yet: cannot rotate into the body frame
        body = tm.ned_to_body(velocity, m.roll_rad, m.pitch_rad, m.heading_rad)
        self._m = replace(m, dvl_velocity_m_s=body, dvl_valid=valid, dvl_time_s=now_s, dvl_sample_s=sample_s)

    def _local_position(self, msg: Message, now_s: float) -> None:
        if self._s.dvl_source == "local_position_ned":
            valid = self._ekf_velocity_ok is not False
            self._velocity_ned((float(msg.vx), float(msg.vy), float(msg.vz)), now_s, valid,
                               tm.sample_time_s(msg.time_boot_ms, 1e-3))

    def _vision_speed(self, msg: Message, now_s: float) -> None:
        if self._s.dvl_source == "vision_speed_estimate":  # usec: UNIX time or time since boot
            self._velocity_ned((float(msg.x), float(msg.y), float(msg.z)), now_s, True,
                               tm.sample_time_s(msg.usec, 1e-6))

    def _ekf_status(self, msg: Message, now_s: float) -> None:
        self._ekf_velocity_ok = bool(msg.flags & EKF_VELOCITY_OK)

    def _distance(self, msg: Message, now_s: float) -> None:
        if msg.orientation == ROTATION_PITCH_270:
            self._m = replace(self._m, altitude_m=msg.current_distance / 100.0)

    def _sys_status(self, msg: Message, now_s: float) -> None:
        self._status = replace(
            self._status, battery_v=tm.battery_volts(msg.voltage_battery),
            battery_a=NAN if msg.current_battery < 0 else msg.current_battery / 100.0,
            battery_remaining_pct=int(msg.battery_remaining), battery_time_s=now_s,
        )

    def _battery_status(self, msg: Message, now_s: float) -> None:
        volts = tm.battery_volts(msg.voltages[0])
        if not math.isnan(volts):
            self._status = replace(self._status, battery_v=volts, battery_time_s=now_s)

    def _servo(self, msg: Message, now_s: float) -> None:
        self._status = replace(self._status, servo_us=tm.servo_outputs(msg), servo_time_s=now_s)

    def _statustext(self, msg: Message, now_s: float) -> None:
        text = msg.text.decode("utf-8", "replace") if isinstance(msg.text, bytes) else str(msg.text)
        if len(self._events) == self._events.maxlen:
            self.events_dropped += 1
        self._events.append((now_s, severity_level(int(msg.severity)), text.rstrip("\x00")))

    def _ack(self, msg: Message, now_s: float) -> None:
        target = getattr(msg, "target_system", 0)
        if target in (0, self._s.system_id):
            self._acks.append(Ack(int(msg.command), int(msg.result), now_s))

    def _param_value(self, msg: Message, now_s: float) -> None:
        if msg.get_srcComponent() != self._s.target_component:
            return
        name = param_name(msg.param_id)
        if name and (name in self._params or len(self._params) < MAX_PARAMS):
            self._params[name] = float(msg.param_value)
            self.params_version += 1

    # -- reader side ---------------------------------------------------------------------
    def params(self) -> dict[str, float]:
        """Every parameter value the vehicle reported (PARAM_VALUE), by name."""
        with self._cond:
            return dict(self._params)

    def measurement(self) -> Measurement:
        with self._cond:
            return self._m

    def status(self) -> VehicleStatus:
        with self._cond:
            return self._status

    def rates_hz(self, now_s: float, window_s: float, max_age_s: float = 0.0) -> dict[str, float]:
        """Messages per second of each type received in the last ``window_s``. With
        ``max_age_s`` > 0 a result computed less than that long ago is returned again (the
        station asks every tick; the figure moves slowly)."""
        with self._cond:
            cached = self._rates_cache.get(window_s)
            if cached is not None and 0.0 <= now_s - cached[0] < max_age_s:
                return cached[1]
            start = now_s - window_s
            rates = {}
            for name, times in self._rx_times.items():
                count = 0
                for t in reversed(times):  # newest first: stop at the first one outside the window
                    if t < start:
                        break
                    count += 1
                rates[name] = count / window_s
            self._rates_cache[window_s] = (now_s, rates)
            return rates

    def drain_events(self) -> list[tuple[float, str, str]]:
        with self._cond:
            out = list(self._events)
            self._events.clear()
            return out

    def last_ack(self, command: int) -> Ack | None:
        """The latest COMMAND_ACK for ``command`` (station time of receipt), None if none came."""
        with self._cond:
            return next((a for a in reversed(self._acks) if a.command == command), None)

    def ack_count(self) -> int:
        with self._cond:
            return len(self._acks)

    def wait_ack(
        self, command: int, since: int, timeout_s: float, abort: Callable[[], bool] | None = None
    ) -> Ack | None:
        """The first COMMAND_ACK for ``command`` after the ``since``-th ack; None on timeout or
        as soon as ``abort()`` says there is no point waiting (checked every WAIT_SLICE_S)."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                for ack in self._acks[since:]:
                    if ack.command == command:
                        return ack
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (abort is not None and abort()):
                    return None
                self._cond.wait(min(remaining, WAIT_SLICE_S))

    def wait_for(
        self, predicate: Callable[[VehicleStatus], bool], timeout_s: float, abort: Callable[[], bool] | None = None
    ) -> bool:
        """Wait until ``predicate(status)`` holds; False on timeout or when ``abort()``."""
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while not predicate(self._status):
                remaining = deadline - time.monotonic()
                if remaining <= 0 or (abort is not None and abort()):
                    return False
                self._cond.wait(min(remaining, WAIT_SLICE_S))
            return True


_HANDLERS: dict[str, Callable[[TelemetryStore, Message, float], None]] = {
    "HEARTBEAT": TelemetryStore._heartbeat,
    "ATTITUDE": TelemetryStore._attitude,
    "VFR_HUD": TelemetryStore._vfr_hud,
    "GLOBAL_POSITION_INT": TelemetryStore._global_position,
    "SCALED_PRESSURE2": TelemetryStore._pressure2,
    "LOCAL_POSITION_NED": TelemetryStore._local_position,
    "VISION_SPEED_ESTIMATE": TelemetryStore._vision_speed,
    "EKF_STATUS_REPORT": TelemetryStore._ekf_status,
    "DISTANCE_SENSOR": TelemetryStore._distance,
    "SYS_STATUS": TelemetryStore._sys_status,
    "BATTERY_STATUS": TelemetryStore._battery_status,
    "SERVO_OUTPUT_RAW": TelemetryStore._servo,
    "STATUSTEXT": TelemetryStore._statustext,
    "COMMAND_ACK": TelemetryStore._ack,
    "PARAM_VALUE": TelemetryStore._param_value,
}
