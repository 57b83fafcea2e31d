"""The vehicle ensemble the shipped gains are tuned and judged over (issue 11).

``EnsembleSpread``: each damping coefficient scaled by its own factor uniform in
[1 - damping, 1 + damping], the mass and each added-mass coefficient likewise with ``mass``
and ``added_mass``, a constant horizontal current of speed uniform in [0, current_m_s] from a
uniform direction, and each vehicle its own sensor-noise stream. The default is issue 11's:
damping x0.5..1.5, mass and added mass x0.7..1.3, current 0..0.25 m/s any direction.

``ensemble_cases(vehicle, n, spread, seed)`` draws the vehicles (pure: the same seed gives the
same vehicles); the station's model stays the nominal ``vehicle`` (run_batch's ``nominal``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.perturb import scale_vehicle
from station.review.batch import VehicleCase
from vehicle.params import VehicleParams


@dataclass(frozen=True, slots=True)
class EnsembleSpread:
    """Relative half-widths (damping, mass, added_mass in [0, 1)) and the largest current (m/s)."""

    damping: float = 0.5
    mass: float = 0.3
    added_mass: float = 0.3
    current_m_s: float = 0.25

    def __post_init__(self) -> None:
        for name in ("damping", "mass", "added_mass"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"{name} = {value!r}: expected a relative spread in [0, 1)")
        if not (math.isfinite(self.current_m_s) and self.current_m_s >= 0.0):
            raise ValueError(f"current_m_s = {self.current_m_s!r}: expected a finite speed >= 0")

    def describe(self) -> str:
        return (
            f"damping x{1 - self.damping:g}..{1 + self.damping:g}, mass and added mass "
            f"x{1 - self.mass:g}..{1 + self.mass:g} / x{1 - self.added_mass:g}..{1 + self.added_mass:g}, "
            f"current 0..{self.current_m_s:g} m/s from any direction, own sensor noise"
        )


NOMINAL = EnsembleSpread(damping=0.0, mass=0.0, added_mass=0.0, current_m_s=0.0)


def ensemble_cases(vehicle: VehicleParams, n: int, spread: EnsembleSpread = EnsembleSpread(), *, seed: int = 0) -> list[VehicleCase]:
    """``n`` vehicles drawn around ``vehicle`` (see the module docstring); the same seed gives
    the same vehicles, currents and noise seeds."""
    if n < 1:
        raise ValueError(f"n = {n}: expected at least one vehicle")
    seq = np.random.SeedSequence(seed)
    param_seq, current_seq, noise_seq = seq.spawn(3)
    rng = np.random.default_rng(param_seq)
    crng = np.random.default_rng(current_seq)
    damping = rng.uniform(1.0 - spread.damping, 1.0 + spread.damping, (n, 6))
    mass = rng.uniform(1.0 - spread.mass, 1.0 + spread.mass, n)
    added = rng.uniform(1.0 - spread.added_mass, 1.0 + spread.added_mass, (n, 6))
    speeds = crng.uniform(0.0, spread.current_m_s, n)
    angles = crng.uniform(-math.pi, math.pi, n)
    noise_seeds = noise_seq.generate_state(n)
    return [
        VehicleCase(
            scale_vehicle(vehicle, damping=tuple(damping[i]), mass=float(mass[i]), added_mass=tuple(added[i])),
            (float(speeds[i] * math.cos(angles[i])), float(speeds[i] * math.sin(angles[i])), 0.0),
            int(noise_seeds[i]),
        )
        for i in range(n)
    ]
