"""Fixtures for the simulated CAN vehicle: the vehicle on a private virtual channel, and a
station-side probe that sends and reads raw DBC frames on the same channel."""

from __future__ import annotations

import itertools

import can
import cantools
import pytest

from sim.can_vehicle import CanVehicle, CanVehicleSettings
from sim.can_vehicle.protocol import DEFAULT_DBC
from sim.vehicle import SimVehicle
from station.config.vehicle import load_vehicle

_channels = itertools.count()


class Probe:
    """The station's end of the wire, by hand."""

    def __init__(self, channel: str) -> None:
        self.db = cantools.database.load_file(str(DEFAULT_DBC))
        self.bus = can.Bus(interface="virtual", channel=channel)
        self._counters: dict[str, int] = {}
        self.sent = 0

    def send(self, name: str, counter: int | None = None, **values: float) -> None:
        m = self.db.get_message_by_name(name)
        data = {s.name: 0 for s in m.signals}
        data.update(values)
        if "Counter" in data:
            data["Counter"] = self._counters.get(name, 0) if counter is None else counter
            self._counters[name] = (data["Counter"] + 1) % 16
        self.send_raw(can.Message(arbitration_id=m.frame_id, is_extended_id=False, data=m.encode(data, strict=False)))

    def send_raw(self, msg: can.Message) -> None:
        self.bus.send(msg)
        self.sent += 1

    def thrusters(self, values) -> None:
        self.send("THR_CMD_1_4", **{f"T{i + 1}": values[i] for i in range(4)})
        self.send("THR_CMD_5_8", **{f"T{i + 1}": values[i] for i in range(4, 8)})

    def frames(self) -> list[tuple[str, dict[str, float]]]:
        out = []
        while (msg := self.bus.recv(0.0)) is not None:
            if msg.is_error_frame or msg.is_extended_id:
                out.append(("<error>" if msg.is_error_frame else "<extended>", {}))
                continue
            m = self.db.get_message_by_frame_id(msg.arbitration_id)
            out.append((m.name, m.decode(bytes(msg.data), decode_choices=False)))
        return out

    def close(self) -> None:
        self.bus.shutdown()


@pytest.fixture(scope="session")
def params():
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.fixture
def channel() -> str:
    return f"can-vehicle-test-{next(_channels)}"


@pytest.fixture
def probe(channel):
    p = Probe(channel)
    yield p
    p.close()


@pytest.fixture
def make_vehicle(params, channel):
    """make_vehicle(**settings) -> a started CanVehicle stepped by the test (lockstep)."""
    made = []

    def make(**settings):
        bus = can.Bus(interface="virtual", channel=channel)
        plant = SimVehicle(params, seed=3, initial_eta=(0, 0, 1.0, 0, 0, 0))
        v = CanVehicle(plant, bus, CanVehicleSettings(**settings))
        v.start()
        made.append((v, bus))
        return v

    yield make
    for v, bus in made:
        v.stop()
        bus.shutdown()


@pytest.fixture
def delivered(probe):
    """delivered(vehicle): block until the vehicle has handled everything the probe sent."""

    def wait(vehicle) -> None:
        assert vehicle.wait_received(probe.sent, timeout_s=2.0)

    return wait
