"""The simulated autopilot's telemetry messages, encoded as ArduSub fills them
(ArduSub/GCS_MAVLink_Sub.cpp, libraries/GCS_MAVLink/GCS_Common.cpp).

Depth: VFR_HUD.alt = -depth (m), GLOBAL_POSITION_INT.relative_alt = -depth (mm) and
SCALED_PRESSURE2 (the Bar30) = surface pressure + rho g depth (hPa). Heading: VFR_HUD.heading
(deg 0..359), GLOBAL_POSITION_INT.hdg (cdeg), ATTITUDE.yaw (rad, -pi..pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drivers.mavlink.wire import mavlink
from sim.ardusub.modes import NavState

GRAVITY_M_S2 = 9.80665
BASE_MODE_DISARMED = (
    mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
)  # 81, as ArduSub reports it
SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY
    | mavlink.MAV_SYS_STATUS_AHRS
)


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Everything the telemetry describes at one instant of vehicle time.

    velocity_ned_m_s / position_ne_m are None while the estimator has no velocity aiding
    (no DVL bottom lock in the last second).
    """

    time_s: float
    armed: bool
    mode: int
    system_status: int
    nav: NavState
    velocity_ned_m_s: tuple[float, float, float] | None
    position_ne_m: tuple[float, float] | None
    servo_us: tuple[int, ...]
    rc_us: tuple[int, ...]
    throttle_pct: int
    battery_v: float
    battery_a: float
    battery_remaining_pct: int
    consumed_mah: float
    pressure_pa: float
    temperature_c: float


def heartbeat(mav: mavlink.MAVLink, snap: Snapshot) -> mavlink.MAVLink_message:
    base = BASE_MODE_DISARMED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if snap.armed else 0)
    return mav.heartbeat_encode(
        mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, snap.mode, snap.system_status, 3
    )


def _boot_ms(snap: Snapshot) -> int:
    return int(snap.time_s * 1000) & 0xFFFFFFFF


def _heading_deg(heading_rad: float) -> float:
    return math.degrees(heading_rad) % 360.0


def encode(mav: mavlink.MAVLink, msg_id: int, snap: Snapshot) -> mavlink.MAVLink_message | None:
    """The message ``msg_id`` for ``snap``; None if this vehicle has nothing to say in it now."""
    nav = snap.nav
    m = mavlink
    if msg_id == m.MAVLINK_MSG_ID_ATTITUDE:
        return mav.attitude_encode(
            _boot_ms(snap), nav.roll_rad, nav.pitch_rad, nav.heading_rad,
            nav.roll_rate_rad_s, nav.pitch_rate_rad_s, nav.yaw_rate_rad_s,
        )
    if msg_id == m.MAVLINK_MSG_ID_VFR_HUD:
        ground = 0.0 if snap.velocity_ned_m_s is None else math.hypot(*snap.velocity_ned_m_s[:2])
        return mav.vfr_hud_encode(
            0.0, ground, int(_heading_deg(nav.heading_rad)) % 360, snap.throttle_pct, -nav.depth_m, nav.climb_m_s
        )
    if msg_id == m.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
        vn, ve, vd = snap.velocity_ned_m_s or (0.0, 0.0, -nav.climb_m_s)
        return mav.global_position_int_encode(
            _boot_ms(snap), 0, 0, int(round(-nav.depth_m * 1000)), int(round(-nav.depth_m * 1000)),
            _cm_s(vn), _cm_s(ve), _cm_s(vd), int(round(_heading_deg(nav.heading_rad) * 100)) % 36000,
        )
    if msg_id == m.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
        if snap.velocity_ned_m_s is None or snap.position_ne_m is None:
            return None
        return mav.local_position_ned_encode(_boot_ms(snap), *snap.position_ne_m, nav.depth_m, *snap.velocity_ned_m_s)
    if msg_id == m.MAVLINK_MSG_ID_VISION_SPEED_ESTIMATE:
        if snap.velocity_ned_m_s is None:
            return None
        return mav.vision_speed_estimate_encode(int(snap.time_s * 1e6), *snap.velocity_ned_m_s, [0.0] * 9, 0)
    if msg_id == m.MAVLINK_MSG_ID_SYS_STATUS:
        return mav.sys_status_encode(
            SENSORS, SENSORS, SENSORS, 0, int(snap.battery_v * 1000), int(snap.battery_a * 100),
            snap.battery_remaining_pct, 0, 0, 0, 0, 0, 0,
        )
    if msg_id == m.MAVLINK_MSG_ID_BATTERY_STATUS:
        cells = [int(snap.battery_v * 1000)] + [65535] * 9
        return mav.battery_status_encode(
            0, m.MAV_BATTERY_FUNCTION_ALL, m.MAV_BATTERY_TYPE_LIPO, 32767, cells, int(snap.battery_a * 100),
            int(snap.consumed_mah), -1, snap.battery_remaining_pct,
        )
    if msg_id == m.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
        servo = list(snap.servo_us) + [0] * (16 - len(snap.servo_us))
        return mav.servo_output_raw_encode(int(snap.time_s * 1e6) & 0xFFFFFFFF, 0, *servo[:16])
    if msg_id == m.MAVLINK_MSG_ID_RC_CHANNELS:
        rc = list(snap.rc_us) + [0] * (18 - len(snap.rc_us))
        return mav.rc_channels_encode(_boot_ms(snap), 18, *rc[:18], 255)
    if msg_id == m.MAVLINK_MSG_ID_SCALED_PRESSURE:
        return mav.scaled_pressure_encode(_boot_ms(snap), 1013.25, 0.0, int(snap.temperature_c * 100 + 1000))
    if msg_id == m.MAVLINK_MSG_ID_SCALED_PRESSURE2:
        return mav.scaled_pressure2_encode(_boot_ms(snap), snap.pressure_pa / 100.0, 0.0, int(snap.temperature_c * 100))
    if msg_id == m.MAVLINK_MSG_ID_SYSTEM_TIME:
        return mav.system_time_encode(0, _boot_ms(snap))
    return None


def _cm_s(value_m_s: float) -> int:
    return int(max(-32768, min(32767, round(value_m_s * 100))))


def statustext(mav: mavlink.MAVLink, severity: int, text: str) -> mavlink.MAVLink_message:
    return mav.statustext_encode(severity, text.encode("ascii", "replace")[:50])


def pressure_pa(depth_m: float, surface_pa: float, density_kg_m3: float) -> float:
    """Absolute pressure (Pa) at ``depth_m`` below the surface (hydrostatic)."""
    return surface_pa + density_kg_m3 * GRAVITY_M_S2 * max(depth_m, 0.0)
