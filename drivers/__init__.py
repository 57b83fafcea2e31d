"""Vehicle drivers behind one protocol, found by name and imported only when asked for.

Like python-can's interface registry: a plain dict of name -> "module:Class".
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from drivers.base import Driver, DriverBase
from drivers.messages import DriverError, Health, Measurement, ThrusterCommands

if TYPE_CHECKING:
    from vehicle.params import VehicleParams

DRIVERS: dict[str, str] = {
    "sim": "drivers.sim_driver:SimDriver",
    "mavlink": "drivers.mavlink.driver:MavlinkDriver",
    "socketcan": "drivers.socketcan.driver:SocketCanDriver",
}


class UnknownDriverError(ValueError):
    pass


def driver_class(name: str) -> type:
    """The driver class registered under ``name``, imported now.

    Raises UnknownDriverError for a name not in DRIVERS, and for a driver whose
    dependencies are not installed (naming the missing module).
    """
    try:
        target = DRIVERS[name]
    except KeyError:
        raise UnknownDriverError(
            f"unknown driver {name!r}: expected one of {', '.join(sorted(DRIVERS))}"
        ) from None
    module_name, _, class_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise UnknownDriverError(
            f"driver {name!r} cannot be loaded: module {exc.name!r} is not installed"
        ) from exc
    return getattr(module, class_name)


def create_driver(
    name: str, settings: Mapping[str, Any], *, vehicle: VehicleParams, now: Callable[[], float]
) -> Driver:
    """Construct the driver ``name`` with its settings table, the vehicle and the station clock."""
    return driver_class(name)(settings, vehicle=vehicle, now=now)  # type: ignore[no-any-return]


__all__ = [
    "DRIVERS",
    "Driver",
    "DriverBase",
    "DriverError",
    "Health",
    "Measurement",
    "ThrusterCommands",
    "UnknownDriverError",
    "create_driver",
    "driver_class",
]
