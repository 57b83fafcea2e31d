"""Per-axis velocity and acceleration limits for reference shaping (station and mission files)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from pydantic import Field

from station.config.base import ConfigModel


@dataclass(frozen=True, slots=True)
class ShapingLimits:
    """Per-axis limits [north, east, depth, heading]: m/s (rad/s) and m/s^2 (rad/s^2); what
    :class:`station.reference.ReferenceShaper` runs on."""

    max_velocity: tuple[float, float, float, float] = (0.3, 0.3, 0.25, math.radians(30.0))
    max_acceleration: tuple[float, float, float, float] = (0.1, 0.1, 0.1, math.radians(20.0))


class AxisShaping(ConfigModel):
    max_velocity: float = Field(gt=0.0, description="m/s (north, east, depth) or deg/s (heading)")
    max_acceleration: float = Field(gt=0.0, description="m/s^2 or deg/s^2")


class ShapingSection(ConfigModel):
    north: AxisShaping = AxisShaping(max_velocity=0.3, max_acceleration=0.1)
    east: AxisShaping = AxisShaping(max_velocity=0.3, max_acceleration=0.1)
    depth: AxisShaping = AxisShaping(max_velocity=0.25, max_acceleration=0.1)
    heading: AxisShaping = AxisShaping(max_velocity=30.0, max_acceleration=20.0)

    def limits(self) -> ShapingLimits:
        """The limits in SI units (heading in radians)."""
        n, e, d, h = self.north, self.east, self.depth, self.heading
        return ShapingLimits(
            max_velocity=(n.max_velocity, e.max_velocity, d.max_velocity, math.radians(h.max_velocity)),
            max_acceleration=(n.max_acceleration, e.max_acceleration, d.max_acceleration, math.radians(h.max_acceleration)),
        )
