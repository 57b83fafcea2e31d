"""Put an :class:`~sim.ardusub.vehicle.ArduSubVehicle` on a UDP socket at wall-clock pace.

Endpoints, as in pymavlink and BlueOS:

- ``udpout:HOST:PORT`` (BlueOS "GCS Client Link"): the vehicle sends to HOST:PORT and accepts
  datagrams only from that address.
- ``udpin:HOST:PORT`` (BlueOS "GCS Server Link"): the vehicle listens on HOST:PORT (port 0 for
  an ephemeral port) and sends to the ground station's address, which it learns only from
  datagrams holding a valid MAVLink frame (checksum, and signature when signing) from the
  ground station's system id. Unlike pymavlink's ``udpin`` (which answers the last sender of
  anything), a stray or malicious datagram cannot redirect the telemetry. Without signing a
  well-formed frame claiming system id 255 still can: sign the link where that matters.

Time: ``speed`` is sim seconds per wall second (1 = real time). Each autopilot loop runs when
its wall-clock moment comes. With ``realtime`` a late vehicle runs its missed loops back to back
until sim time is back on the wall clock (timeouts such as the GCS failsafe stay exact in wall
time). Without it (the default) a backlog of more than ``MAX_BACKLOG_S`` of wall time is dropped
instead: sim time slips behind the wall clock (counted as ``slips``) rather than bursting.
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

from drivers.mavlink.wire import EndpointSpec
from sim.ardusub.vehicle import ArduSubVehicle

MAX_BACKLOG_S = 0.25
MAX_DATAGRAM = 65535


class VehicleSocket:
    """The vehicle's UDP socket with the ground-station address rules above."""

    def __init__(self, spec: EndpointSpec) -> None:
        self.spec = spec
        self.counters: Counter[str] = Counter()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        if spec.mode == "udpin":
            self.sock.bind((spec.host, spec.port))
            self.peer: tuple[str, int] | None = None
        else:
            self.sock.bind(("127.0.0.1" if spec.host in ("127.0.0.1", "localhost") else "0.0.0.0", 0))
            self.peer = (socket.gethostbyname(spec.host), spec.port)
        self.sock.setblocking(False)

    @property
    def local_address(self) -> tuple[str, int]:
        host, port = self.sock.getsockname()[:2]
        return host, port

    def pump(self, vehicle: ArduSubVehicle) -> int:
        """Hand every waiting datagram to the vehicle; returns how many were read."""
        n = 0
        while True:
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return n
            except OSError:  # e.g. ICMP port unreachable reported on a later recv
                self.counters["rx_socket_errors"] += 1
                continue
            n += 1
            self.counters["rx_datagrams"] += 1
            if self.spec.mode == "udpout" and addr[:2] != self.peer:
                self.counters["rx_foreign_datagrams"] += 1
                continue
            if vehicle.receive(data) and self.spec.mode == "udpin" and addr[:2] != self.peer:
                if self.peer is not None:
                    self.counters["gcs_address_changes"] += 1
                self.peer = (addr[0], addr[1])

    def send(self, frames: list[bytes]) -> None:
        if self.peer is None:
            self.counters["tx_no_peer"] += len(frames)
            return
        for frame in frames:
            try:
                self.sock.sendto(frame, self.peer)
            except OSError:
                self.counters["tx_socket_errors"] += 1

    def close(self) -> None:
        self.sock.close()


@dataclass(frozen=True, slots=True)
class RunStats:
    loops: int
    sim_time_s: float
    wall_time_s: float
    slips: int
    counters: dict[str, int]


def run_vehicle(
    vehicle: ArduSubVehicle,
    vsock: VehicleSocket,
    *,
    speed: float = 1.0,
    realtime: bool = False,
    stop: threading.Event | None = None,
    duration_s: float | None = None,
    monotonic: Callable[[], float] = time.monotonic,
) -> RunStats:
    """Run until ``stop`` is set or ``duration_s`` of sim time has passed."""
    if not speed > 0:
        raise ValueError(f"speed = {speed}: expected > 0 (sim seconds per wall second)")
    stop = stop or threading.Event()
    period = vehicle.dt_s / speed
    start_wall = monotonic()
    start_sim = vehicle.time_s
    next_wall = start_wall
    loops = slips = 0
    fd = vsock.sock.fileno()
    while not stop.is_set():
        if duration_s is not None and vehicle.time_s - start_sim >= duration_s:
            break
        now = monotonic()
        if now < next_wall:
            ready, _, _ = select.select([fd], [], [], min(next_wall - now, 0.05))
            if ready:
                vsock.pump(vehicle)
                vsock.send(vehicle.take_outgoing())  # answers (ACK, TIMESYNC) go out at once
            continue
        vsock.pump(vehicle)
        if not realtime and now - next_wall > MAX_BACKLOG_S:
            slips += 1
            next_wall = now
        vehicle.step()
        vsock.send(vehicle.take_outgoing())
        loops += 1
        next_wall += period
    vsock.send(vehicle.take_outgoing())
    counters = dict(vehicle.counters) | dict(vsock.counters)
    return RunStats(loops, vehicle.time_s - start_sim, monotonic() - start_wall, slips, counters)
