"""ArduSub's pilot-input scaling and motor mixer, as AP_Motors6DOF and ArduSub/joystick.cpp do it.

Motor factor tables: :mod:`vehicle.ardusub_frames` (ArduPilot ``libraries/AP_Motors/AP_Motors6DOF.cpp``,
``setup_motors``), columns (roll, pitch, yaw, throttle, forward, lateral). Sign conventions of
those factors, checked against the FRD body frame: positive forward pushes +x, positive lateral
+y, positive yaw turns to starboard (+N), positive roll rolls starboard-down (+K), positive
pitch pitches nose-up (+M), positive *throttle* climbs (-z). A vertical motor whose throttle
factor is -1 therefore pushes down (+z) for a positive output.

RC channels (ArduSub/radio.cpp, 1-based): 1 pitch, 2 roll, 3 throttle, 4 yaw, 5 forward,
6 lateral; all 1100..1900 us with 1500 neutral.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle.ardusub_frames import FACTOR_COLUMNS, FRAMES, factor_rows, frame_name

PWM_MIN_US = 1100
PWM_TRIM_US = 1500
PWM_MAX_US = 1900
PWM_RANGE_US = 400

# RC channel numbers (1-based), ArduSub/radio.cpp init_rc_in().
RC_PITCH, RC_ROLL, RC_THROTTLE, RC_YAW, RC_FORWARD, RC_LATERAL = 1, 2, 3, 4, 5, 6
RC_DEAD_ZONE_US = {RC_PITCH: 30, RC_ROLL: 30, RC_THROTTLE: 30, RC_YAW: 40, RC_FORWARD: 30, RC_LATERAL: 30}

# The factor tables live with the MAVLink driver, which checks passthrough directions with them.
FRAME_NAMES = {n: frame_name(n) for n in FRAMES}
__all__ = ["FACTOR_COLUMNS", "FRAMES", "FRAME_NAMES", "factor_table"]  # and the functions below


def factor_table(frame_config: int) -> np.ndarray:
    """Motor factors (n_motors, 6) for a FRAME_CONFIG value; columns FACTOR_COLUMNS."""
    return np.asarray(factor_rows(frame_config), dtype=float)


def factor_wrench_signs(factors: np.ndarray) -> np.ndarray:
    """The FRD wrench direction (n_motors, 6) over (X, Y, Z, K, M, N) that a positive output of
    each motor is meant to produce, from its factors (throttle +1 climbs, i.e. pushes -Z)."""
    roll, pitch, yaw, throttle, forward, lateral = (factors[:, k] for k in range(6))
    return np.stack([forward, lateral, -throttle, roll, pitch, yaw], axis=1)


@dataclass(frozen=True, slots=True)
class PilotAxes:
    """Normalised pilot demands in [-1, 1] per ArduSub axis (throttle +1 = climb)."""

    roll: float = 0.0
    pitch: float = 0.0
    throttle: float = 0.0
    yaw: float = 0.0
    forward: float = 0.0
    lateral: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.roll, self.pitch, self.yaw, self.throttle, self.forward, self.lateral])


def norm_input(pwm_us: float) -> float:
    """RC_Channel::norm_input(): (pwm - trim) / (max - trim), clamped to [-1, 1], no dead zone."""
    return float(np.clip((pwm_us - PWM_TRIM_US) / PWM_RANGE_US, -1.0, 1.0))


def norm_input_dz(pwm_us: float, dead_zone_us: float) -> float:
    """RC_Channel::norm_input_dz(): zero inside trim +- dead zone, scaled to reach +-1 at the ends."""
    offset = pwm_us - PWM_TRIM_US
    if abs(offset) <= dead_zone_us:
        return 0.0
    span = PWM_RANGE_US - dead_zone_us
    value = (abs(offset) - dead_zone_us) / span
    return float(np.copysign(min(value, 1.0), offset))


def manual_control_to_rc(
    x: int, y: int, z: int, r: int, *, gain: float = 0.5, throttle_gain: float = 1.0
) -> dict[int, int]:
    """ArduSub joystick.cpp transform_manual_control_to_rc_override: MANUAL_CONTROL axes to RC.

    x forward, y lateral, r yaw in -1000..1000 (0 neutral); z throttle in 0..1000 (500
    neutral, lower = down). ``gain`` is the pilot gain (JS_GAIN_DEFAULT 0.5), ``throttle_gain``
    JS_THR_GAIN. Returns RC pulse widths (us) for channels 3..6; pitch and roll stay neutral.
    """
    rpy_scale = 0.4 * gain
    throttle_scale = 0.8 * gain * throttle_gain
    throttle_base = PWM_TRIM_US - 500 * throttle_scale

    def clamp(value: float) -> int:
        return int(min(max(round(value), PWM_MIN_US), PWM_MAX_US))

    return {
        RC_PITCH: PWM_TRIM_US,
        RC_ROLL: PWM_TRIM_US,
        RC_THROTTLE: clamp(z * throttle_scale + throttle_base),
        RC_YAW: clamp(r * rpy_scale + PWM_TRIM_US),
        RC_FORWARD: clamp(x * rpy_scale + PWM_TRIM_US),
        RC_LATERAL: clamp(y * rpy_scale + PWM_TRIM_US),
    }


def mix(factors: np.ndarray, axes: PilotAxes, directions: np.ndarray) -> np.ndarray:
    """AP_Motors6DOF vectored mixer: motor outputs in [-1, 1] for the demanded axes.

    The roll/pitch/throttle group and the yaw/forward/lateral group are each scaled down
    together when any motor would exceed 1, then summed, multiplied by MOT_n_DIRECTION
    (``directions``, +-1 per motor) and clamped (output_armed_stabilizing_vectored[_6dof]).
    The forward/vertical pitch decoupling (MOT_FV_CPLNG_K) is not modelled.
    """
    demand = axes.as_array()
    rpt = factors[:, 0:2] @ demand[0:2] + factors[:, 3] * demand[3]
    yfl = factors[:, 2] * demand[2] + factors[:, 4:6] @ demand[4:6]
    rpt_ratio = max(1.0, float(np.max(np.abs(rpt))))
    yfl_ratio = max(1.0, float(np.max(np.abs(yfl))))
    return np.clip(directions * (rpt / rpt_ratio + yfl / yfl_ratio), -1.0, 1.0)


def output_to_pwm(outputs: np.ndarray) -> np.ndarray:
    """calc_thrust_to_pwm: 1500 + 400 * output, clamped to 1100..1900, as integer microseconds."""
    return np.clip(np.rint(PWM_TRIM_US + PWM_RANGE_US * outputs), PWM_MIN_US, PWM_MAX_US).astype(int)
