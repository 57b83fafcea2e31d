"""Fixtures of the MAVLink driver tests: vehicle parameters, the recorded dive, the simulated
vehicle in its own process."""

from __future__ import annotations

import re
import select
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from station.config.vehicle import load_vehicle
from station.paths import shipped
from vehicle.params import VehicleParams

DATA = Path(__file__).resolve().parents[2] / "data" / "ardusub-sitl"  # the recorded dive (README there)


@pytest.fixture(scope="session")
def heavy() -> VehicleParams:
    return load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()


@pytest.fixture(scope="session")
def dive_tlog() -> Path:
    path = DATA / "dive.tlog"
    assert path.is_file(), f"recorded ArduSub dive missing: {path} (it ships in the repository)"
    return path


class VehicleProcess:
    """The simulated ArduSub vehicle in its own process: ``python -m station.cli.sim_vehicle
    mavlink ...`` (the same command as ``rov-station sim-vehicle mavlink``, half a second faster
    to start without the other command modules; tests/sim/ardusub goes through the entry point)."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "station.cli.sim_vehicle", "mavlink", *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        ready, _, _ = select.select([self.proc.stdout], [], [], 30.0)
        line = self.proc.stdout.readline() if ready else ""  # type: ignore[union-attr]
        if not line:
            self.kill()
            raise RuntimeError(f"sim-vehicle did not start: {self.proc.communicate(timeout=5)[1]}")
        found = re.search(r"on (udpin|udpout|tcpin|tcp):([\d.]+):(\d+)", line)
        assert found, line
        self.mode = found.group(1)
        self.port = int(found.group(3))

    @property
    def address(self) -> str:
        """What the driver's connection is to reach this vehicle."""
        return f"{'tcp' if self.mode == 'tcpin' else 'udpout'}:127.0.0.1:{self.port}"

    def stop(self, timeout_s: float = 10.0) -> str:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        return self.proc.communicate(timeout=timeout_s)[0]

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()


@pytest.fixture
def vehicle_process() -> Iterator[Callable[..., VehicleProcess]]:
    """vehicle_process(*args, connect=None) -> a simulated vehicle listening on an ephemeral
    port, or sending to ``connect`` (udpout:HOST:PORT); killed at teardown."""
    started: list[VehicleProcess] = []

    def start(*args: str, connect: str | None = None, listen: str = "udpin:127.0.0.1:0") -> VehicleProcess:
        where = ("--connect", connect) if connect else ("--listen", listen)
        vp = VehicleProcess(*where, *args)
        started.append(vp)
        return vp

    yield start
    for vp in started:
        vp.kill()
        vp.proc.communicate(timeout=10)


class VehicleThread:
    """The simulated vehicle on a real socket (UDP or TCP) or serial port, in a thread of this
    process (starts at once; the subprocess fixture is for the tests that need a separate
    process)."""

    def __init__(self, params: VehicleParams, settings=None, *, signing_key: bytes | None = None,
                 endpoint: str = "udpin:127.0.0.1:0") -> None:
        import threading

        from drivers.mavlink.wire import parse_endpoint
        from sim.ardusub.frame_plant import build_plant
        from sim.ardusub.runner import VehicleSocket
        from sim.ardusub.settings import ArduSubSettings
        from sim.ardusub.vehicle import ArduSubVehicle

        s = settings or ArduSubSettings()
        plant = build_plant(params, s.frame_config, s.resolved_motor_directions(), seed=3)
        self.vehicle = ArduSubVehicle(plant, s, signing_key=signing_key)
        self.socket = VehicleSocket(parse_endpoint(endpoint))
        self.port = self.socket.local_address[1]
        self._stop = threading.Event()
        self.stats = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        from sim.ardusub.runner import run_vehicle

        self.stats = run_vehicle(self.vehicle, self.socket, stop=self._stop)

    @property
    def address(self) -> str:
        """What the driver's connection is to reach this vehicle (when it listens)."""
        mode = self.socket.spec.mode
        return f"{'tcp' if mode == 'tcpin' else 'udpout'}:127.0.0.1:{self.port}"

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.socket.close()


@pytest.fixture
def vehicle_thread(heavy) -> Iterator[Callable[..., VehicleThread]]:
    """vehicle_thread(settings=None, *, signing_key=None, endpoint=...) -> VehicleThread."""
    started: list[VehicleThread] = []

    def start(settings=None, **kwargs: object) -> VehicleThread:
        vt = VehicleThread(heavy, settings, **kwargs)  # type: ignore[arg-type]
        started.append(vt)
        return vt

    yield start
    for vt in started:
        vt.stop()
