"""The live parameters: names, current values, and a set turned into a loop Request.

    setpoint.depth_m, setpoint.heading_deg, setpoint.north_m, setpoint.east_m
    gains.<axis>.<key>     every number of the controller file's axis tables
                           (axis: surge | sway | heave | yaw; e.g. gains.heave.c)
    mode                   the safety state; set to ARMED, DISARMED or HOLD

A set is validated as a config file is (a gain change re-validates the whole controller
table with its pydantic model, so ``gains.heave.k_max`` below ``k_min`` is refused naming
both), and becomes one :class:`Request` applied at the next tick; ValueError says why not.
Pure functions: nothing here talks to a socket.
"""

from __future__ import annotations

import math
import re
from typing import Any

from station.config.base import ConfigError
from station.config.controller import ControllerConfig, controller_from_data
from station.operator.commands import Request, check_targets

SETPOINTS = {"setpoint.north_m": 0, "setpoint.east_m": 1, "setpoint.depth_m": 2, "setpoint.heading_deg": 3}
AXIS_KEYS = ("surge", "sway", "heave", "yaw")
MODES = {"ARMED": "arm", "DISARMED": "disarm", "HOLD": "hold"}
MISSION_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def gain_names(config: ControllerConfig) -> list[str]:
    """``gains.<axis>.<key>`` for every numeric key of the controller's axis tables."""
    names = []
    for axis in AXIS_KEYS:
        for key, value in getattr(config, axis).model_dump().items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                names.append(f"gains.{axis}.{key}")
    return names


def values(target: list[float] | tuple[float, ...], config: ControllerConfig, state_name: str) -> dict[str, Any]:
    """Every parameter's current value. ``target``: the reference shaper's (north, east,
    depth, heading rad); heading is shown in degrees, wrapped to (-180, 180]."""
    out: dict[str, Any] = {}
    for name, i in SETPOINTS.items():
        value = float(target[i])
        if name == "setpoint.heading_deg":
            value = math.degrees(math.remainder(value, 2 * math.pi))
            value = 180.0 if value <= -180.0 else value
        out[name] = value
    for name in gain_names(config):
        _, axis, key = name.split(".")
        out[name] = float(getattr(getattr(config, axis), key))
    out["mode"] = state_name
    return out


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} = {value!r}: expected a number")
    if not math.isfinite(value):
        raise ValueError(f"{name} = {value!r}: expected a finite number")
    return float(value)


def with_gain(config: ControllerConfig, name: str, value: Any) -> ControllerConfig:
    """The controller config with one gain changed, validated like the file; ValueError
    (the config error's text) when the value is refused."""
    parts = name.split(".")
    if len(parts) != 3 or parts[1] not in AXIS_KEYS or name not in gain_names(config):
        raise ValueError(f"{name}: unknown gain; expected one of {', '.join(gain_names(config))}")
    number = _number(name, value)
    data = config.model_dump()
    old = data[parts[1]][parts[2]]
    data[parts[1]][parts[2]] = int(number) if isinstance(old, int) and number.is_integer() else number
    try:
        return controller_from_data(data, f"live parameter {name}")
    except ConfigError as exc:
        raise ValueError(str(exc).replace("\n", "; ")) from None


def request_for(name: str, value: Any, config: ControllerConfig) -> Request:
    """The loop request that sets parameter ``name`` to ``value`` (source ``live``).
    Gains: ``Request("controller", name=..., value=new ControllerConfig)``."""
    if name in SETPOINTS:
        number = _number(name, value)
        targets: list[float | None] = [None, None, None, None]
        targets[SETPOINTS[name]] = math.radians(number) if name == "setpoint.heading_deg" else number
        checked = (targets[0], targets[1], targets[2], targets[3])
        reason = check_targets(checked)
        if reason is not None:
            raise ValueError(f"{name} = {value!r}: {reason}")
        return Request("setpoint", targets=checked, source="live", name=name)
    if name.startswith("gains."):
        return Request("controller", source="live", name=name, value=with_gain(config, name, value))
    if name == "mode":
        if not isinstance(value, str) or value.upper() not in MODES:
            raise ValueError(f"mode = {value!r}: expected one of {', '.join(MODES)}")
        return Request(MODES[value.upper()], source="live", name=name)
    raise ValueError(f"{name}: unknown parameter; expected setpoint.*, gains.<axis>.<key> or mode")


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); ValueError saying what was expected. Port 0 picks a
    free port."""
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = default_host
    if not host:
        raise ValueError(f"--live {text!r}: expected [HOST:]PORT, e.g. 8765 or 127.0.0.1:8765")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"--live {text!r}: port {port_text!r}: expected a number 0..65535") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"--live {text!r}: port {port}: expected 0..65535")
    return host, port
