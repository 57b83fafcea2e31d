"""Controller files: ``configs/controllers/<name>.toml``.

A file names its law with ``kind = "fsmc" | "smc" | "pid"`` and has one table per axis,
``[surge]``, ``[sway]``, ``[heave]``, ``[yaw]``. Units: N, m, s for the translational axes;
N m, rad, s for yaw.

Sliding-mode axes (fsmc, smc):
    c > 0 (1/s), eps >= 0 (m/s^2 | rad/s^2), switching = "sign" | "sat" | "tanh" (default
    "sat"), phi > 0 (m/s | rad/s, boundary-layer width; required, ignored by "sign"),
    force_limit > 0 (N | N m, optional: clip of the commanded force).
    ki >= 0 (1/s^2, optional, default 0: integral of s in the reaching law),
    integral_limit > 0 (N | N m, optional: bound on the integral's force |E ki z|, and on the
    disturbance observer's estimate).
    dob_bandwidth_rad_s > 0 (rad/s, optional, default none: a first-order disturbance observer on
    the nominal model whose estimate is subtracted from the force; station/control/smc.py).
    smc: k > 0 (1/s). fsmc: 0 < k_min <= k_max (1/s), slope_e > 0 (1/m | 1/rad),
    slope_de > 0 (s/m | s/rad).
PID axes: kp, ki, kd >= 0, integral_limit > 0 (bound on |ki I|, N | N m), output_limit > 0,
d_filter_s >= 0 (s, derivative low-pass, default 0). PID file: feedforward = true | false
(default false): the model feed-forward E (xdd_d - alpha) and D on the velocity error.

Numbers must be numbers: strings and booleans are rejected, integers are accepted as floats.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationInfo, field_validator

from station.config.base import ConfigError, ConfigModel, read_toml, validate_data
from station.paths import shipped

AXIS_NAMES = ("surge", "sway", "heave", "yaw")
ControllerKind = Literal["fsmc", "smc", "pid"]

Positive = Annotated[float, Field(gt=0, strict=True)]
NonNegative = Annotated[float, Field(ge=0, strict=True)]


class SlidingAxisConfig(ConfigModel):
    """Gains of one axis shared by SMC and FSMC."""

    c: Positive
    eps: NonNegative
    switching: Literal["sign", "sat", "tanh"] = "sat"
    phi: Positive
    force_limit: Positive | None = None
    ki: NonNegative | None = None
    integral_limit: Positive | None = None
    dob_bandwidth_rad_s: Positive | None = None


class SmcAxisConfig(SlidingAxisConfig):
    k: Positive


class FsmcAxisConfig(SlidingAxisConfig):
    k_min: Positive
    k_max: Positive
    slope_e: Positive
    slope_de: Positive

    @field_validator("k_max")
    @classmethod
    def _k_max_at_least_k_min(cls, value: float, info: ValidationInfo) -> float:
        k_min = info.data.get("k_min")
        if k_min is not None and value < k_min:
            raise ValueError(f"expected k_max >= k_min = {k_min}")
        return value


class PidAxisConfig(ConfigModel):
    kp: NonNegative
    ki: NonNegative
    kd: NonNegative
    integral_limit: Positive
    output_limit: Positive
    d_filter_s: NonNegative | None = None


class FsmcConfig(ConfigModel):
    kind: Literal["fsmc"]
    description: str = ""
    surge: FsmcAxisConfig
    sway: FsmcAxisConfig
    heave: FsmcAxisConfig
    yaw: FsmcAxisConfig


class SmcConfig(ConfigModel):
    kind: Literal["smc"]
    description: str = ""
    surge: SmcAxisConfig
    sway: SmcAxisConfig
    heave: SmcAxisConfig
    yaw: SmcAxisConfig


class PidConfig(ConfigModel):
    kind: Literal["pid"]
    description: str = ""
    feedforward: bool = False
    surge: PidAxisConfig
    sway: PidAxisConfig
    heave: PidAxisConfig
    yaw: PidAxisConfig


ControllerConfig = FsmcConfig | SmcConfig | PidConfig
CONFIG_BY_KIND: dict[str, type[FsmcConfig] | type[SmcConfig] | type[PidConfig]] = {
    "fsmc": FsmcConfig,
    "smc": SmcConfig,
    "pid": PidConfig,
}


def controller_from_data(data: dict[str, Any], path: Path | str) -> ControllerConfig:
    """Validate an already-parsed controller table; errors name ``path``. Raises ConfigError."""
    kind = data.get("kind", "<missing>")
    if not isinstance(kind, str) or kind not in CONFIG_BY_KIND:
        raise ConfigError(path, [("kind", kind, f"expected one of {', '.join(map(repr, CONFIG_BY_KIND))}")])
    return validate_data(CONFIG_BY_KIND[kind], data, path)


def load_controller(name_or_path: str | Path) -> ControllerConfig:
    """Load a controller file: a bare name (``fsmc``) means ``configs/controllers/fsmc.toml``."""
    path = shipped("controllers", name_or_path)
    return controller_from_data(read_toml(path), path)
