"""The vehicle ensemble the shipped gains are tuned and judged over (issue 11).

``EnsembleSpread``: each damping coefficient scaled by its own factor uniform in
[1 - damping, 1 + damping], the mass and each added-mass coefficient likewise with ``mass``
and ``added_mass``, a constant horizontal current of speed uniform in [0, current_m_s] from a
uniform direction, each vehicle its own sensor-noise stream, and optionally an extra
measurement latency uniform in [0, latency_s] (station.review.batch.VehicleCase). The default
is issue 11's: damping x0.5..1.5, mass and added mass x0.7..1.3, current 0..0.25 m/s any
direction, no extra latency; the tuning ensemble (``TUNING_SPREAD``) adds latency 0..0.15 s,
as a HIL link has (tests/station/test_incidents.py: gains tuned without it limit-cycled).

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
    latency_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("damping", "mass", "added_mass"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"{name} = {value!r}: expected a relative spread in [0, 1)")
        if not (math.isfinite(self.current_m_s) and self.current_m_s >= 0.0):
            raise ValueError(f"current_m_s = {self.current_m_s!r}: expected a finite speed >= 0")
        if not (math.isfinite(self.latency_s) and 0.0 <= self.latency_s <= 2.0):
            raise ValueError(f"latency_s = {self.latency_s!r}: expected a latency in [0, 2] s")

    def describe(self) -> str:
        return (
            f"damping x{1 - self.damping:g}..{1 + self.damping:g}, mass and added mass "
            f"x{1 - self.mass:g}..{1 + self.mass:g} / x{1 - self.added_mass:g}..{1 + self.added_mass:g}, "
            f"current 0..{self.current_m_s:g} m/s from any direction, own sensor noise"
            + (f", measurement latency 0..{self.latency_s:g} s" if self.latency_s else "")
        )


NOMINAL = EnsembleSpread(damping=0.0, mass=0.0, added_mass=0.0, current_m_s=0.0)
TUNING_SPREAD = EnsembleSpread(latency_s=0.15)


def ensemble_cases(vehicle: VehicleParams, n: int, spread: EnsembleSpread = EnsembleSpread(), *, seed: int = 0) -> list[VehicleCase]:
    """``n`` vehicles drawn around ``vehicle`` (see the module docstring); the same seed gives
    the same vehicles, currents and noise seeds."""
    if n < 1:
        raise ValueError(f"n = {n}: expected at least one vehicle")
    seq = np.random.SeedSequence(seed)
    param_seq, current_seq, noise_seq, latency_seq = seq.spawn(4)  # the first three as before latency
    rng = np.random.default_rng(param_seq)
    crng = np.random.default_rng(current_seq)
    damping = rng.uniform(1.0 - spread.damping, 1.0 + spread.damping, (n, 6))
    mass = rng.uniform(1.0 - spread.mass, 1.0 + spread.mass, n)
    added = rng.uniform(1.0 - spread.added_mass, 1.0 + spread.added_mass, (n, 6))
    speeds = crng.uniform(0.0, spread.current_m_s, n)
    angles = crng.uniform(-math.pi, math.pi, n)
    noise_seeds = noise_seq.generate_state(n)
    latency = np.random.default_rng(latency_seq).uniform(0.0, spread.latency_s, n) if spread.latency_s else np.zeros(n)
    return [
        VehicleCase(
            scale_vehicle(vehicle, damping=tuple(damping[i]), mass=float(mass[i]), added_mass=tuple(added[i])),
            (float(speeds[i] * math.cos(angles[i])), float(speeds[i] * math.sin(angles[i])), 0.0),
            int(noise_seeds[i]),
            float(latency[i]),
        )
        for i in range(n)
    ]
