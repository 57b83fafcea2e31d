"""The vehicle ensemble the shipped gains are tuned and judged over (issue 11).

``EnsembleSpread``: each damping coefficient scaled by its own factor uniform in
[1 - damping, 1 + damping], the mass and each added-mass coefficient likewise with ``mass``
and ``added_mass``, a constant horizontal current of speed uniform in [0, current_m_s] from a
uniform direction, each vehicle its own sensor-noise stream, and optionally an extra
measurement latency uniform in [0, latency_s] (station.review.batch.VehicleCase). The default
is issue 11's: damping x0.5..1.5, mass and added mass x0.7..1.3, current 0..0.25 m/s any
direction, no extra latency; the tuning ensemble (``TUNING_SPREAD``) adds latency 0..0.15 s,
as a HIL link has (tests/station/test_incidents.py: gains tuned without it limit-cycled).

``ensemble_cases(vehicle, n, spread, seed)`` draws the vehicles (pure: the same seed and n give
the same vehicles); the station's model stays the nominal ``vehicle`` (run_batch's ``nominal``).
Vehicle i depends on n as well as the seed: each factor is drawn for all n vehicles from one
stream (every damping, then every mass, ...), so only the noise seeds and the first vehicle's
damping are shared between two sizes. "Vehicle i" of a page therefore means row i of that
page's n-vehicle draw (the page prints the drawn numbers, station.review.compare.drawn_vehicles);
the draws were left as they are because the shipped gains were tuned on them.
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
    """``n`` vehicles drawn around ``vehicle`` (see the module docstring); the same seed and
    ``n`` give the same vehicles, currents and noise seeds (vehicle i depends on n)."""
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


DOF_INDEX = {"surge": 0, "sway": 1, "heave": 2, "roll": 3, "pitch": 4, "yaw": 5}


@dataclass(frozen=True, slots=True)
class Corner:
    """One extreme vehicle of the ensemble: damping factor per DOF (surge..yaw), mass and
    added-mass factor, a NED current (m/s), and a label for tables."""

    label: str
    damping: tuple[float, ...]
    mass: float
    current_ned_m_s: tuple[float, float, float]


def corners(spread: EnsembleSpread, dofs: tuple[str, ...]) -> list[Corner]:
    """The worst-case vehicles of ``spread`` for tuning the axes ``dofs`` (station.review.tuning).

    Per DOF of ``dofs``: its damping at the low end (1 - damping) with every other DOF as filed
    (the failure the ensemble showed: the model term cancels the file's drag and a less damped
    axis gets negative damping), crossed with the mass and added mass at both ends and with no
    current or the largest one along that DOF (surge: flowing south, against a north leg;
    sway, heave and yaw: flowing east, across it): four vehicles each. Then the three global
    corners: every damping low, mass at either end, the largest current flowing east (across
    the north leg); and every damping high, mass low, no current (the over-damped, light end).
    No extra measurement latency (the judged ensemble has none; see tuning's docstring)."""
    lo_d, hi_d = 1.0 - spread.damping, 1.0 + spread.damping
    lo_m, hi_m = 1.0 - spread.mass, 1.0 + spread.mass
    c = spread.current_m_s
    out = []
    for dof in dofs:
        i = DOF_INDEX[dof]
        damping = tuple(lo_d if j == i else 1.0 for j in range(6))
        along = (-c, 0.0, 0.0) if dof == "surge" else (0.0, c, 0.0)
        towards = "south" if dof == "surge" else "east"
        for mass in (lo_m, hi_m):
            out.append(Corner(f"{dof} damping x{lo_d:g}, mass x{mass:g}, no current", damping, mass, (0.0, 0.0, 0.0)))
            if c > 0.0:
                out.append(Corner(f"{dof} damping x{lo_d:g}, mass x{mass:g}, {c:g} m/s towards {towards}", damping, mass, along))
    for mass in (hi_m, lo_m):
        out.append(Corner(f"all damping x{lo_d:g}, mass x{mass:g}, {c:g} m/s towards east", (lo_d,) * 6, mass, (0.0, c, 0.0)))
    out.append(Corner(f"all damping x{hi_d:g}, mass x{lo_m:g}, no current", (hi_d,) * 6, lo_m, (0.0, 0.0, 0.0)))
    unique: dict[tuple, Corner] = {}
    for corner in out:  # a spread without width on some factor repeats vehicles: fly each once
        unique.setdefault((corner.damping, corner.mass, corner.current_ned_m_s), corner)
    return list(unique.values())


def corner_cases(vehicle: VehicleParams, corner_list: list[Corner], *, seed: int = 0) -> list[VehicleCase]:
    """The corner vehicles around ``vehicle`` (mass and added mass scaled alike), each with
    its own noise stream drawn from ``seed``."""
    noise = np.random.SeedSequence([seed, 7919]).generate_state(max(len(corner_list), 1))
    return [
        VehicleCase(
            scale_vehicle(vehicle, damping=k.damping, mass=k.mass, added_mass=k.mass),
            k.current_ned_m_s,
            int(noise[i]),
            0.0,
        )
        for i, k in enumerate(corner_list)
    ]
