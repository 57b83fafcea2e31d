"""SocketCAN driver: a CAN-bus ROV through a DBC-described protocol (python-can + cantools)."""

from drivers.socketcan.driver import SocketCanDriver
from drivers.socketcan.settings import SocketCanSettings

__all__ = ["SocketCanDriver", "SocketCanSettings"]
