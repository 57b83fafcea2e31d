"""Roll and pitch levelling: keeps the paper's assumption 4 (roll and pitch stay small) true.

The 4-DOF law leaves roll and pitch to the hull's restoring moment. On a BlueROV2 Heavy
that moment is small (BG about 1 cm: some 1.3 N m/rad) while the Munk moment of a hull
moving at 1 m/s with Z_wdot != X_udot is about ten times larger, and horizontal thrust
below the centre adds its own pitch and roll moments: measured in the simulator, a fast
north run pitches the vehicle over. A PD on roll and pitch, K = -kp phi - kd p and
M = -kp theta - kd q, levels it, as ArduSub's own stabilised modes do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class LevelGains:
    """PD gains on roll and pitch: kp in N m/rad, kd in N m s/rad; limit in N m."""

    # Defaults chosen in the simulator for the BlueROV2 Heavy (roll inertia ~0.45 kg m^2 with
    # added mass, 0.15 s thruster lag): stiffer gains limit-cycle through the lag and deadband.
    roll_kp: float = 6.0
    roll_kd: float = 2.0
    pitch_kp: float = 6.0
    pitch_kd: float = 2.0
    moment_limit_n_m: float = 15.0


def level_moments(gains: LevelGains, roll_rad, pitch_rad, roll_rate_rad_s, pitch_rate_rad_s):  # type: ignore[no-untyped-def]
    """(K, M) in N m that drive roll and pitch to zero, each clipped to the moment limit.

    Floats in, floats out for the real-time loop; arrays (a batch of vehicles) work too.
    """
    lim = gains.moment_limit_n_m
    k = -gains.roll_kp * roll_rad - gains.roll_kd * roll_rate_rad_s
    m = -gains.pitch_kp * pitch_rad - gains.pitch_kd * pitch_rate_rad_s
    if isinstance(k, float) and isinstance(m, float):
        return (min(lim, max(-lim, k)), min(lim, max(-lim, m)))
    return (np.clip(k, -lim, lim), np.clip(m, -lim, lim))
