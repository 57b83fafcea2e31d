"""Benchmarks of the MAVLink link (docs/design.md section 7): figures, never assertions.

- Round trip station -> simulated vehicle -> station over loopback: COMMAND_LONG answered by
  COMMAND_ACK through the whole driver path (encode, send, the vehicle's socket and command
  handling, the driver's receive thread, store and condition wake-up), p50 / p99, against a
  bare UDP echo (one process echoing datagrams) measured in the same run: the ratio is the
  cost of MAVLink, pymavlink and both ends' Python above the socket.
- TIMESYNC round trip as the driver itself measures it (Health.latency_s).
- Arming to thrust: the vehicle's COMMAND_ACK for arming to the first non-neutral RC override
  the driver sends, arming on a worker thread while the caller writes every 20 ms (as the
  station loop does); the bound is 0.2 s (issue 9), the heartbeat's 1 Hz the old wait.
- The driver's share of a tick: read() + health() + write() with telemetry flowing, in us, for
  both outputs (MANUAL_CONTROL and RC override passthrough), against the 20 ms of a 50 Hz tick.
  Each sample follows a 20 ms sleep, as in the station loop, so it includes the cost of a cold
  cache and of sharing the interpreter with the driver's receive thread.

Both the echo and the vehicle run in their own processes, as in the pool. Runnable as
``python -m station.bench.mavlink``.
"""

from __future__ import annotations

import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from station.bench import BenchRow, print_table

SECTION = "mavlink"
TICK_50HZ_US = 20_000.0
ECHO_SERVER = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
while True:
    data, addr = s.recvfrom(65535)
    s.sendto(data, addr)
