"""Study files: ``rov-station sweep STUDY.toml``.

A study is a design over *factors* flown as vectorised batches of vehicles. Each point of
the design fixes one value per factor; an ensemble of ``vehicles_per_point`` perturbed
vehicles flies every point, cut into tasks of ``vehicles_per_task`` vehicles.

    name = "heave-gains"
    missions = ["depth_step"]              # shipped names or files; a factor of the design
    vehicle = "bluerov2_heavy"             # the station's model (what the controller knows)
    sim_vehicle = "bluerov2_heavy"         # what the simulator flies (default: vehicle)
    duration_s = 20.0                      # default: each mission's own length
    seed = 7
    vehicles_per_point = 40
    vehicles_per_task = 20
    metrics = ["heave.iae", "run.diverged"]   # default: every metric

    [design]
    kind = "grid"                          # "grid": every combination; "random": samples
    samples = 16                           # random only

    [factors]                              # applied to the simulated vehicle, per point
    damping_scale = [0.6, 1.0]             # grid: the values; random: [low, high]
    mass_scale = [1.0]
    added_mass_scale = [1.0]
    current_m_s = [0.0, 0.2]               # Monte Carlo current magnitude bound (random direction)
    perturb = [0.3]                        # +- spread of mass, added mass, damping per vehicle

    [[controllers]]
    name = "fsmc"                          # shipped name or file
    [controllers.gains]                    # optional: "axis.gain" -> values (grid) or [low, high]
    "heave.k_max" = [1.5, 2.0, 3.0]

Units: seconds, metres per second; scale factors are dimensionless multipliers of the
simulated vehicle's own coefficients (the station's model is never changed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from station.config.base import ConfigModel, load_model
from station.config.controller import AXIS_NAMES

PositiveInt = Annotated[int, Field(gt=0, strict=True)]
FactorValues = Annotated[list[float], Field(min_length=1)]

FACTOR_NAMES = ("damping_scale", "mass_scale", "added_mass_scale", "current_m_s", "perturb")


class DesignConfig(ConfigModel):
    kind: Literal["grid", "random"] = "grid"
    samples: PositiveInt | None = None

    @model_validator(mode="after")
    def _samples_for_random(self) -> DesignConfig:
        if self.kind == "random" and self.samples is None:
            raise ValueError("design.samples = None: expected a number of samples for kind = 'random'")
        return self


class FactorsConfig(ConfigModel):
    """Factors of the simulated vehicle and its water; each a list of values (grid) or a
    [low, high] range (random design)."""

    damping_scale: FactorValues = [1.0]
    mass_scale: FactorValues = [1.0]
    added_mass_scale: FactorValues = [1.0]
    current_m_s: FactorValues = [0.0]
    perturb: FactorValues = [0.0]

    @model_validator(mode="after")
    def _ranges(self) -> FactorsConfig:
        for name in FACTOR_NAMES:
            values = getattr(self, name)
            low = 0.0 if name in ("current_m_s", "perturb") else 1e-6
            for i, v in enumerate(values):
                if v < low:
                    raise ValueError(f"factors.{name}[{i}] = {v!r}: expected a value >= {low:g}")
                if name == "perturb" and v >= 1.0:
                    raise ValueError(f"factors.{name}[{i}] = {v!r}: expected a fraction in [0, 1)")
        return self


class ControllerEntry(ConfigModel):
    name: str
    gains: dict[str, FactorValues] = {}

    @field_validator("gains")
    @classmethod
    def _gain_keys(cls, gains: dict[str, list[float]]) -> dict[str, list[float]]:
        for key in gains:
            axis, _, gain = key.partition(".")
            if axis not in AXIS_NAMES or not gain:
                raise ValueError(f"gains key {key!r}: expected 'axis.gain' with axis one of {', '.join(AXIS_NAMES)}")
        return gains


class StudyConfig(ConfigModel):
    name: str
    description: str = ""
    missions: Annotated[list[str], Field(min_length=1)]
    vehicle: str = "bluerov2_heavy"
    sim_vehicle: str | None = None
    station: str = "sim"
    plant: Literal["6dof", "4dof"] | None = None
    duration_s: Annotated[float, Field(gt=0)] | None = None
    seed: Annotated[int, Field(ge=0, strict=True)] = 0
    vehicles_per_point: PositiveInt = 10
    vehicles_per_task: PositiveInt = 10
    metrics: list[str] | None = None
    design: DesignConfig = DesignConfig()
    factors: FactorsConfig = FactorsConfig()
    controllers: Annotated[list[ControllerEntry], Field(min_length=1)]

    @model_validator(mode="after")
    def _random_ranges(self) -> StudyConfig:
        if self.design.kind != "random":
            return self
        ranges = {f"factors.{n}": getattr(self.factors, n) for n in FACTOR_NAMES}
        for i, c in enumerate(self.controllers):
            ranges.update({f"controllers[{i}].gains.{k}": v for k, v in c.gains.items()})
        for key, values in ranges.items():
            if len(values) not in (1, 2) or values[0] > values[-1]:
                raise ValueError(f"{key} = {values!r}: a random design expects [low, high] with low <= high (or one value)")
        return self


def load_study(path: str | Path) -> StudyConfig:
    """Load and validate a study file (ConfigError names file, key and value)."""
    return load_model(StudyConfig, Path(path))
