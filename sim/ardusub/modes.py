"""The simulated autopilot's flight modes: MANUAL, STABILIZE and ALT_HOLD, with its own simple
heading, attitude and depth holds (a stand-in for ArduSub's attitude and position controllers,
not a copy of them).

Mode numbers are ArduSub's (ArduSub/mode.h), shown in HEARTBEAT.custom_mode. What each mode does
with the sticks follows ArduSub (mode_manual.cpp, mode_stabilize.cpp, mode_althold.cpp):

- MANUAL: sticks straight to the mixer, no stabilisation.
- STABILIZE: roll and pitch levelled; yaw stick commands a turn rate (ACRO_YAW_P * 45 deg/s at
  full stick, after the dead zone), and 250 ms after it is released the heading at that moment
  is held; throttle, forward and lateral straight through.
- ALT_HOLD: STABILIZE plus depth: throttle stick (after its dead zone) commands a climb rate up
  to PILOT_SPEED; at neutral the depth at release is held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.ardusub.mixer import (
    RC_DEAD_ZONE_US,
    RC_FORWARD,
    RC_LATERAL,
    RC_PITCH,
    RC_ROLL,
    RC_THROTTLE,
    RC_YAW,
    PilotAxes,
    norm_input,
    norm_input_dz,
)

STABILIZE, ALT_HOLD, MANUAL = 0, 2, 19
MODE_NAMES = {MANUAL: "MANUAL", STABILIZE: "STABILIZE", ALT_HOLD: "ALT_HOLD"}
YAW_HOLD_DELAY_S = 0.25


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


@dataclass(frozen=True, slots=True)
class NavState:
    """What the autopilot's estimator knows. Depth positive down (m), climb positive up (m/s),
    NED heading (rad), FRD body rates (rad/s)."""

    depth_m: float
    climb_m_s: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    roll_rate_rad_s: float
    pitch_rate_rad_s: float
    yaw_rate_rad_s: float


@dataclass(frozen=True, slots=True)
class HoldGains:
    """Gains of the simulated autopilot's holds; outputs are normalised axis demands [-1, 1].

    acro_yaw_p is ArduSub's ACRO_YAW_P; pilot_speed_m_s its PILOT_SPEED_UP (as m/s); the others
    are this simulator's choices, tuned on the BlueROV2 vehicle files, not ArduSub's values.
    """

    acro_yaw_p: float = 4.5
    heading_p_1_s: float = 2.0
    max_yaw_rate_rad_s: float = 1.5
    yaw_rate_p: float = 0.5
    yaw_rate_i: float = 0.5
    level_p: float = 2.0
    level_d: float = 0.4
    max_lean_rad: float = math.radians(30.0)
    pilot_speed_m_s: float = 0.5
    depth_p_1_s: float = 1.5
    max_climb_m_s: float = 0.5
    climb_p: float = 1.2
    climb_i: float = 0.8
    integral_limit: float = 0.5


class ModeController:
    """Turns sticks (RC pulse widths) and the estimated state into axis demands for the mixer."""

    def __init__(self, gains: HoldGains | None = None) -> None:
        self.gains = gains or HoldGains()
        self.depth_target_m: float | None = None
        self.heading_target_rad: float | None = None
        self._last_yaw_input_s = -math.inf
        self._yaw_integral = 0.0
        self._climb_integral = 0.0

    def reset(self, nav: NavState) -> None:
        """Start holding the present depth and heading (on arming or a mode change)."""
        self.depth_target_m = nav.depth_m
        self.heading_target_rad = nav.heading_rad
        self._yaw_integral = 0.0
        self._climb_integral = 0.0
        self._last_yaw_input_s = -math.inf

    def update(self, mode: int, rc_us: dict[int, int], nav: NavState, time_s: float, dt_s: float) -> PilotAxes:
        forward = norm_input(rc_us[RC_FORWARD])
        lateral = norm_input(rc_us[RC_LATERAL])
        if mode == MANUAL:
            return PilotAxes(
                roll=norm_input(rc_us[RC_ROLL]),
                pitch=norm_input(rc_us[RC_PITCH]),
                throttle=norm_input(rc_us[RC_THROTTLE]),
                yaw=norm_input(rc_us[RC_YAW]),
                forward=forward,
                lateral=lateral,
            )
        if self.depth_target_m is None or self.heading_target_rad is None:
            self.reset(nav)
        roll, pitch = self._level(rc_us, nav)
        yaw = self._yaw(rc_us, nav, time_s, dt_s)
        if mode == ALT_HOLD:
            throttle = self._depth(rc_us, nav, dt_s)
        else:
            throttle = norm_input(rc_us[RC_THROTTLE])
        return PilotAxes(roll=roll, pitch=pitch, throttle=throttle, yaw=yaw, forward=forward, lateral=lateral)

    def _level(self, rc_us: dict[int, int], nav: NavState) -> tuple[float, float]:
        g = self.gains
        roll_target = norm_input(rc_us[RC_ROLL]) * g.max_lean_rad
        pitch_target = norm_input(rc_us[RC_PITCH]) * g.max_lean_rad
        roll = g.level_p * (roll_target - nav.roll_rad) - g.level_d * nav.roll_rate_rad_s
        pitch = g.level_p * (pitch_target - nav.pitch_rad) - g.level_d * nav.pitch_rate_rad_s
        return _clip(roll), _clip(pitch)

    def _yaw(self, rc_us: dict[int, int], nav: NavState, time_s: float, dt_s: float) -> float:
        g = self.gains
        stick = norm_input_dz(rc_us[RC_YAW], RC_DEAD_ZONE_US[RC_YAW])
        if stick != 0.0:
            rate_target = stick * g.acro_yaw_p * math.radians(45.0)
            self._last_yaw_input_s = time_s
            self.heading_target_rad = nav.heading_rad
        elif time_s < self._last_yaw_input_s + YAW_HOLD_DELAY_S:
            rate_target = 0.0
            self.heading_target_rad = nav.heading_rad
        else:
            assert self.heading_target_rad is not None
            error = wrap_pi(self.heading_target_rad - nav.heading_rad)
            rate_target = max(-g.max_yaw_rate_rad_s, min(g.max_yaw_rate_rad_s, g.heading_p_1_s * error))
        rate_error = rate_target - nav.yaw_rate_rad_s
        self._yaw_integral = _clip(self._yaw_integral + g.yaw_rate_i * rate_error * dt_s, g.integral_limit)
        return _clip(g.yaw_rate_p * rate_error + self._yaw_integral)

    def _depth(self, rc_us: dict[int, int], nav: NavState, dt_s: float) -> float:
        g = self.gains
        stick = norm_input_dz(rc_us[RC_THROTTLE], RC_DEAD_ZONE_US[RC_THROTTLE])
        if stick != 0.0:
            climb_target = stick * g.pilot_speed_m_s
            self.depth_target_m = nav.depth_m
        else:
            assert self.depth_target_m is not None
            climb_target = g.depth_p_1_s * (nav.depth_m - self.depth_target_m)
            climb_target = max(-g.max_climb_m_s, min(g.max_climb_m_s, climb_target))
        climb_error = climb_target - nav.climb_m_s
        self._climb_integral = _clip(self._climb_integral + g.climb_i * climb_error * dt_s, g.integral_limit)
        return _clip(g.climb_p * climb_error + self._climb_integral)


def _clip(value: float, limit: float = 1.0) -> float:
    return max(-limit, min(limit, value))
