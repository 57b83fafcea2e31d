"""Running a simulated CAN vehicle in real time: on a thread beside a test, or as its own
process serving the bus over socketcand (``rov-station sim-vehicle can --serve``)."""

from __future__ import annotations

import itertools
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import can

from sim.can_vehicle.socketcand import SocketcandServer
from sim.can_vehicle.vehicle import CanVehicle, CanVehicleSettings
from sim.vehicle import SimVehicle
from vehicle.params import VehicleParams

MAX_CATCH_UP_S = 0.25  # further behind than this, the runner re-anchors instead of bursting
_channels = itertools.count()


class RealtimeRunner:
    """Steps a CanVehicle every ``period_s`` of wall time on its own thread."""

    def __init__(self, vehicle: CanVehicle, period_s: float = 0.01) -> None:
        self.vehicle = vehicle
        self.period_s = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="can-vehicle", daemon=True)
        self.steps = 0
        self.reanchors = 0

    def start(self) -> RealtimeRunner:
        self.vehicle.start()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
        self.vehicle.stop()

    def __enter__(self) -> RealtimeRunner:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _run(self) -> None:
        t0 = time.monotonic()
        k = 0
        while not self._stop.wait(max(0.0, t0 + k * self.period_s - time.monotonic())):
            self.vehicle.step(self.period_s)
            self.steps += 1
            k += 1
            behind = time.monotonic() - (t0 + k * self.period_s)
            if behind > MAX_CATCH_UP_S:
                t0, k = time.monotonic(), 0
                self.reanchors += 1


def virtual_channel(prefix: str = "rov-sim") -> str:
    """A python-can virtual channel name unique in this process."""
    return f"{prefix}-{next(_channels)}"


@dataclass
class ServedVehicle:
    """A simulated CAN vehicle stepping in real time, its bus served over socketcand."""

    vehicle: CanVehicle
    runner: RealtimeRunner
    server: SocketcandServer
    bus: can.BusABC

    @property
    def address(self) -> tuple[str, int]:
        return self.server.address

    def stop(self) -> None:
        self.server.stop()
        self.runner.stop()
        self.bus.shutdown()


def serve(
    params: VehicleParams,
    *,
    host: str = "127.0.0.1",
    port: int = 0,
    channel: str = "rov0",
    seed: int = 0,
    settings: CanVehicleSettings = CanVehicleSettings(),
    interface: str = "virtual",
    bus_channel: str | None = None,
    period_s: float = 0.01,
    initial_eta: tuple[float, ...] | None = None,
    on_event: Callable[[str], None] | None = None,
) -> ServedVehicle:
    """Start a vehicle on a bus (by default a private virtual channel; ``interface =
    "socketcan"`` with ``bus_channel = "vcan0"`` for a kernel bus) and a socketcand server
    for ``channel`` on ``host:port``. Returns once both run; ``stop()`` ends them."""
    wire = bus_channel or virtual_channel()

    def new_bus() -> can.BusABC:
        return can.Bus(interface=interface, channel=wire)

    bus = new_bus()
    try:
        plant = SimVehicle(params, seed=seed, initial_eta=initial_eta)
        vehicle = CanVehicle(plant, bus, settings)
        vehicle.on_event = on_event
        server = SocketcandServer(new_bus, host=host, port=port, channel=channel)
    except BaseException:  # a busy port, a bad DBC: nothing may be left open
        bus.shutdown()
        raise
    runner = RealtimeRunner(vehicle, period_s).start()
    server.start()
    return ServedVehicle(vehicle, runner, server, bus)
