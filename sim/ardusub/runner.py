"""Put an :class:`~sim.ardusub.vehicle.ArduSubVehicle` on a link at wall-clock pace.

The bytes go through the driver's own transports (:mod:`drivers.mavlink.transport`: UDP,
TCP client or server, serial) and stream framing. Endpoints, as in pymavlink and BlueOS:

- ``udpout:HOST:PORT`` (BlueOS "GCS Client Link"): the vehicle sends to HOST:PORT and accepts
  datagrams only from that address.
- ``udpin:HOST:PORT`` (BlueOS "GCS Server Link"): the vehicle listens on HOST:PORT (port 0 for
  an ephemeral port) and sends to the ground station's address, which it learns only from
  datagrams holding a valid MAVLink frame (checksum, and signature when signing) from the
  ground station's system id. Unlike pymavlink's ``udpin`` (which answers the last sender of
  anything), a stray or malicious datagram cannot redirect the telemetry. Without signing a
  well-formed frame claiming system id 255 still can: sign the link where that matters.
- ``tcpin:HOST:PORT`` (ArduSub SITL's 5760): the vehicle listens for TCP connections; the
  ground station's connection is learned the same way as with ``udpin``.
- ``tcp:HOST:PORT``: the vehicle connects to a listening ground station (and reconnects).
- ``serial:DEVICE[:BAUD]``: a serial port or one end of a pseudo-terminal pair (tests).

Time: ``speed`` is sim seconds per wall second (1 = real time). Each autopilot loop runs when
its wall-clock moment comes. With ``realtime`` a late vehicle runs its missed loops back to back
until sim time is back on the wall clock (timeouts such as the GCS failsafe stay exact in wall
time). Without it (the default) a backlog of more than ``MAX_BACKLOG_S`` of wall time is dropped
instead: sim time slips behind the wall clock (counted as ``slips``) rather than bursting.
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass

from drivers.mavlink.transport import Address, make_transport
from drivers.mavlink.wire import EndpointSpec, StreamFramer
from sim.ardusub.vehicle import ArduSubVehicle

MAX_BACKLOG_S = 0.25


class VehicleSocket:
    """The vehicle's end of the link with the ground-station address rules above; raises
    OSError when it cannot bind or open."""

    def __init__(self, spec: EndpointSpec) -> None:
        self.spec = spec
        self.counters: Counter[str] = Counter()
        self.transport = make_transport(spec, self._count)
        self._local = self.transport.open()
        self.peer: Address | None = None if spec.listens else (self.transport.fixed_peer or (spec.host, spec.port))
        self._framers: dict[Address | None, StreamFramer] = {}

    def _count(self, name: str) -> None:
        self.counters[name] += 1

    @property
    def local_address(self) -> tuple[str, int]:
        return self._local

    def pump(self, vehicle: ArduSubVehicle, timeout_s: float = 0.0) -> int:
        """Hand everything that arrived (waiting up to ``timeout_s``) to the vehicle; returns
        how many reads there were."""
        n = 0
        for data, source in self.transport.poll(timeout_s):
            n += 1
            self.counters["rx_datagrams"] += 1
            if self.spec.stream:
                if not data:  # a connection closed: its partial frame is lost
                    framer = self._framers.pop(source, None)
                    if framer is not None and framer.reset():
                        self.counters["rx_truncated"] += 1
                    if self.spec.listens and source == self.peer:
                        self.peer = None
                    continue
                framer = self._framers.setdefault(source, StreamFramer())
                data = framer.feed(data)
                for reason, count in framer.take_errors().items():
                    self.counters[f"rx_{reason}"] += count
                if not data:
                    continue
            if self.spec.mode == "udpout" and source != self.peer:
                self.counters["rx_foreign_datagrams"] += 1
                continue
            if vehicle.receive(data) and self.spec.listens and source != self.peer:
                if self.peer is not None:
                    self.counters["gcs_address_changes"] += 1
                self.peer = source
        return n

    def send(self, frames: list[bytes]) -> None:
        peer = self.peer
        if peer is None:
            self.counters["tx_no_peer"] += len(frames)
            return
        for frame in frames:
            self.transport.send(frame, peer)

    def close(self) -> None:
        self.transport.close()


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
    while not stop.is_set():
        if duration_s is not None and vehicle.time_s - start_sim >= duration_s:
            break
        now = monotonic()
        if now < next_wall:
            if vsock.pump(vehicle, min(next_wall - now, 0.05)):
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
