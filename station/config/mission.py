"""Mission files (``configs/missions/*.toml``): timed setpoints and holds.

A mission starts from ``[start]`` (where the simulated vehicle is placed and where the
reference begins) and applies each ``[[steps]]`` entry at its time: the axes it names get a
new target, the others keep theirs; ``hold = true`` freezes every axis where its shaped
reference can stop. Headings are in degrees in the file, radians everywhere after loading.
"""

from __future__ import annotations

import math
from pathlib import Path

from pydantic import Field, model_validator

from station.config.base import ConfigModel, load_model
from station.config.shaping import ShapingSection
from station.paths import shipped


class Pose(ConfigModel):
    """A point in the NED earth frame plus a heading."""

    north_m: float = 0.0
    east_m: float = 0.0
    depth_m: float = Field(default=0.0, ge=0.0, le=300.0)
    heading_deg: float = Field(default=0.0, ge=-360.0, le=360.0)

    def as_array(self) -> tuple[float, float, float, float]:
        """[north_m, east_m, depth_m, heading_rad]."""
        return (self.north_m, self.east_m, self.depth_m, math.radians(self.heading_deg))


class MissionStep(ConfigModel):
    t_s: float = Field(ge=0.0, description="time from mission start at which the step applies")
    north_m: float | None = None
    east_m: float | None = None
    depth_m: float | None = Field(None, ge=0.0, le=300.0)
    heading_deg: float | None = Field(None, ge=-360.0, le=360.0)
    hold: bool = False
    label: str = ""

    @model_validator(mode="after")
    def _does_something(self) -> MissionStep:
        targets = (self.north_m, self.east_m, self.depth_m, self.heading_deg)
        if self.hold and any(t is not None for t in targets):
            raise ValueError("hold = true: expected no targets in a hold step (a hold freezes every axis)")
        if not self.hold and all(t is None for t in targets):
            raise ValueError(
                "expected at least one of north_m, east_m, depth_m, heading_deg, or hold = true"
            )
        return self

    def targets(self) -> tuple[float | None, float | None, float | None, float | None]:
        """[north_m, east_m, depth_m, heading_rad] with None for axes the step leaves alone."""
        heading = None if self.heading_deg is None else math.radians(self.heading_deg)
        return (self.north_m, self.east_m, self.depth_m, heading)


class MissionConfig(ConfigModel):
    name: str
    description: str = ""
    duration_s: float = Field(gt=0.0, le=86_400.0)
    start: Pose = Pose()
    shaping: ShapingSection | None = None  # overrides the station's reference limits
    steps: list[MissionStep] = Field(default_factory=list)

    @model_validator(mode="after")
    def _ordered(self) -> MissionConfig:
        times = [s.t_s for s in self.steps]
        for i, (a, b) in enumerate(zip(times, times[1:])):
            if b < a:
                raise ValueError(f"steps[{i + 1}].t_s = {b}: expected steps in time order (>= {a})")
        if times and times[-1] > self.duration_s:
            raise ValueError(
                f"steps[{len(times) - 1}].t_s = {times[-1]}: expected within duration_s = {self.duration_s}"
            )
        return self


def load_mission(name_or_path: str | Path) -> MissionConfig:
    """Load a mission file; a bare name (``paper_yaw``) means ``configs/missions/<name>.toml``."""
    return load_model(MissionConfig, shipped("missions", name_or_path))
