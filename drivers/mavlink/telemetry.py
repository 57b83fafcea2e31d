"""Pure conversions from ArduSub telemetry fields to the station's SI signals.

Depth is positive down in metres. ArduSub reports altitude (negative underwater):
``VFR_HUD.alt`` (m) and ``GLOBAL_POSITION_INT.relative_alt`` (mm); ``SCALED_PRESSURE2`` is the
Bar30 depth sensor's absolute pressure (hPa), converted hydrostatically with the configured
fluid density and surface pressure. Headings are NED yaw wrapped to (-pi, pi].
"""

from __future__ import annotations

import math

import numpy as np

from drivers.mavlink.wire import mavlink

GRAVITY_M_S2 = 9.80665
UINT16_UNKNOWN = 65535
ARMED_FLAG = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
SUB_MODE_NAMES = {0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 7: "CIRCLE",
                  9: "SURFACE", 16: "POSHOLD", 19: "MANUAL", 20: "MOTOR_DETECT", 21: "SURFTRAK"}
MODE_NUMBERS = {name: number for number, name in SUB_MODE_NAMES.items()}
NON_VEHICLE_TYPES = frozenset(
    {mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_GIMBAL, mavlink.MAV_TYPE_ADSB, mavlink.MAV_TYPE_ONBOARD_CONTROLLER}
)


def wrap_pi(angle_rad: float) -> float:
    """Wrap to (-pi, pi]."""
    return math.pi - (math.pi - angle_rad) % (2.0 * math.pi)


def mode_name(custom_mode: int) -> str:
    """ArduSub mode name for HEARTBEAT.custom_mode (ArduSub/mode.h), e.g. 19 -> "MANUAL"."""
    return SUB_MODE_NAMES.get(custom_mode, f"MODE({custom_mode})")


def is_autopilot_heartbeat(msg: mavlink.MAVLink_message) -> bool:
    """A vehicle's own heartbeat, not a GCS's, gimbal's or companion's (as pymavlink decides)."""
    return msg.type not in NON_VEHICLE_TYPES and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID


def depth_from_vfr_hud(alt_m: float) -> float:
    return -float(alt_m)


def depth_from_relative_alt(relative_alt_mm: int) -> float:
    return -relative_alt_mm / 1000.0


def depth_from_pressure(press_abs_hpa: float, surface_pa: float, density_kg_m3: float) -> float:
    """Hydrostatic depth (m) from an absolute pressure in hPa (ArduSub's Bar30 in SCALED_PRESSURE2)."""
    return (press_abs_hpa * 100.0 - surface_pa) / (density_kg_m3 * GRAVITY_M_S2)


def ned_to_body(velocity_ned: tuple[float, float, float], roll: float, pitch: float, yaw: float) -> tuple[float, float, float]:
    """Rotate a NED velocity into the FRD body frame: v_body = R(Theta)^T v_ned (Fossen zyx)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    r_nb = np.array(
        [
            [cy * cp, -sy * cr + cy * sp * sr, sy * sr + cy * cr * sp],
            [sy * cp, cy * cr + sr * sp * sy, -cy * sr + sp * sy * cr],
            [-sp, cp * sr, cp * cr],
        ]
    )
    body = r_nb.T @ np.asarray(velocity_ned, dtype=float)
    return float(body[0]), float(body[1]), float(body[2])


def sample_time_s(raw: object, unit_s: float) -> float:
    """A message's own time stamp (``time_boot_ms`` with ``unit_s`` 1e-3, ``usec`` with 1e-6)
    in seconds; NaN when it is not a non-negative integer (untrusted bytes). Wraps and
    reboots are left to the reader (station.sensor_checks.SampleClock)."""
    if type(raw) is not int or raw < 0:
        return math.nan
    return raw * unit_s


def battery_volts(millivolts: int) -> float:
    """SYS_STATUS / BATTERY_STATUS millivolts to volts; NaN for "unknown" (UINT16_MAX)."""
    return math.nan if millivolts in (UINT16_UNKNOWN, -1) else millivolts / 1000.0


def servo_outputs(msg: mavlink.MAVLink_message) -> tuple[int, ...]:
    """SERVO_OUTPUT_RAW pulse widths (us) of servos 1..16 (0 = no output)."""
    return tuple(int(getattr(msg, f"servo{i}_raw", 0) or 0) for i in range(1, 17))


# Ranges outside which a vehicle's value is corrupt, not a measurement (bytes from the link
# are untrusted: a frame can carry a valid CRC and nonsense). Angles rad, rates rad/s,
# pressure hPa, altitude m, velocity m/s.
MAX_ANGLE_RAD = 2.0 * math.pi
MAX_RATE_RAD_S = 50.0
MAX_PRESSURE_HPA = 200_000.0  # 2,000 m of sea water
MAX_ALTITUDE_M = 11_000.0
MAX_SPEED_M_S = 20.0


def _within(limit: float, *values: float) -> bool:
    return all(math.isfinite(v) and abs(v) <= limit for v in values)


def plausible(msg: mavlink.MAVLink_message) -> bool:
    """False for a measurement message whose values no vehicle can report (non-finite or out
    of range); such a frame is counted (rx_out_of_range) and not taken in."""
    mtype = msg.get_type()
    if mtype == "ATTITUDE":
        return _within(MAX_ANGLE_RAD, msg.roll, msg.pitch, msg.yaw) and _within(
            MAX_RATE_RAD_S, msg.rollspeed, msg.pitchspeed, msg.yawspeed)
    if mtype == "SCALED_PRESSURE2":
        return math.isfinite(msg.press_abs) and 0.0 < msg.press_abs <= MAX_PRESSURE_HPA
    if mtype == "VFR_HUD":
        return _within(MAX_ALTITUDE_M, msg.alt)
    if mtype == "GLOBAL_POSITION_INT":
        return abs(msg.relative_alt) <= MAX_ALTITUDE_M * 1000.0
    if mtype in ("LOCAL_POSITION_NED", "VISION_SPEED_ESTIMATE"):
        speeds = (msg.vx, msg.vy, msg.vz) if mtype == "LOCAL_POSITION_NED" else (msg.x, msg.y, msg.z)
        return _within(MAX_SPEED_M_S, *speeds)
    return True
