"""Benchmarks of the station loop itself (docs/design.md section 7).

- tick compute, read -> write (sim driver, FSMC on 4 axes, 8 thrusters), p50 / p99
- loop lateness p99 at 50 Hz and 500 Hz with logging on, against a bare sleep loop on the
  same schedule measured in the same run (the ratio is the figure that matters)
- sim real-time factor of a whole mission in lockstep with full logging
Runnable as ``python -m station.bench.loop``.
"""

from __future__ import annotations

import os
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from station.bench import BenchRow, print_table
from station.clock import RealClock
from station.config.station import load_station
from station.runtime import build_station

SECTION = "loop"


def _station(tmp: Path, *, lockstep: bool, rate_hz: float, log: bool, mission: str = "paper_yaw"):
    resolved = load_station("sim", rate_hz=rate_hz, mission=mission, vehicle="bluerov2_heavy", controller="fsmc")
    assert resolved.mission is not None  # a mission was named, and load_station resolved it
    start = resolved.mission.start
    overrides = {"start_depth_m": start.depth_m, "start_heading_deg": start.heading_deg}
    log_path = tmp / f"bench-{rate_hz:g}-{lockstep}.mcap" if log else None
    station = build_station(resolved, lockstep=lockstep, log_path=log_path, driver_overrides=overrides)
    station.loop.arm()
    station.loop.start_mission(resolved.mission)
    return station


def bare_sleep_lateness(rate_hz: float, duration_s: float) -> np.ndarray:
    """Lateness of a loop that does nothing but sleep to the same schedule (the baseline)."""
    clock = RealClock()
    period = 1.0 / rate_hz
    late = []
    for k in range(int(duration_s * rate_hz)):
        planned = k * period
        clock.sleep_until(planned)
        late.append(max(0.0, clock.now() - planned))
    return np.array(late)


class LatenessSplit:
    """Each sleep of a real-time clock split into what the kernel says the thread spent on the
    run queue waiting for a CPU (``run_delay`` in /proc/self/task/TID/schedstat, Linux), the
    time the previous tick ran past this one's planned time, and the rest: the sleep's own
    overshoot and waiting for the GIL. Installed on the clock's instance (``sleep_until``);
    seconds. ``available`` is False where the kernel gives no schedstat (nothing is split)."""

    def __init__(self, clock: RealClock) -> None:
        self.rest_s: list[float] = []
        self._fd: int | None = None
        try:
            self._fd = os.open(f"/proc/self/task/{threading.get_native_id()}/schedstat", os.O_RDONLY)
            self._run_delay_ns()
        except (OSError, ValueError, IndexError):
            self.close()
            self.available = False
            return
        self.available = True
        sleep_until = clock.sleep_until

        def split(t_s: float) -> None:
            waited0, start = self._run_delay_ns(), clock.now()
            sleep_until(t_s)
            end = clock.now()
            late = max(0.0, end - t_s)
            queued = (self._run_delay_ns() - waited0) * 1e-9
            self.rest_s.append(max(0.0, late - min(late, max(0.0, start - t_s)) - queued))

        clock.sleep_until = split  # type: ignore[method-assign]

    def _run_delay_ns(self) -> int:
        assert self._fd is not None
        return int(os.pread(self._fd, 64, 0).split()[1])

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def run(quick: bool = False) -> list[BenchRow]:
    rows: list[BenchRow] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        # 1. tick compute in lockstep, no log: the control work alone
        st = _station(tmp, lockstep=True, rate_hz=50.0, log=False)
        st.loop.run(20.0 if quick else 60.0)
        compute = np.array(st.loop.stats.compute_s)[50:] * 1e6
        st.close()
        rows.append(BenchRow(SECTION, "tick compute p50 (sim, FSMC, 8 thr)", float(np.percentile(compute, 50)), "us"))
        rows.append(BenchRow(SECTION, "tick compute p99 (sim, FSMC, 8 thr)", float(np.percentile(compute, 99)), "us",
                             "target <= 200 us"))

        # 2. real-time lateness with logging on, beside a bare sleep loop
        seconds = 2.0 if quick else 8.0
        for rate in (50.0, 500.0):
            base = bare_sleep_lateness(rate, seconds) * 1e6
            st = _station(tmp, lockstep=False, rate_hz=rate, log=True)
            st.loop.run(seconds)
            late = np.array(st.loop.stats.lateness_s)[5:] * 1e6
            overruns = st.loop.stats.overruns
            st.close()
            b50, l50 = float(np.percentile(base, 50)), float(np.percentile(late, 50))
            b99, l99 = float(np.percentile(base, 99)), float(np.percentile(late, 99))
            rows.append(BenchRow(SECTION, f"bare sleep lateness p50 @ {rate:g} Hz", b50, "us", "baseline, same run"))
            rows.append(BenchRow(SECTION, f"loop lateness p50 @ {rate:g} Hz, logging", l50, "us",
                                 f"ratio {l50 / b50:.2f}x"))
            rows.append(BenchRow(SECTION, f"bare sleep lateness p99 @ {rate:g} Hz", b99, "us", "baseline, same run"))
            rows.append(BenchRow(SECTION, f"loop lateness p99 @ {rate:g} Hz, logging", l99, "us",
                                 f"ratio {l99 / b99:.2f}x (target <= 1.5x); overruns {overruns}; "
                                 "p99 of a few seconds is set by a handful of VM wake-up stalls"))

        # 3. a whole mission in lockstep with full logging
        st = _station(tmp, lockstep=True, rate_hz=50.0, log=True)
        sim_s = 20.0 if quick else 60.0
        wall0 = time.perf_counter()
        st.loop.run(sim_s)
        st.close()
        wall = time.perf_counter() - wall0
        rows.append(BenchRow(SECTION, "sim real-time factor, full logging", sim_s / wall, "x",
                             f"target >= 500x; {st.log.written} msgs, {st.log.dropped} dropped"))
    return rows


if __name__ == "__main__":
    print_table(run(quick=False), title="station loop")
