"""A scripted ground station driving an in-process ArduSubVehicle in virtual time."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from drivers.mavlink.wire import WireCodec, mavlink
from sim.ardusub.frame_plant import build_plant
from sim.ardusub.settings import ArduSubSettings
from sim.ardusub.vehicle import ArduSubVehicle
from station.config.vehicle import load_vehicle
from station.paths import shipped
from vehicle.params import VehicleParams


@dataclass
class ScriptedGcs:
    """Sends frames to the vehicle and keeps what it answers, stamped in vehicle time."""

    vehicle: ArduSubVehicle
    codec: WireCodec = field(default_factory=lambda: WireCodec(255, 190))
    received: list[tuple[float, mavlink.MAVLink_message]] = field(default_factory=list)
    heartbeat_period_s: float | None = 1.0
    _next_heartbeat_s: float = 0.0

    @property
    def mav(self) -> mavlink.MAVLink:
        return self.codec.mav

    def send(self, msg: mavlink.MAVLink_message) -> bool:
        accepted = self.vehicle.receive(self.codec.encode(msg))
        self._collect()
        return accepted

    def command(self, command: int, *params: float) -> None:
        padded = (list(params) + [0.0] * 7)[:7]
        self.send(self.mav.command_long_encode(1, 1, command, 0, *padded))

    def run(self, seconds: float, each: Callable[[], None] | None = None, every_s: float = 0.05) -> None:
        """Step the vehicle ``seconds`` of its time; ``each`` is called every ``every_s``;
        GCS heartbeats go out every ``heartbeat_period_s`` unless that is None."""
        v = self.vehicle
        end = v.time_s + seconds - 1e-9
        next_each = v.time_s
        while v.time_s < end:
            if self.heartbeat_period_s is not None and v.time_s >= self._next_heartbeat_s:
                self._next_heartbeat_s = v.time_s + self.heartbeat_period_s
                self.send(self.mav.heartbeat_encode(6, 8, 0, 0, 4, 3))
            if each is not None and v.time_s >= next_each - 1e-9:
                next_each += every_s
                each()
            v.step()
            self._collect()

    def _collect(self) -> None:
        t = self.vehicle.time_s
        for frame in self.vehicle.take_outgoing():
            for msg in self.codec.decode(frame).messages:
                self.received.append((t, msg))

    def of_type(self, name: str) -> list[tuple[float, mavlink.MAVLink_message]]:
        return [(t, m) for t, m in self.received if m.get_type() == name]

    def acks(self, command: int) -> list[int]:
        return [m.result for _, m in self.of_type("COMMAND_ACK") if m.command == command]

    def last_heartbeat(self) -> mavlink.MAVLink_message:
        return self.of_type("HEARTBEAT")[-1][1]


@pytest.fixture(scope="session")
def heavy() -> VehicleParams:
    return load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()


@pytest.fixture(scope="session")
def heavy_wu() -> VehicleParams:
    return load_vehicle(shipped("vehicles", "bluerov2_heavy_wu2018")).to_params()


@pytest.fixture(scope="session")
def standard() -> VehicleParams:
    return load_vehicle(shipped("vehicles", "bluerov2")).to_params()


def _make_gcs(
    params: VehicleParams,
    settings: ArduSubSettings | None = None,
    *,
    depth_m: float = 0.0,
    seed: int = 1,
    signing_key: bytes | None = None,
    **gcs: object,
) -> ScriptedGcs:
    s = settings or ArduSubSettings()
    plant = build_plant(params, s.frame_config, s.resolved_motor_directions(), seed=seed,
                        initial_eta=(0.0, 0.0, depth_m, 0.0, 0.0, 0.0))
    return ScriptedGcs(ArduSubVehicle(plant, s, signing_key=signing_key), **gcs)  # type: ignore[arg-type]


@pytest.fixture(scope="session")
def make_gcs() -> Callable[..., ScriptedGcs]:
    """make_gcs(params, settings=None, *, depth_m=0, seed=1, signing_key=None, **gcs) -> ScriptedGcs"""
    return _make_gcs


class VehicleProcess:
    """``rov-station sim-vehicle mavlink ...`` in its own process, through the main entry point."""

    def __init__(self, *args: str) -> None:
        import re
        import select
        import subprocess
        import sys

        self.proc = subprocess.Popen(
            [sys.executable, "-c", "from station.cli.app import main; main()", "sim-vehicle", "mavlink", *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        ready, _, _ = select.select([self.proc.stdout], [], [], 30.0)
        line = self.proc.stdout.readline() if ready else ""  # type: ignore[union-attr]
        if not line:
            self.stop()
            raise RuntimeError(f"sim-vehicle did not start: {self.proc.stderr.read() if self.proc.stderr else ''}")
        self.banner = line
        found = re.search(r"on (udpin|udpout):([\d.]+):(\d+)", line)
        assert found, line
        self.port = int(found.group(3))

    def stop(self, timeout_s: float = 10.0) -> tuple[str, str]:
        import signal

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=timeout_s)
        return out, err


@pytest.fixture
def vehicle_process():
    """vehicle_process(*args) -> VehicleProcess, stopped at teardown."""
    started: list[VehicleProcess] = []

    def start(*args: str) -> VehicleProcess:
        vp = VehicleProcess(*args)
        started.append(vp)
        return vp

    yield start
    for vp in started:
        if vp.proc.poll() is None:
            vp.proc.kill()
        vp.proc.communicate(timeout=10)
