"""Gamepad mapping files (configs/gamepads/*.toml): which SDL joystick axis and button does
what, for one model of pad, and how the sticks are shaped.

    name, source          the pad, and where its axis/button numbers come from
    [axes]                surge, sway, heave, yaw = { axis = N, invert = bool }
    [buttons]             deadman, arm, disarm, hold, estop, manual, take,
                          gain_up, gain_down, depth_hold, heading_hold = button number
    deadzone              |stick| below this is zero (0..0.5); the rest is rescaled to 0..1
    expo                  0 = linear .. 1 = cubic: y = (1 - expo) x + expo x^3
    input_timeout_s       in MANUAL, no input event for this long is a failsafe (0 = off)
    max_fraction          full stick = this fraction of the vehicle's reachable force per axis
    gain_steps            the stick gains the gain buttons step through (fractions)

Numbers are SDL's joystick numbering as pygame 2 reports it on Linux (``pygame.joystick``);
an operator checks a pad with ``rov-station gamepad`` (prints every event).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator

from station.config.base import ConfigModel, load_model
from station.paths import shipped

AxisNumber = Annotated[int, Field(ge=0, le=31, strict=True)]
ButtonNumber = Annotated[int, Field(ge=0, le=63, strict=True)]


class AxisMap(ConfigModel):
    axis: AxisNumber
    invert: bool = False


class Axes(ConfigModel):
    """Stick axis per vehicle axis: surge forward, sway right, heave down, yaw right (FRD)."""

    surge: AxisMap
    sway: AxisMap
    heave: AxisMap
    yaw: AxisMap


class Buttons(ConfigModel):
    deadman: ButtonNumber
    arm: ButtonNumber
    disarm: ButtonNumber
    hold: ButtonNumber
    estop: ButtonNumber
    manual: ButtonNumber
    take: ButtonNumber
    gain_up: ButtonNumber
    gain_down: ButtonNumber
    depth_hold: ButtonNumber
    heading_hold: ButtonNumber


class GamepadMap(ConfigModel):
    name: str
    source: str
    axes: Axes
    buttons: Buttons
    deadzone: Annotated[float, Field(ge=0.0, le=0.5)] = 0.08
    expo: Annotated[float, Field(ge=0.0, le=1.0)] = 0.4
    input_timeout_s: Annotated[float, Field(ge=0.0, le=60.0)] = 10.0
    max_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = 0.8
    gain_steps: tuple[Annotated[float, Field(gt=0.0, le=1.0)], ...] = (0.25, 0.5, 0.75, 1.0)
    start_gain: Annotated[float, Field(gt=0.0, le=1.0)] = 0.5

    @field_validator("buttons")
    @classmethod
    def _distinct(cls, value: Buttons) -> Buttons:
        numbers = value.model_dump()
        seen: dict[int, str] = {}
        for role, number in numbers.items():
            if number in seen:
                raise ValueError(f"button {number} is both {seen[number]} and {role}: expected one role per button")
            seen[number] = role
        return value

    @field_validator("gain_steps")
    @classmethod
    def _increasing(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        if not value or any(b <= a for a, b in zip(value, value[1:])):
            raise ValueError("expected a non-empty, strictly increasing list of fractions")
        return value


def load_gamepad(name_or_path: str | Path) -> GamepadMap:
    """A mapping file; a bare name (``xbox``) means ``configs/gamepads/xbox.toml``. Raises ConfigError."""
    return load_model(GamepadMap, shipped("gamepads", name_or_path))
