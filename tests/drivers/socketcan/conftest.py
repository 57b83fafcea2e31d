"""Fixtures for the SocketCAN driver tests: a hand-set clock, a private virtual CAN channel
and a scripted vehicle that puts exact DBC frames on it."""

from __future__ import annotations

import itertools

import can
import cantools
import pytest

from drivers.socketcan import SocketCanDriver
from drivers.socketcan.dbc import SHIPPED_DBC_DIR
from station.config.vehicle import load_vehicle

DBC_PATH = SHIPPED_DBC_DIR / "rov.dbc"
_channels = itertools.count()


class ManualClock:
    """The station clock, moved by hand."""

    def __init__(self, t_s: float = 100.0) -> None:
        self.t = t_s

    def __call__(self) -> float:
        return self.t


class ScriptedVehicle:
    """The vehicle end of a virtual bus: sends exact DBC frames, records what it receives."""

    def __init__(self, channel: str) -> None:
        self.db = cantools.database.load_file(str(DBC_PATH))
        self.bus = can.Bus(interface="virtual", channel=channel)
        self._counters: dict[str, int] = {}

    def frame(self, name: str, counter: int | None = None, **values: float) -> can.Message:
        m = self.db.get_message_by_name(name)
        data = {s.name: 0 for s in m.signals}
        data.update(values)
        if "Counter" in data and "Counter" not in values:
            data["Counter"] = self._counters.get(name, 0) if counter is None else counter
            self._counters[name] = (data["Counter"] + 1) % 16
        return can.Message(arbitration_id=m.frame_id, is_extended_id=False, data=m.encode(data, strict=False))

    def send(self, name: str, **values: float) -> can.Message:
        msg = self.frame(name, **values)
        self.bus.send(msg)
        return msg

    def send_raw(self, msg: can.Message) -> None:
        self.bus.send(msg)

    def received(self, timeout_s: float = 0.0) -> list[can.Message]:
        out = []
        while (msg := self.bus.recv(timeout_s)) is not None:
            out.append(msg)
            timeout_s = 0.0
        return out

    def decode(self, msg: can.Message) -> tuple[str, dict[str, float]]:
        m = self.db.get_message_by_frame_id(msg.arbitration_id)
        return m.name, m.decode(bytes(msg.data), decode_choices=False)

    def received_decoded(self, timeout_s: float = 0.0) -> list[tuple[str, dict[str, float]]]:
        return [self.decode(m) for m in self.received(timeout_s) if not m.is_extended_id]

    def close(self) -> None:
        self.bus.shutdown()


@pytest.fixture(scope="session")
def params():
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.fixture
def channel() -> str:
    return f"socketcan-test-{next(_channels)}"


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture
def vehicle(channel):
    v = ScriptedVehicle(channel)
    yield v
    v.close()


@pytest.fixture
def make_driver(params, channel, clock):
    """make_driver(**settings) -> an open SocketCanDriver on the test's channel."""
    drivers = []

    def make(**settings):
        driver = SocketCanDriver({"interface": "virtual", "channel": channel, **settings}, vehicle=params, now=clock)
        driver.open()
        drivers.append(driver)
        return driver

    yield make
    for d in drivers:
        d.close()


def _send_sensors(vehicle: ScriptedVehicle, driver: SocketCanDriver, **overrides: dict[str, float]) -> None:
    before = driver.store.counters()["rx_total"]
    frames = {
        "DEPTH": {"Depth": 1.5},
        "ATTITUDE": {"Heading": 90.0, "YawRate": 10.0, "Roll": 1.0, "Pitch": -2.0},
        "DVL_VELOCITY": {"VelX": 0.2, "VelY": -0.1, "VelZ": 0.05, "Fom": 0.002, "Valid": 1},
        "DVL_ALTITUDE": {"Altitude": 2.5, "Valid": 1},
        "VEHICLE_STATUS": {"BatteryVoltage": 15.8},
    }
    for name, values in frames.items():
        vehicle.send(name, **{**values, **overrides.get(name, {})})
    assert driver.store.wait_for_frames(before + len(frames), timeout_s=2.0)


@pytest.fixture
def feed(vehicle):
    """feed(driver, DEPTH={"Depth": 2.0}, ...): one of each sensor frame and a status frame
    (defaults below, overridden per message); returns once the driver has them all."""
    return lambda driver, **overrides: _send_sensors(vehicle, driver, **overrides)