"""


@contextmanager
def _process(args: list[str], pattern: str) -> Iterator[int]:
    """Start a helper process and yield the port it prints (first match of ``pattern``)."""
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        stdout = proc.stdout
        assert stdout is not None  # stdout=PIPE
        ready, _, _ = select.select([stdout], [], [], 30.0)
        line = stdout.readline() if ready else ""
        found = re.search(pattern, line)
        if found is None:
            raise RuntimeError(f"helper process did not start: {args[:4]} printed {line!r}")
        yield int(found.group(1))
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def udp_echo_round_trips(port: int, n: int, size: int = 60) -> np.ndarray:
    """Round trips (s) of ``n`` datagrams of ``size`` bytes to an echo server."""
    payload = bytes(size)
    out = np.empty(n)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(2.0)
        for i in range(n):
            t0 = time.perf_counter()
            sock.sendto(payload, ("127.0.0.1", port))
            sock.recvfrom(65535)
            out[i] = time.perf_counter() - t0
    return out


def _percentiles_us(samples_s: np.ndarray) -> tuple[float, float]:
    return float(np.percentile(samples_s, 50) * 1e6), float(np.percentile(samples_s, 99) * 1e6)


def command_round_trips(driver, n: int) -> np.ndarray:
    """COMMAND_LONG -> COMMAND_ACK round trips (s) through the driver (an idempotent request:
    ATTITUDE at the rate it already has)."""
    from drivers.mavlink.wire import mavlink

    rate = driver.settings.message_rates_hz.get("ATTITUDE", 20.0)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        driver.commands.command_long(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, 1e6 / rate)
        out[i] = time.perf_counter() - t0
    return out


def arm_to_thrust(driver, period_s: float = 0.02, timeout_s: float = 10.0) -> tuple[float, float]:
    """(receipt of the arming COMMAND_ACK, first non-neutral RC_CHANNELS_OVERRIDE sent), both on
    the driver's clock: ``arm()`` runs on a worker thread while this thread writes a small
    thrust every ``period_s``. NaN for what did not happen within ``timeout_s``."""
    from drivers.mavlink.commands import ARM_DISARM
    from drivers.messages import ThrusterCommands

    now = driver._now  # noqa: SLF001  (the station clock the driver was built with)
    link = driver.link
    original = link.send
    first: list[float] = []

    def recording(message) -> bool:  # type: ignore[no-untyped-def]
        ok = original(message)
        if not first and message.get_type() == "RC_CHANNELS_OVERRIDE":
            if any(getattr(message, f"chan{c}_raw") not in (1500, 65535) for c in range(1, 19)):
                first.append(now())
        return ok

    n_thr = driver.n_thrusters
    commands = ThrusterCommands((0.1,) * n_thr, (1540,) * n_thr)
    link.send = recording
    try:
        worker = threading.Thread(target=driver.arm, name="bench-arm", daemon=True)
        worker.start()
        deadline = time.monotonic() + timeout_s
        while not first and time.monotonic() < deadline:
            driver.write(commands)
            time.sleep(period_s)
        worker.join(timeout=timeout_s)
    finally:
        link.send = original
    ack = link.store.last_ack(ARM_DISARM)
    return (ack.time_s if ack is not None else float("nan")), (first[0] if first else float("nan"))


def tick_costs(driver, n: int) -> np.ndarray:
    """read() + health() + write() per tick (s), as the station loop calls them, at 50 Hz."""
    from drivers.messages import ThrusterCommands

    n_thr = driver.n_thrusters
    commands = ThrusterCommands((0.1,) * n_thr, (1540,) * n_thr, wrench=(5.0, 0.0, 3.0, 0.0, 0.0, 0.5))
    now = driver._now  # noqa: SLF001  (the station clock the driver was built with)
    out = np.empty(n)
    for i in range(n):
        t = now()
        t0 = time.perf_counter()
        driver.read(t)
        driver.health(t)
        driver.write(commands)
        out[i] = time.perf_counter() - t0
        time.sleep(0.02)
    return out


def run(quick: bool = False) -> list[BenchRow]:
    from drivers.mavlink import MavlinkDriver
    from station.config.vehicle import load_vehicle
    from station.paths import shipped

    n_rtt = 300 if quick else 3000
    n_tick = 100 if quick else 500
    rows: list[BenchRow] = []
    with _process([sys.executable, "-c", ECHO_SERVER], r"(\d+)") as echo_port:
        udp_echo_round_trips(echo_port, 50)  # warm-up
        echo = udp_echo_round_trips(echo_port, n_rtt)
    echo50, echo99 = _percentiles_us(echo)
    rows.append(BenchRow(SECTION, "UDP echo round trip p50 (baseline)", echo50, "us", "bare socket, other process"))
    rows.append(BenchRow(SECTION, "UDP echo round trip p99 (baseline)", echo99, "us"))

    params = load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()
    vehicle = [sys.executable, "-m", "station.cli.sim_vehicle", "mavlink", "--vehicle", "bluerov2_heavy",
               "--listen", "udpin:127.0.0.1:0", "--passthrough", "--fs-pilot-input", "0"]
    with _process(vehicle, r"on udpin:127\.0\.0\.1:(\d+)") as port:
        t0 = time.monotonic()
        now = lambda: time.monotonic() - t0  # noqa: E731
        for output in ("manual_control", "passthrough"):
            settings = {"connection": f"udpout:127.0.0.1:{port}", "output": output,
                        "thruster_channels": list(range(1, params.n_thrusters + 1))}
            with MavlinkDriver(settings, vehicle=params, now=now) as driver:
                if output == "manual_control":
                    command_round_trips(driver, 30)  # warm-up
                    rtt = command_round_trips(driver, n_rtt)
                    p50, p99 = _percentiles_us(rtt)
                    rows.append(BenchRow(SECTION, "COMMAND_LONG/ACK round trip p50", p50, "us",
                                         f"{p50 / echo50:.1f}x the UDP echo"))
                    rows.append(BenchRow(SECTION, "COMMAND_LONG/ACK round trip p99", p99, "us",
                                         f"{p99 / echo99:.1f}x the UDP echo"))
                costs = tick_costs(driver, n_tick)
                c50, c99 = _percentiles_us(costs)
                rows.append(BenchRow(SECTION, f"read+health+write p50 ({output})", c50, "us",
                                     f"{100 * c50 / TICK_50HZ_US:.2f} % of a 50 Hz tick"))
                rows.append(BenchRow(SECTION, f"read+health+write p99 ({output})", c99, "us",
                                     f"{100 * c99 / TICK_50HZ_US:.2f} % of a 50 Hz tick"))
                if output == "passthrough":
                    delays = []
                    for _ in range(3 if quick else 10):
                        ack_s, thrust_s = arm_to_thrust(driver)
                        delays.append(thrust_s - ack_s)
                        driver.disarm()
                    d = np.asarray(delays)
                    rows.append(BenchRow(SECTION, "arming ACK to first thrust, median", float(np.median(d)) * 1e3, "ms",
                                         f"max {np.max(d) * 1e3:.1f} ms over {len(d)} arms; bound 200 ms, heartbeat 1000 ms"))
                latency = driver.health(now()).latency_s
                if output == "manual_control":
                    rows.append(BenchRow(SECTION, "TIMESYNC round trip (Health.latency_s)", latency * 1e6, "us",
                                         f"{latency * 1e6 / echo50:.1f}x the UDP echo p50; median of the last 16"))
    return rows


if __name__ == "__main__":
    print_table(run(quick="--quick" in sys.argv), title="mavlink")
