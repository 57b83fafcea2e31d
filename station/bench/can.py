"""Benchmarks of the SocketCAN driver: frames per second it sustains and its share of the tick.

- receive path (classify, range and counter checks, latest-value store) per frame, against a
  bare cantools decode of the same frames (the floor any DBC driver pays)
- end to end through python-can's Notifier on the virtual bus, against a Notifier feeding a
  listener that does nothing (python-can's own cost)
- end to end over socketcand (TCP on loopback, the sim vehicle's server) against python-can's
  socketcand client feeding a listener that does nothing
- the driver's part of a real-time 50 Hz tick (read + health + write) with a simulated CAN
  vehicle talking at its sensors' rates, p50/p99 and its share of the tick's compute, beside
  the sim driver's part of the same tick measured in the same run
Runnable as ``python -m station.bench.can``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import can
import numpy as np

from drivers.messages import ThrusterCommands
from drivers.socketcan import SocketCanDriver
from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.socketcand_link import quiet_partial_reads
from sim.can_vehicle import SocketcandServer, virtual_channel
from sim.can_vehicle.protocol import SensorFrames
from sim.sensors import AttitudeSample, DepthSample, DvlSample
from station.bench import BenchRow, print_table
from station.config.station import load_station
from station.config.vehicle import load_vehicle
from station.runtime import build_station

SECTION = "can"


def _vehicle_frames(n: int) -> list[can.Message]:
    """A realistic mix of what the vehicle sends (attitude 50 Hz, depth 20 Hz, DVL 10 Hz)."""
    enc = SensorFrames(dbcmod.load_dbc(dbcmod.dbc_path("rov")))
    out: list[can.Message] = []
    k = 0
    while len(out) < n:
        t = k * 0.02
        out += enc.frames(AttitudeSample(t, 0.01, -0.02, 0.5 + 1e-3 * k, 0.01))
        if k % 5 in (0, 2):
            out += enc.frames(DepthSample(t, 1.0 + 1e-4 * k))
        if k % 5 == 0:
            out += enc.frames(DvlSample(t, (0.1, 0.0, 0.01), True, 2.0, 0.002))
        k += 1
    return out[:n]


def _rate(fn: Callable[[], None], count: int) -> float:
    t0 = time.perf_counter()
    fn()
    return count / (time.perf_counter() - t0)


def _receive_path(params, n: int) -> list[BenchRow]:
    frames = _vehicle_frames(n)
    db = dbcmod.load_dbc(dbcmod.dbc_path("rov"))
    by_id = {m.frame_id: m for m in db.messages}

    def bare() -> None:
        for f in frames:
            by_id[f.arbitration_id].decode(bytes(f.data), decode_choices=False)

    channel = virtual_channel("bench-rx")
    driver = SocketCanDriver({"interface": "virtual", "channel": channel}, vehicle=params, now=time.monotonic)
    driver.open()
    try:
        listener = driver.store

        def ours() -> None:
            for f in frames:
                listener.on_message_received(f)

        base = _rate(bare, n)
        fps = _rate(ours, n)
    finally:
        driver.close()
    return [
        BenchRow(SECTION, "rx path: bare cantools decode", base, "frames/s", "baseline, same run"),
        BenchRow(SECTION, "rx path: driver (classify+check+store)", fps, "frames/s",
                 f"ratio {base / fps:.2f}x the bare decode's time per frame"),
    ]


def _through_bus(make_client: Callable[[], can.BusABC], sender: can.BusABC, n: int) -> float:
    """Frames per second from ``sender`` through a client bus into a counting listener."""
    frames = _vehicle_frames(n)
    client = make_client()
    count = _Count()
    notifier = can.Notifier(client, [count], timeout=0.1)
    try:
        t0 = time.perf_counter()
        for f in frames:
            sender.send(f)
        count.wait_for(n, timeout_s=30.0)
        return count.n / (time.perf_counter() - t0)
    finally:
        notifier.stop()
        client.shutdown()


class _Count(can.Listener):
    """A listener that only counts (python-can's own cost), with a condition to wait on."""

    def __init__(self) -> None:
        self.n = 0
        self._cond = threading.Condition()

    def on_message_received(self, msg: can.Message) -> None:
        with self._cond:
            self.n += 1
            self._cond.notify_all()

    def wait_for(self, total: int, timeout_s: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self.n >= total, timeout=timeout_s)


def _end_to_end(params, n: int) -> list[BenchRow]:
    rows = []
    # virtual bus: bare Notifier vs the driver
    channel = virtual_channel("bench-e2e")
    sender = can.Bus(interface="virtual", channel=channel)
    base = _through_bus(lambda: can.Bus(interface="virtual", channel=channel), sender, n)
    driver = SocketCanDriver({"interface": "virtual", "channel": channel}, vehicle=params, now=time.monotonic)
    driver.open()
    t0 = time.perf_counter()
    for f in _vehicle_frames(n):
        sender.send(f)
    driver.store.wait_for_frames(n, timeout_s=30.0)
    fps = n / (time.perf_counter() - t0)
    driver.close()
    sender.shutdown()
    rows.append(BenchRow(SECTION, "virtual bus: bare Notifier", base, "frames/s", "baseline, same run"))
    rows.append(BenchRow(SECTION, "virtual bus: driver end to end", fps, "frames/s", f"ratio {fps / base:.2f}x"))

    # socketcand over TCP loopback: python-can's client with a no-op listener vs the driver
    quiet_partial_reads()
    wire = virtual_channel("bench-tcp")
    sender = can.Bus(interface="virtual", channel=wire)
    server = SocketcandServer(lambda: can.Bus(interface="virtual", channel=wire), stream_grace_s=0.0)
    host, port = server.start()
    try:
        base = _through_bus(lambda: can.Bus(interface="socketcand", channel="rov0", host=host, port=port),
                            sender, n)
        driver = SocketCanDriver({"interface": "socketcand", "channel": "rov0", "host": host, "port": port},
                                 vehicle=params, now=time.monotonic)
        driver.open()
        t0 = time.perf_counter()
        for f in _vehicle_frames(n):
            sender.send(f)
        got = driver.store.wait_for_frames(n, timeout_s=30.0)
        fps = n / (time.perf_counter() - t0)
        driver.close()
    finally:
        server.stop()
        sender.shutdown()
    rows.append(BenchRow(SECTION, "socketcand TCP: bare client", base, "frames/s", "baseline, same run"))
    rows.append(BenchRow(SECTION, "socketcand TCP: driver end to end", fps, "frames/s",
                         f"ratio {fps / base:.2f}x" + ("" if got else "; frames lost")))
    return rows


def _timed(obj, name: str, sink: list[float]) -> None:
    original = getattr(obj, name)

    def wrapper(*args, **kwargs):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            sink.append(time.perf_counter() - t0)

    setattr(obj, name, wrapper)


def _driver_part(station, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Per tick: (driver read+health+write seconds, tick compute seconds), armed and holding."""
    spent: list[float] = []
    driver = station.loop.driver
    for name in ("read", "health", "write"):
        _timed(driver, name, spent)
    station.loop.arm()
    station.loop.run(seconds)
    ticks = station.loop.stats.ticks
    per_tick = np.array(spent[: 3 * ticks]).reshape(ticks, 3).sum(axis=1)
    compute = np.array(station.loop.stats.compute_s)
    return per_tick[10:], compute[10:]


def _vehicle_process() -> tuple[subprocess.Popen[str], int]:
    """The simulated CAN vehicle in its own process (as in the pool: another computer), served
    over socketcand on an ephemeral loopback port."""
    cmd = [sys.executable, "-m", "station.cli.sim_vehicle_can", "can", "--vehicle", "bluerov2_heavy",
           "--serve", "127.0.0.1:0", "--start-depth", "1.0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if "socketcand 127.0.0.1:" not in line:
        proc.kill()
        raise RuntimeError(f"sim-vehicle can did not start: {line!r}")
    return proc, int(line.split("socketcand 127.0.0.1:")[1].split()[0])


def _tick_share(seconds: float) -> list[BenchRow]:
    proc, port = _vehicle_process()
    try:
        station = build_station(load_station("can_sim"), lockstep=False, driver_overrides={"port": port})
        try:
            can_part, can_compute = _driver_part(station, seconds)
            counters = station.loop.driver.health(station.loop.clock.now()).counters
        finally:
            station.close()
    finally:
        proc.terminate()
        proc.communicate(timeout=10)
    sim = build_station(load_station("sim"), lockstep=False, driver_overrides={"start_depth_m": 1.0})
    try:
        sim_part, sim_compute = _driver_part(sim, seconds)
    finally:
        sim.close()
    us, sim_us = can_part * 1e6, sim_part * 1e6
    share = 100.0 * float(np.sum(can_part) / np.sum(can_compute))
    sim_share = 100.0 * float(np.sum(sim_part) / np.sum(sim_compute))
    p50, sim50 = float(np.percentile(us, 50)), float(np.percentile(sim_us, 50))
    rx_fps = counters["rx_frames"] / seconds
    tx_fps = counters["tx_frames"] / seconds
    return [
        BenchRow(SECTION, "tick: sim driver read+health+write p50", sim50, "us",
                 f"baseline, same run (real time, physics stepped in read): {sim_share:.0f}% of the tick"),
        BenchRow(SECTION, "tick: CAN driver read+health+write p50", p50, "us",
                 f"ratio {p50 / sim50:.2f}x; 50 Hz over socketcand, vehicle in its own process"),
        BenchRow(SECTION, "tick: CAN driver read+health+write p99", float(np.percentile(us, 99)), "us"),
        BenchRow(SECTION, "tick: CAN driver share of tick compute", share, "%",
                 f"tick compute p50 {np.percentile(can_compute, 50) * 1e6:.0f} us; "
                 f"{rx_fps:.0f} rx + {tx_fps:.0f} tx frames/s"),
    ]


def run(quick: bool = False) -> list[BenchRow]:
    params = load_vehicle("bluerov2_heavy").to_params()
    n = 5_000 if quick else 20_000
    rows = _receive_path(params, n)
    rows += _write_cost(params, n // 10)
    rows += _end_to_end(params, n)
    rows += _tick_share(2.0 if quick else 6.0)
    return rows


def _write_cost(params, n: int) -> list[BenchRow]:
    """One tick's write(): the two thruster frames (clipped, counters) encoded and sent, against
    a bare cantools encode of the same two frames."""
    db = dbcmod.load_dbc(dbcmod.dbc_path("rov"))
    messages = [db.get_message_by_name("THR_CMD_1_4"), db.get_message_by_name("THR_CMD_5_8")]
    payloads = [{sig.name: 0 if sig.name == "Counter" else 0.1 for sig in m.signals} for m in messages]

    def bare() -> None:
        for _ in range(n):
            for m, values in zip(messages, payloads):
                m.encode(values, strict=False)

    channel = virtual_channel("bench-tx")
    driver = SocketCanDriver({"interface": "virtual", "channel": channel}, vehicle=params, now=time.monotonic)
    driver.open()
    try:
        driver.armed = True  # as after an acknowledged arm: real setpoints, not neutral
        cmd = ThrusterCommands(normalised=(0.1,) * 8, pwm_us=(1540,) * 8)

        def ours() -> None:
            for _ in range(n):
                driver.write(cmd)

        base_us = 1e6 / _rate(bare, n)
        ours_us = 1e6 / _rate(ours, n)
    finally:
        driver.close()
    return [
        BenchRow(SECTION, "tx: bare cantools encode of 2 frames", base_us, "us", "baseline, same run"),
        BenchRow(SECTION, "tx: driver write() (2 frames, clip, counters, send)", ours_us, "us",
                 f"ratio {ours_us / base_us:.2f}x"),
    ]


if __name__ == "__main__":
    print_table(run(quick=False), title="can")
