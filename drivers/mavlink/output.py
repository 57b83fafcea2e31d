"""Thruster output on the wire: RC_CHANNELS_OVERRIDE passthrough, or MANUAL_CONTROL axes.

passthrough: for a vehicle whose SERVOn_FUNCTION are RCIN passthrough (51..66), each thruster's
ESC pulse (``ThrusterCommands.pwm_us``, already through the station's inverse thrust curve and
reversed flags) goes out on the RC channel the config maps it to; channels not mapped carry
65535 ("ignore this channel").

manual_control: for a stock vehicle, where ArduSub's own mixer allocates, the body wrench
(``ThrusterCommands.wrench``) becomes MANUAL_CONTROL x (surge), y (sway), r (yaw) in
-1000..1000 and z (heave) in 0..1000 with 500 neutral and lower values pushing down (ArduSub
joystick.cpp). ``linear`` shaping maps the configured full-scale force or torque of each axis
to +-1000. ArduSub then drives each motor at ``stick / 1000 * pilot_gain`` of full command and
the T200's thrust is roughly quadratic in its command, so linear shaping under-delivers small
forces; ``thrust_curve`` shaping inverts the vehicle's thrust curve per axis so the delivered
force is proportional to the request for single-axis demands.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from vehicle.params import VehicleParams

RC_IGNORE = 65535
N_RC_CHANNELS = 18
PWM_MIN_US, PWM_NEUTRAL_US, PWM_MAX_US = 1100, 1500, 1900
MANUAL_NEUTRAL = (0, 0, 500, 0)  # x, y, z, r
AXIS_ROWS = (0, 1, 2, 5)  # surge X, sway Y, heave Z, yaw N of the 6-DOF wrench


@dataclass(frozen=True, slots=True)
class FullScaleWrench:
    """Force/torque (N, N, N, N m) of full MANUAL_CONTROL deflection on each axis."""

    surge_n: float
    sway_n: float
    heave_n: float
    yaw_n_m: float

    def as_array(self) -> np.ndarray:
        return np.array([self.surge_n, self.sway_n, self.heave_n, self.yaw_n_m])


def rc_override_channels(pwm_us: Sequence[int], thruster_channels: Sequence[int]) -> tuple[int, ...]:
    """The 18 RC_CHANNELS_OVERRIDE values: thruster i's pulse (clamped 1100..1900 us) on channel
    ``thruster_channels[i]`` (1-based), 65535 (ignore) elsewhere."""
    if len(pwm_us) != len(thruster_channels):
        raise ValueError(f"{len(pwm_us)} pulses for {len(thruster_channels)} mapped thrusters")
    out = [RC_IGNORE] * N_RC_CHANNELS
    for pulse, channel in zip(pwm_us, thruster_channels, strict=True):
        out[channel - 1] = int(min(max(int(pulse), PWM_MIN_US), PWM_MAX_US))
    return tuple(out)


def neutral_rc_override(thruster_channels: Sequence[int]) -> tuple[int, ...]:
    return rc_override_channels([PWM_NEUTRAL_US] * len(thruster_channels), thruster_channels)


def _average_curve(vehicle: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Command c >= 0 against the mean of forward thrust T(c) and reverse |T(-c)| (N)."""
    command = np.asarray(vehicle.thrust_curve.command, dtype=float)
    thrust = np.asarray(vehicle.thrust_curve.thrust_n, dtype=float)
    c = np.linspace(0.0, 1.0, 201)
    forward = np.interp(c, command, thrust)
    reverse = -np.interp(-c, command, thrust)
    return c, np.maximum.accumulate(0.5 * (forward + reverse))


def derived_full_scale(vehicle: VehicleParams, pilot_gain: float) -> FullScaleWrench:
    """Full-scale wrench of each axis for a vectored ArduSub frame at ``pilot_gain``.

    Full stick drives every thruster that acts on the axis at +-``pilot_gain`` of full command
    (x, y, r: 1000 * 0.4 * gain / 400 us; z: 500 * 0.8 * gain / 400 us); the axis force is the
    sum of |B[axis, j]| over the thrusters times the mean forward/reverse thrust at that command.
    """
    c, t = _average_curve(vehicle)
    per_thruster = float(np.interp(pilot_gain, c, t))
    b = np.abs(vehicle.allocation_array())
    values = [float(np.sum(b[row])) * per_thruster for row in AXIS_ROWS]
    if min(values) <= 0.0:
        raise ValueError(f"vehicle {vehicle.name!r} has no authority on an axis: full scale {values}")
    return FullScaleWrench(*values)


class ManualControlScaler:
    """Wrench -> MANUAL_CONTROL (x, y, z, r) with linear or thrust-curve shaping.

    Called every tick, so it works on plain floats (numpy's per-call overhead dominates
    four-element arrays).
    """

    def __init__(self, full_scale: FullScaleWrench, *, shaping: str, vehicle: VehicleParams, pilot_gain: float) -> None:
        if shaping not in ("linear", "thrust_curve"):
            raise ValueError(f"shaping = {shaping!r}: expected linear or thrust_curve")
        self.full_scale = full_scale
        self.shaping = shaping
        self._fs = tuple(float(v) for v in full_scale.as_array())
        c, t = _average_curve(vehicle)
        self._gain = pilot_gain
        t_full = float(np.interp(pilot_gain, c, t))
        # thrust share of full scale -> stick deflection, tabulated once
        share = np.linspace(0.0, 1.0, 201)
        stick = np.clip(np.interp(share * t_full, t, c) / pilot_gain, 0.0, 1.0)
        stick[0] = 0.0
        self._share = share.tolist()
        self._stick = stick.tolist()

    def _shape(self, ratio: float) -> float:
        if self.shaping == "linear" or ratio == 0.0:
            return ratio
        magnitude = abs(ratio)
        i = min(bisect.bisect_left(self._share, magnitude), len(self._share) - 1)
        if i == 0:
            value = self._stick[0]
        else:
            s0, s1 = self._share[i - 1], self._share[i]
            value = self._stick[i - 1] + (self._stick[i] - self._stick[i - 1]) * (magnitude - s0) / (s1 - s0)
        return math.copysign(value, ratio)

    def deflection(self, wrench: Sequence[float]) -> tuple[float, float, float, float]:
        """Stick deflection in [-1, 1] per axis (surge, sway, heave, yaw); heave positive down."""
        out = []
        for row, fs in zip(AXIS_ROWS, self._fs):
            ratio = float(wrench[row]) / fs
            out.append(self._shape(min(1.0, max(-1.0, ratio))) if math.isfinite(ratio) else math.nan)
        return out[0], out[1], out[2], out[3]

    def axes(self, wrench: Sequence[float]) -> tuple[int, int, int, int]:
        """MANUAL_CONTROL (x, y, z, r): x, y, r in -1000..1000; z in 0..1000, 500 neutral, 0 full down."""
        x, y, heave, r = self.deflection(wrench)
        if not all(math.isfinite(v) for v in (x, y, heave, r)):
            return MANUAL_NEUTRAL
        z = 500.0 - 500.0 * heave
        return int(round(1000 * x)), int(round(1000 * y)), int(round(min(max(z, 0.0), 1000.0))), int(round(1000 * r))
