"""The issue-14 table: each figure beside its reference measured in the same run, and whether
its target is met.

- tick compute p50 (sim driver, FSMC, 8 thrusters, lockstep, no log) against the bare chain
  FSMC + allocation + PWM in plain Python floats (:class:`~station.bench.references.BareChain`):
  target <= 2x; the note adds the bare chain timed once after each tick of the same run, with
  the caches as the tick finds them (its own tight loop runs hot: docs/bench.md, "Tick");
- lockstep ``sim`` with full logging, real-time factor, against a PythonVehicleSimulator-style
  6-DOF loop at 50 Hz without logging (:func:`~station.bench.references.fossen_reference_rtf`):
  target >= 2x;
- closed-loop batch, 1,000 vehicles, 6-DOF: target >= 1e6 vehicle-steps/s;
- loop lateness p99 at 500 Hz with logging against a bare sleep loop on the same schedule:
  target <= 1.5x and no overrun; with the CPU a tick of the station's process and of the
  log's writer process (station/logging/writer_process.py), which does the MCAP writing.

The profile behind the misses (cProfile, ``python -m station.bench.targets --profile``) is
in docs/bench.md. Runnable as ``python -m station.bench.targets [--quick] [--profile]``.
"""

from __future__ import annotations

import cProfile
import dataclasses
import io
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sim import batch_kernel
from station.bench import BenchRow, print_table
from station.bench.batch import _closed_loop_rate, _plant_rate, closed_loop_split, split_text
from station.bench.loop import LatenessSplit, _station, bare_sleep_lateness
from station.bench.references import BareChain, bare_chain_us, fossen_reference_rtf
from station.config.vehicle import load_vehicle
from station.review.batch import BatchSettings

SECTION = "targets"
BATCH_TARGET = 1_000_000.0


def _mark(met: bool, detail: str) -> str:
    return f"{'MET' if met else 'MISSED'}: {detail}"


class _BareChainAfterEachTick:
    """An ``on_tick`` callback: one :class:`BareChain` step timed after each tick (us), so the
    reference is also measured with the caches as the tick finds them (the plant, the sensors
    and the driver ran since the last tick), beside its own tight loop's figure."""

    def __init__(self, params, ticks: int) -> None:  # type: ignore[no-untyped-def]
        self.chain = BareChain(params)
        self.states = np.random.default_rng(0).normal(size=(ticks + 1, 5, 4)).tolist()
        self.times_us: list[float] = []

    def __call__(self, _result: object) -> None:
        state = self.states[len(self.times_us) % len(self.states)]
        t0 = time.perf_counter_ns()
        self.chain.step(*state)
        self.times_us.append((time.perf_counter_ns() - t0) / 1000.0)


def tick_row(tmp: Path, seconds: float, params) -> BenchRow:  # type: ignore[no-untyped-def]
    bare = float(np.percentile(bare_chain_us(params, 5000), 50))
    st = _station(tmp, lockstep=True, rate_hz=50.0, log=False)
    after = _BareChainAfterEachTick(params, int(round(seconds * 50.0)))
    st.loop.run(seconds, on_tick=after)
    compute = np.array(st.loop.stats.compute_s)[50:] * 1e6
    st.close()
    p50 = float(np.percentile(compute, 50))
    ratio = p50 / bare
    cold = float(np.percentile(after.times_us[50:], 50))
    return BenchRow(SECTION, "tick compute p50 (sim driver, FSMC, 8 thr)", p50, "us",
                    _mark(ratio <= 2.0, f"{ratio:.1f}x the bare chain {bare:.0f} us (target <= 2x); "
                                        f"{p50 / cold:.1f}x the bare chain timed after each tick ({cold:.0f} us)"))


def sim_row(tmp: Path, seconds: float, params) -> BenchRow:  # type: ignore[no-untyped-def]
    cpu0 = time.process_time()
    reference, _ = fossen_reference_rtf(params, seconds)
    reference_cpu = seconds / (time.process_time() - cpu0)
    st = _station(tmp, lockstep=True, rate_hz=50.0, log=True)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    st.loop.run(seconds)
    st.close()
    rtf = seconds / (time.perf_counter() - wall0)
    cpu_s = time.process_time() - cpu0  # every thread of the process: the log writer's too
    ratio = rtf / reference
    cpu_ratio = (seconds / cpu_s) / reference_cpu
    ticks = seconds * 50.0
    return BenchRow(SECTION, "lockstep sim, full logging", rtf, "x real time",
                    _mark(ratio >= 2.0, f"{ratio:.2f}x the PythonVehicleSimulator-style loop's {reference:.0f}x "
                                        f"(target >= 2x); in CPU time {cpu_ratio:.2f}x ({cpu_s / ticks * 1e6:.0f} us "
                                        f"a tick, the reference {seconds / reference_cpu / ticks * 1e6:.0f} us); "
                                        f"{st.log.written} msgs, {st.log.dropped} dropped"))


