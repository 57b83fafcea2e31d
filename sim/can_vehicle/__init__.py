"""A simulated ROV on a CAN bus behind ``configs/can/rov.dbc``: in-process on python-can's
virtual bus, or as its own process served over the socketcand protocol on TCP."""

from sim.can_vehicle.runner import RealtimeRunner, ServedVehicle, serve, virtual_channel
from sim.can_vehicle.socketcand import SocketcandServer
from sim.can_vehicle.vehicle import CanVehicle, CanVehicleSettings

__all__ = [
    "CanVehicle",
    "CanVehicleSettings",
    "RealtimeRunner",
    "ServedVehicle",
    "SocketcandServer",
    "serve",
    "virtual_channel",
]
