"""Logger benchmark: what the run log sustains and what a tick pays to use it.

For each backend (foxglove-sdk and the pure-Python mcap writer), in the same run:

- burst throughput: N messages pushed through ``RunLog.log`` as fast as possible into a
  queue that holds them all, timed from the first call until ``close()`` has written the
  file (encoding, writing, compression and summary included);
- paced load: 1 kHz ticks of 50 messages (50,000 msg/s, the target of docs/design.md section 7) into the default
  16384-item queue, with the tick sleeping between bursts like the real loop; reports drops,
  the deepest queue seen, and the caller-side cost of each ``log()`` call (p50/p99);
- baseline: the same message encoded and written synchronously in the caller (what a tick
  would pay without the writer thread), so the caller-side ratio is measured, not assumed;
- the GIL: how long the writer's longest ``write`` holds it throughout (the one that closes a
  chunk compresses it with the GIL held), against a thread that counts while it may run: what
  a tick that wakes meanwhile waits (docs/bench.md, "Log writer and lateness").

Run ``python -m station.bench.logging`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console

from station.bench import BenchRow, print_table
from station.logging.backends import BACKENDS, open_backend
from station.logging.encoding import encode_json
from station.logging.schemas import TOPICS
from station.logging.writer import RunLog

SECTION = "logging"
TARGET_MSG_S = 50_000
TICK_HZ = 1000
MESSAGES_PER_TICK = TARGET_MSG_S // TICK_HZ


def typical_message(i: int) -> dict[str, Any]:
    """A /vehicle/state message (13 fields, about 250 bytes of JSON) that changes per call."""
    x = i * 1e-3
    return {
        "north_m": 12.3456789 + x,
        "east_m": -3.14159265 + x,
        "depth_m": 4.98765432,
        "heading_rad": 1.57079633,
        "heading_deg": 90.0000001,
        "u_m_s": 0.251234567,
        "v_m_s": -0.0123456789,
        "w_m_s": 0.00123456789,
        "r_rad_s": math.nan,
        "depth_stale": False,
        "heading_stale": False,
        "dvl_stale": True,
        "heave_source": "depth",
    }


def _percentile(sorted_values: Sequence[float], q: float) -> float:
    if not sorted_values:
        return math.nan
    return sorted_values[min(len(sorted_values) - 1, int(q * len(sorted_values)))]


def _timer_overhead_ns(n: int) -> float:
    clock = time.perf_counter_ns
    samples = []
    for _ in range(n):
        t0 = clock()
        samples.append(clock() - t0)
    return statistics.median(samples)


def burst(backend: str, folder: Path, n: int) -> dict[str, float]:
    """Push ``n`` messages as fast as possible; time until the file is closed."""
    messages = [typical_message(i) for i in range(n)]
    log = RunLog(folder / f"burst-{backend}.mcap", backend=backend, queue_size=n + 16)
    log.start()
    handle = log.add_channel("/vehicle/state", TOPICS["/vehicle/state"])
    t0 = time.perf_counter()
    for i, msg in enumerate(messages):
        log.log(handle, i * 1000, msg)
    t_queued = time.perf_counter()
    log.close()
    t1 = time.perf_counter()
    return {
        "msg_s": log.written / (t1 - t0),
        "caller_us": (t_queued - t0) / n * 1e6,
        "written": log.written,
        "errors": log.errors,
        "bytes_per_msg": (folder / f"burst-{backend}.mcap").stat().st_size / max(log.written, 1),
    }


def paced(backend: str, folder: Path, seconds: float) -> dict[str, float]:
    """1 kHz ticks of MESSAGES_PER_TICK messages; each log() call timed on the caller side."""
    ticks = int(seconds * TICK_HZ)
    log = RunLog(folder / f"paced-{backend}.mcap", backend=backend)
    log.start()
    handle = log.add_channel("/vehicle/state", TOPICS["/vehicle/state"])
    clock = time.perf_counter_ns
    costs: list[int] = []
    max_queued = 0
    period_ns = 1_000_000_000 // TICK_HZ
    start = clock()
    i = 0
    for tick in range(ticks):
        for _ in range(MESSAGES_PER_TICK):
            msg = typical_message(i)
            t0 = clock()
            log.log(handle, i * 1000, msg)
            costs.append(clock() - t0)
            i += 1
        max_queued = max(max_queued, log.queued)
        wait_ns = start + (tick + 1) * period_ns - clock()
        if wait_ns > 0:
            time.sleep(wait_ns / 1e9)
    elapsed_s = (clock() - start) / 1e9
    log.close()
    costs.sort()
    return {
        "offered_msg_s": i / elapsed_s,
        "dropped": log.dropped,
        "max_queued": max_queued,
        "p50_us": _percentile(costs, 0.5) / 1e3,
        "p99_us": _percentile(costs, 0.99) / 1e3,
        "written": log.written,
    }


def synchronous(backend: str, folder: Path, n: int) -> float:
    """Encode and write in the caller, no thread: microseconds per message."""
    b = open_backend(
        backend, folder / f"sync-{backend}.mcap", chunk_size=1 << 20, compression="zstd", overwrite=True
    )
    channel = b.add_channel("/vehicle/state", TOPICS["/vehicle/state"])
    messages = [typical_message(i) for i in range(n)]
    t0 = time.perf_counter()
    for i, msg in enumerate(messages):
        b.write(channel, i * 1000, encode_json(msg))
    t1 = time.perf_counter()
    b.close()
    return (t1 - t0) / n * 1e6


def run(quick: bool) -> list[BenchRow]:
    n = 20_000 if quick else 200_000
    seconds = 0.5 if quick else 3.0
    rows: list[BenchRow] = []
    size = len(encode_json(typical_message(0)))
    rows.append(BenchRow(SECTION, "message size", size, "bytes", "/vehicle/state, JSON"))
    overhead_ns = _timer_overhead_ns(10_000)
    rows.append(
        BenchRow(
            SECTION, "perf_counter_ns overhead", overhead_ns / 1e3, "us", "included in the log() figures"
        )
    )
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-logging-") as tmp:
        folder = Path(tmp)
        for backend in BACKENDS:
            b = burst(backend, folder, n)
            p = paced(backend, folder, seconds)
            sync_us = synchronous(backend, folder, n // 4)
            results[backend] = {"burst": b["msg_s"]}
            rows += [
                BenchRow(
                    SECTION,
                    f"{backend}: sustained burst",
                    b["msg_s"],
                    "msg/s",
                    f"target >= {TARGET_MSG_S:,}; {n:,} msgs, enqueue to file closed",
                ),
                BenchRow(
                    SECTION, f"{backend}: file size", b["bytes_per_msg"], "bytes/msg", "zstd, 1 MiB chunks"
                ),
                BenchRow(
                    SECTION,
                    f"{backend}: paced offered",
                    p["offered_msg_s"],
                    "msg/s",
                    f"{TICK_HZ} Hz x {MESSAGES_PER_TICK} msgs, {seconds:g} s",
                ),
                BenchRow(SECTION, f"{backend}: paced dropped", p["dropped"], "msgs", "target 0"),
                BenchRow(
                    SECTION, f"{backend}: paced max queue depth", p["max_queued"], "items", "bound 16384"
                ),
                BenchRow(SECTION, f"{backend}: log() caller p50", p["p50_us"], "us", "what the tick pays"),
                BenchRow(SECTION, f"{backend}: log() caller p99", p["p99_us"], "us", "writer thread running"),
                BenchRow(
                    SECTION,
                    f"{backend}: synchronous encode+write",
                    sync_us,
                    "us/msg",
                    f"baseline; ratio to log() p50 = {sync_us / max(p['p50_us'], 1e-9):.0f}x",
                ),
            ]
            if b["errors"]:
                rows.append(BenchRow(SECTION, f"{backend}: errors", b["errors"], "msgs", "expected 0"))
        g = gil_hold("sdk", folder, n)
        rows.append(BenchRow(SECTION, "sdk: longest write holding the GIL", g["max_us"], "us",
                             f"{g['count']:.0f} writes of {n:,} held it over 200 us (closing a 1 MiB zstd chunk); "
                             "a thread-written log makes a tick that wakes meanwhile wait that long"))
    ratio = results["sdk"]["burst"] / results["mcap"]["burst"]
    rows.append(BenchRow(SECTION, "sdk / mcap sustained", ratio, "x", "backend choice: > 1 favours sdk"))
    return rows


def gil_hold(backend: str, folder: Path, n: int) -> dict[str, float]:
    """Write ``n`` encoded messages through the backend beside a counting thread; of the
    writes that took over 200 us, the longest during which the counter did not move (the GIL
    held throughout), and how many there were. The counting thread runs only for this."""
    import threading

    data = [encode_json(typical_message(i)) for i in range(1000)]
    writer = open_backend(backend, folder / f"gil-{backend}.mcap", chunk_size=1024 * 1024, compression="zstd",
                          overwrite=True)
    channel = writer.add_channel("/vehicle/state", TOPICS["/vehicle/state"])
    count = [0]
    stop = threading.Event()

    def counter() -> None:
        while not stop.is_set():
            count[0] += 1
            time.sleep(0)  # hand the GIL back at once: the writer never waits for a switch interval

    thread = threading.Thread(target=counter, name="gil-counter", daemon=True)
    thread.start()
    held: list[float] = []
    try:
        for i in range(n):
            c0, t0 = count[0], time.perf_counter()
            writer.write(channel, i, data[i % 1000])
            dt = time.perf_counter() - t0
            if dt > 200e-6 and count[0] == c0:
                held.append(dt)
    finally:
        stop.set()
        thread.join()
        writer.close()
    return {"max_us": max(held, default=0.0) * 1e6, "count": len(held)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short run")
    args = parser.parse_args()
    print_table(run(args.quick), title="logging benchmark", console=Console(width=150))


if __name__ == "__main__":
    main()
