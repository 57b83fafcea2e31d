"""Pitch authority of a vehicle file, and the surge speed its hull stays upright at without it.

A 4-DOF law leaves roll and pitch to the hull and the station's leveller; the leveller can
only level what the thrusters can turn. ``pitch_authority(params)``:

- the rank of the allocation matrix B (6, n), and whether its pitch row M is in the span of
  the others (then no thrust pattern gives a pitch moment alone: the 6-thruster BlueROV2's
  horizontals sit ``arm`` below the centre, so M = arm X, and its two verticals are on the
  roll axis);
- the hull's restoring moment BG W (N m/rad, small angles) and the Munk moment of a surge at
  u, (|Z_wdot| - |X_udot|) u^2 (N m/rad, destabilising when the heave added mass is larger);
- the speed where they balance, u_crit = sqrt(BG W / (|Z_wdot| - |X_udot|)): above it the
  hull is statically unstable in pitch, and without pitch authority nothing holds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle.params import VehicleParams


@dataclass(frozen=True, slots=True)
class PitchAuthority:
    rank: int
    pitch_independent: bool  # a thrust pattern gives M without X, Y, Z, K, N
    surge_pitch_arm_m: float  # M per N of surge when M is tied to X (0 otherwise)
    restoring_n_m_rad: float  # BG W
    munk_n_m_rad_per_m2s2: float  # (|Z_wdot| - |X_udot|): times u^2
    critical_speed_m_s: float  # inf when the Munk moment does not destabilise

    def describe(self, name: str) -> str:
        if self.pitch_independent:
            return f"`{name}`: allocation rank {self.rank}, pitch authority of its own."
        return (
            f"`{name}`: allocation matrix rank {self.rank}, its pitch row is {self.surge_pitch_arm_m:.3g} m times the "
            f"surge row (no pitch authority: the leveller cannot turn it); restoring moment BG W = "
            f"{self.restoring_n_m_rad:.3g} N m/rad against a Munk moment of {self.munk_n_m_rad_per_m2s2:.3g} u^2 N m/rad: "
            f"statically unstable in pitch above u = {self.critical_speed_m_s:.2g} m/s (less with the surge thrust's "
            "own pitch moment)."
        )


def pitch_authority(params: VehicleParams, tol: float = 1e-9) -> PitchAuthority:
    b = np.asarray(params.allocation_array(), dtype=float)
    rank = int(np.linalg.matrix_rank(b, tol))
    others = np.delete(b, 4, axis=0)
    independent = int(np.linalg.matrix_rank(others, tol)) < rank
    arm = 0.0
    if not independent:
        x = b[0]
        arm = float(b[4] @ x / (x @ x)) if np.any(x) else 0.0
    bg = params.r_g_m[2] * params.weight_n - params.r_b_m[2] * params.buoyancy_n  # z down: CG below CB > 0
    added = np.abs(np.asarray(params.added_mass, dtype=float))
    munk = float(added[2] - added[0])
    critical = math.sqrt(bg / munk) if munk > 0.0 and bg > 0.0 else (0.0 if munk > 0.0 else math.inf)
    return PitchAuthority(rank, independent, arm, float(bg), munk, critical)
