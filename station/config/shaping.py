"""Per-axis velocity and acceleration limits for reference shaping (station and mission files)."""

from __future__ import annotations

import math

from pydantic import Field

from station.config.base import ConfigModel


class AxisShaping(ConfigModel):
    max_velocity: float = Field(gt=0.0, description="m/s (north, east, depth) or deg/s (heading)")
    max_acceleration: float = Field(gt=0.0, description="m/s^2 or deg/s^2")


class ShapingSection(ConfigModel):
    north: AxisShaping = AxisShaping(max_velocity=0.3, max_acceleration=0.1)
    east: AxisShaping = AxisShaping(max_velocity=0.3, max_acceleration=0.1)
    depth: AxisShaping = AxisShaping(max_velocity=0.25, max_acceleration=0.1)
    heading: AxisShaping = AxisShaping(max_velocity=30.0, max_acceleration=20.0)

    def limits(self):  # -> station.reference.ShapingLimits (imported late: reference imports config)
        from station.reference import ShapingLimits

        axes = (self.north, self.east, self.depth)
        return ShapingLimits(
            max_velocity=(*(a.max_velocity for a in axes), math.radians(self.heading.max_velocity)),
            max_acceleration=(
                *(a.max_acceleration for a in axes),
                math.radians(self.heading.max_acceleration),
            ),
        )
