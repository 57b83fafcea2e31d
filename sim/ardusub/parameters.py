"""The simulated autopilot's parameters as a ground station reads them (PARAM_VALUE).

Names and types as ArduSub 4.x has them: FRAME_CONFIG (AP_Int8), MOT_1..12_DIRECTION (AP_Int8,
+1/-1), SERVO1..16_FUNCTION (AP_Int16), the ground-station id under its current name
MAV_GCS_SYSID and its older name SYSID_MYGCS, and the failsafe and RC-override figures the
simulator uses. Values travel as floats (ArduPilot does not use the byte-wise encoding).
"""

from __future__ import annotations

from drivers.mavlink.wire import mavlink
from sim.ardusub.settings import N_SERVOS, ArduSubSettings

N_MOTOR_DIRECTIONS = 12
INT8, INT16, FLOAT = mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_REAL32


def parameter_table(settings: ArduSubSettings) -> dict[str, tuple[float, int]]:
    """Name -> (value, MAV_PARAM_TYPE), in the order PARAM_REQUEST_LIST sends them."""
    s = settings
    table: dict[str, tuple[float, int]] = {"FRAME_CONFIG": (float(s.frame_config), INT8)}
    directions = s.resolved_motor_directions()
    for m in range(1, N_MOTOR_DIRECTIONS + 1):
        table[f"MOT_{m}_DIRECTION"] = (float(directions[m - 1]) if m <= len(directions) else 1.0, INT8)
    functions = s.resolved_servo_functions()
    for n in range(1, N_SERVOS + 1):
        table[f"SERVO{n}_FUNCTION"] = (float(functions[n - 1]) if n <= len(functions) else 0.0, INT16)
    table |= {
        "SYSID_THISMAV": (float(s.system_id), INT16),
        "MAV_GCS_SYSID": (float(s.gcs_system_id), INT16),
        "SYSID_MYGCS": (float(s.gcs_system_id), INT16),
        "RC_OVERRIDE_TIME": (s.rc_override_time_s, FLOAT),
        "FS_GCS_ENABLE": (float(s.failsafe.gcs_enable), INT8),
        "FS_GCS_TIMEOUT": (s.failsafe.gcs_timeout_s, FLOAT),
        "FS_PILOT_INPUT": (float(s.failsafe.pilot_input), INT8),
        "FS_PILOT_TIMEOUT": (s.failsafe.pilot_timeout_s, FLOAT),
        "JS_GAIN_DEFAULT": (s.pilot_gain, FLOAT),
        "JS_THR_GAIN": (s.throttle_gain, FLOAT),
    }
    return table
