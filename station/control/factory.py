"""Build the configured control law: ``make_controller(config, model) -> Controller``."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from station.config.controller import (
    AXIS_NAMES,
    ControllerConfig,
    FsmcConfig,
    PidConfig,
    SmcConfig,
)
from station.control.model import NominalModel
from station.control.pid import PidController, PidGains
from station.control.smc import (
    FixedGain,
    FuzzyGain,
    FuzzySlidingModeController,
    SlidingGains,
    SlidingModeController,
)
from station.control.switching import AxisSwitching
from station.control.types import AxisOutput, AxisReference, AxisState


@runtime_checkable
class Controller(Protocol):
    """A 4-axis control law: errors in, generalised force per axis out.

    ``update`` receives the time step dt_s (s) and never reads a clock; ``reset`` forgets any
    state (integrals) on arming or a mode change.
    """

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput: ...

    def reset(self) -> None: ...


def _per_axis(config: FsmcConfig | SmcConfig | PidConfig, key: str, missing: float = np.inf) -> np.ndarray:
    values = [getattr(getattr(config, axis), key) for axis in AXIS_NAMES]
    return np.array([missing if v is None else v for v in values], dtype=float)


def sliding_gains(config: FsmcConfig | SmcConfig) -> SlidingGains:
    """Surface, reaching and switching gains of a sliding-mode file, as (4,) arrays."""
    kinds = tuple(getattr(config, axis).switching for axis in AXIS_NAMES)
    phi = _per_axis(config, "phi")
    return SlidingGains(
        c=_per_axis(config, "c"),
        eps=_per_axis(config, "eps"),
        switching=AxisSwitching(kinds=kinds, phi=phi),
        force_limit=_per_axis(config, "force_limit"),
        ki=_per_axis(config, "ki", missing=0.0),
        integral_limit=_per_axis(config, "integral_limit"),
        dob_bandwidth_rad_s=_per_axis(config, "dob_bandwidth_rad_s", missing=0.0),
    )


def pid_gains(config: PidConfig) -> PidGains:
    return PidGains(
        kp=_per_axis(config, "kp"),
        ki=_per_axis(config, "ki"),
        kd=_per_axis(config, "kd"),
        integral_limit=_per_axis(config, "integral_limit"),
        output_limit=_per_axis(config, "output_limit"),
        d_filter_s=_per_axis(config, "d_filter_s", missing=0.0),
    )


def make_controller(config: ControllerConfig, model: NominalModel) -> Controller:
    """The controller ``config.kind`` names (fsmc | smc | pid), on the nominal ``model``."""
    if isinstance(config, FsmcConfig):
        fuzzy = FuzzyGain(
            k_min=_per_axis(config, "k_min"),
            k_max=_per_axis(config, "k_max"),
            slope_e=_per_axis(config, "slope_e"),
            slope_de=_per_axis(config, "slope_de"),
        )
        return FuzzySlidingModeController(model, sliding_gains(config), fuzzy)
    if isinstance(config, SmcConfig):
        return SlidingModeController(model, sliding_gains(config), FixedGain(k=_per_axis(config, "k")))
    if isinstance(config, PidConfig):
        return PidController(model, pid_gains(config), feedforward=config.feedforward)
    raise TypeError(f"make_controller: unsupported controller config {type(config).__name__}")
