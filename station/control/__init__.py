"""The 4-DOF control law: nominal model, body-frame errors, SMC / FSMC / PID, factory."""

from station.control.errors import axis_errors, wrap_angle
from station.control.factory import Controller, make_controller
from station.control.fuzzy import adapt_gain, normalise
from station.control.model import NominalModel, alpha, f_vis, nominal_model
from station.control.pid import PidController, PidGains
from station.control.smc import (
    FixedGain,
    FuzzyGain,
    FuzzySlidingModeController,
    SlidingGains,
    SlidingModeController,
    sliding_mode_step,
)
from station.control.switching import AxisSwitching
from station.control.types import AXES, AxisOutput, AxisReference, AxisState

__all__ = [
    "AXES",
    "AxisOutput",
    "AxisReference",
    "AxisState",
    "AxisSwitching",
    "Controller",
    "FixedGain",
    "FuzzyGain",
    "FuzzySlidingModeController",
    "NominalModel",
    "PidController",
    "PidGains",
    "SlidingGains",
    "SlidingModeController",
    "adapt_gain",
    "alpha",
    "axis_errors",
    "f_vis",
    "make_controller",
    "nominal_model",
    "normalise",
    "sliding_mode_step",
    "wrap_angle",
]
