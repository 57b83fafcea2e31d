"""Off-design vehicles: a vehicle's parameters with its mass, added mass and damping scaled.

Pure functions on :class:`vehicle.params.VehicleParams`; nothing else of the vehicle changes.
The mass is scaled as inertia only: weight and buoyancy (the trim, weighed separately) are
kept, as are the moments of inertia, the thrusters and the sensors. Damping scales the
linear and the quadratic coefficients alike. Used by ``--sim-scale`` on ``rov-station sim``
and ``compare``, the ensemble tuner and the off-design tables.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

from vehicle.params import VehicleParams


@dataclass(frozen=True, slots=True)
class VehicleScale:
    """Scale factors (dimensionless, > 0): ``damping`` on every linear and quadratic damping
    coefficient, ``mass`` on the rigid-body mass, ``added_mass`` on every added-mass
    coefficient. All 1: the vehicle as its file describes it."""

    damping: float = 1.0
    mass: float = 1.0
    added_mass: float = 1.0

    def __post_init__(self) -> None:
        for name in ("damping", "mass", "added_mass"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} = {value!r}: expected a finite scale factor > 0")

    @property
    def is_identity(self) -> bool:
        return self.damping == 1.0 and self.mass == 1.0 and self.added_mass == 1.0

    def describe(self) -> str:
        """``damping=0.6,mass=1.3,added_mass=1`` (the form :func:`parse_scale` reads)."""
        return f"damping={self.damping:g},mass={self.mass:g},added_mass={self.added_mass:g}"


def scale_vehicle(
    params: VehicleParams,
    scale: VehicleScale | None = None,
    *,
    damping: float | Sequence[float] = 1.0,
    mass: float = 1.0,
    added_mass: float | Sequence[float] = 1.0,
) -> VehicleParams:
    """A copy of ``params`` with damping, mass and added mass scaled.

    Either a :class:`VehicleScale` or the keyword factors; ``damping`` and ``added_mass``
    may also be six factors (one per DOF, surge..yaw) for a per-axis perturbation. The name
    gets the scale appended when any factor differs from 1 (it shows in logs and tables).
    """
    if scale is not None:
        damping, mass, added_mass = scale.damping, scale.mass, scale.added_mass
    d = _six(damping, "damping")
    a = _six(added_mass, "added_mass")
    if not (math.isfinite(mass) and mass > 0.0):
        raise ValueError(f"mass = {mass!r}: expected a finite scale factor > 0")
    if all(f == 1.0 for f in (*d, *a)) and mass == 1.0:
        return params
    return dataclasses.replace(
        params,
        name=f"{params.name} (scaled)",
        mass_kg=params.mass_kg * mass,
        added_mass=tuple(v * f for v, f in zip(params.added_mass, a, strict=True)),
        linear_damping=tuple(v * f for v, f in zip(params.linear_damping, d, strict=True)),
        quadratic_damping=tuple(v * f for v, f in zip(params.quadratic_damping, d, strict=True)),
    )


def _six(value: float | Sequence[float], name: str) -> tuple[float, ...]:
    factors = (float(value),) * 6 if isinstance(value, int | float) else tuple(float(v) for v in value)
    if len(factors) != 6 or not all(math.isfinite(f) and f > 0.0 for f in factors):
        raise ValueError(f"{name} = {value!r}: expected one factor > 0, or six (one per DOF)")
    return factors


def parse_scale(text: str) -> VehicleScale:
    """``damping=0.6,mass=1.3`` (any of damping, mass, added_mass; missing ones are 1)."""
    values: dict[str, float] = {}
    for item in (p.strip() for p in text.split(",")):
        if not item:
            continue
        key, sep, raw = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or key not in ("damping", "mass", "added_mass"):
            raise ValueError(
                f"{text!r}: expected KEY=FACTOR pairs, KEY one of damping, mass, added_mass (e.g. damping=0.6,mass=1.3)"
            )
        try:
            values[key] = float(raw)
        except ValueError:
            raise ValueError(f"{text!r}: {key} = {raw!r}: expected a number") from None
    return VehicleScale(**values)