def batch_row(ticks: int) -> BenchRow:
    """The 1,000-vehicle closed loop with the compiled kernels (where numba is installed), split
    into the plant and each step of the rest; the all-numpy path measured after it."""
    settings = BatchSettings.from_station()
    rate, split = closed_loop_split(1000, ticks, settings)
    plant = _plant_rate(1000, ticks, settings)
    numpy_settings = dataclasses.replace(settings, compiled_plant=False, compiled_control=False)
    numpy_rate, numpy_split = closed_loop_split(1000, ticks, numpy_settings)
    kernel = "compiled" if batch_kernel.AVAILABLE else "numpy: numba missing"
    rest = 1000 / rate * 1e3 - split["plant"]
    return BenchRow(SECTION, "closed-loop batch, 1,000 vehicles (6dof)", rate, "vehicle-steps/s",
                    _mark(rate >= BATCH_TARGET, f"{rate / BATCH_TARGET:.2f}x the target 1e6; {1000 / rate * 1e3:.2f} ms a "
                                                f"tick: the plant ({kernel}) {split['plant']:.2f} ms (alone "
                                                f"{1000 / plant * 1e3:.2f} ms), the rest {rest:.2f} ms ({split_text(split)}); "
                                                f"the numpy path in the same run (the same bits) {numpy_rate:,.0f}/s, "
                                                f"{rate / numpy_rate:.2f}x slower than this, its plant "
                                                f"{numpy_split['plant']:.2f} ms"))


def lateness_row(tmp: Path, seconds: float) -> BenchRow:
    rate = 500.0
    base = bare_sleep_lateness(rate, seconds) * 1e6
    st = _station(tmp, lockstep=False, rate_hz=rate, log=True)
    split = LatenessSplit(st.loop.clock)  # type: ignore[arg-type]  # a real-time station's RealClock
    children0 = _children_cpu_s()
    cpu0 = time.process_time()
    st.loop.run(seconds)
    cpu_s = time.process_time() - cpu0
    split.close()
    late = np.array(st.loop.stats.lateness_s)[5:] * 1e6
    # overruns judged on the same ticks as the lateness (from the 6th on), as the loop counts
    # them; the first ticks' are printed apart: tick 0 integrates the simulated vehicle's
    # physics over the time since it was built (~1-2.5 ms of fused RK4 steps at 500 Hz), which
    # a real vehicle's telemetry does not cost
    period = 1.0 / rate
    over = (np.array(st.loop.stats.compute_s) > period) | (np.array(st.loop.stats.lateness_s) > period)
    overruns, warmup_overruns = int(over[5:].sum()), int(over[:5].sum())
    st.close()  # the log's writer process ends here: its CPU is then the children's
    writer_s = _children_cpu_s() - children0
    ticks = seconds * rate
    b99, l99 = float(np.percentile(base, 99)), float(np.percentile(late, 99))
    ratio = l99 / b99
    return BenchRow(SECTION, "loop lateness p99 @ 500 Hz, logging", l99, "us",
                    _mark(ratio <= 1.5 and overruns == 0,
                          f"{ratio:.2f}x the bare sleep loop's {b99:.0f} us, {overruns} overruns from tick 5 on (target <= 1.5x, 0; "
                          f"{warmup_overruns} in ticks 0-4, the simulator's start-up catch-up; the bare loop woke later than a "
                          f"period {int((base[5:] > period * 1e6).sum())} times); "
                          f"CPU a tick {cpu_s / ticks * 1e6:.0f} us in the station's process, "
                          f"{writer_s / ticks * 1e6:.0f} us in the log's writer process (its ~0.25 s start included)"
                          + (f"; lateness p99 not spent waiting for a CPU (run queue) or in the tick before: "
                             f"{np.percentile(np.array(split.rest_s[5:]) * 1e6, 99):.0f} us" if split.available else "")))


def _children_cpu_s() -> float:
    """CPU seconds (user + system) of this process's ended and reaped children."""
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(quick: bool = False) -> list[BenchRow]:
    params = load_vehicle("bluerov2_heavy").to_params()
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        rows = [
            tick_row(tmp, 20.0 if quick else 60.0, params),
            sim_row(tmp, 20.0 if quick else 60.0, params),
            batch_row(100 if quick else 300),
            lateness_row(tmp, 2.0 if quick else 8.0),
        ]
    load = os.getloadavg()[0]
    rows.append(BenchRow(SECTION, "machine load (1 min average)", load, "runnable",
                         f"on {os.cpu_count()} CPUs: above that, every figure here waits for a CPU"))
    return rows


def profile(seconds: float = 20.0, top: int = 15) -> str:
    """cProfile of the lockstep sim with full logging and of the 1,000-vehicle batch: the top
    entries by own time, as text."""
    out = io.StringIO()
    with tempfile.TemporaryDirectory() as name:
        st = _station(Path(name), lockstep=True, rate_hz=50.0, log=True)
        prof = cProfile.Profile()
        prof.enable()
        st.loop.run(seconds)
        st.close()
        prof.disable()
        out.write(f"## lockstep sim, full logging, {seconds:g} s mission\n")
        pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    prof = cProfile.Profile()
    prof.enable()
    _closed_loop_rate(1000, 50, BatchSettings.from_station())
    prof.disable()
    out.write("## closed-loop batch, 1,000 vehicles, 50 ticks\n")
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


if __name__ == "__main__":
    if "--profile" in sys.argv[1:]:
        print(profile())
    else:
        print_table(run(quick="--quick" in sys.argv[1:]), title="issue 14 targets")
