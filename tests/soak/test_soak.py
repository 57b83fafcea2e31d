"""Soak: the station in lockstep against the simulator for a long time, with random faults from
a seed injected by the fault wrapper (drivers/faults.py), and an operator script that clears
each failsafe once its fault has gone and arms again.

Checked over the whole run: no exception; every fault's start and end logged; each fault the
station can detect reaches its failsafe (the cause of docs/safety.md) every time; never a
non-neutral command into the vehicle's driver while the station is disarmed; memory bounded,
with the loop's timing window cut to 1,000 ticks so that any growth is a leak: tracemalloc over
the last ``trace_window_s`` (what is still allocated at the end that was allocated in the
window: under 1.5 MB), and the interpreter's allocated blocks from the warm-up to the end
(``sys.getallocatedblocks``: under 50,000).

tracemalloc costs: a tick took 1.1 ms of CPU without it and 6.2 ms with it (2026-12-18), so it
traces only the last part of the run; the block count watches all of it at no cost.

``test_soak_short`` (90 simulated seconds, ~5 faults) runs in the default suite;
``test_soak_two_hours`` (7,200 simulated seconds, 380 faults) is marked ``soak``:
``python -m pytest -m soak tests/soak``. Measured 2026-12-18 on the 2-core machine at load 6-10,
nice 10: 53 min 18 s of wall time, 15 min 8 s of CPU; 380 faults injected and logged, 276 of
them required a failsafe and reached it, 358 failsafe transitions, 278 re-arms; tracemalloc
growth 270 kB over the last 600 s (bound 1,500 kB), allocated blocks +8,044 over 6,600 s (bound
50,000). Again on the final code at load 2-6: 18 min 7 s of wall time, 12 min 42 s of CPU, 277
required failsafes reached, 268 kB, +8,030 blocks. Before tracemalloc was cut to a window it never
finished (a tick at 6.2 ms of CPU).
"""

from __future__ import annotations

import math
import sys
import tracemalloc
from collections import deque
from dataclasses import dataclass, field, replace

import pytest

from drivers.fault_plan import FaultPlan
from drivers.faults import FaultyDriver
from drivers.messages import ThrusterCommands
from station.config.station import load_station
from station.loop import Request
from station.runtime import build_station
from station.safety import SafetyState, Transition

# The failsafe cause each detectable fault must produce (docs/safety.md).
REQUIRED_CAUSE = {
    "stale:depth": "depth_stale",
    "nan:depth": "depth_stale",
    "clock_stall": "depth_stale",
    "stale:heading": "heading_stale",
    "nan:heading": "heading_stale",
    "link_down": "link_lost",
    "read_error": "driver_error",
    "write_error": "driver_error",
    # fresh time stamps, wrong values (station/sensor_checks.py)
    "spike:depth": "depth_spike",
    "heading_jump": "heading_jump",
}
FROZEN_S = 1.0  # [safety.sensors] frozen_s for the soak
# No failsafe required: short DVL dropouts (held through), DVL spikes (rejected; no require_dvl),
# frozen depth or heading (seen only while the axis is commanded to move for FROZEN_S, which the
# operator script's holds rarely do; when seen, or when the value jumps back at the fault's end,
# it is a failsafe the operator clears like any other)
HARMLESS = ("dropout", "spike:dvl", "frozen:depth", "frozen:heading")
MEMORY_BOUND_BYTES = 1_500_000
BLOCKS_BOUND = 50_000
DETECT_WITHIN_S = 1.5  # after the fault's end at the latest (stale limits are 0.5 s)


class RecordingLogger:
    """What the loop logs, kept only where the soak checks it (events, transitions)."""

    failure: str | None = None  # the run log's first write error (TickLogger): none, nothing is written

    def __init__(self) -> None:
        self.events: list[tuple[float, str, str]] = []
        self.transitions: list[Transition] = []

    def tick(self, **_: object) -> None: ...

    def thrusters_neutral(self, t_s: float) -> None: ...

    def event(self, t_s: float, level: str, message: str) -> None:
        if not message.startswith("driver_error:"):  # the loop logs one per failed call; keep the rest
            self.events.append((t_s, level, message))

    def transition(self, tr: Transition, action: str) -> None:
        self.transitions.append(tr)


@dataclass
class SoakReport:
    ticks: int = 0
    faults: int = 0
    checked: int = 0
    missed: list[str] = field(default_factory=list)
    thrust_while_disarmed: int = 0
    growth_bytes: int = 0
    growth_blocks: int = 0
    re_arms: int = 0
    failsafes: int = 0  # transitions into FAILSAFE, and new causes while in it


def run_soak(duration_s: float, seed: int, warmup_s: float, trace_window_s: float
             ) -> tuple[SoakReport, RecordingLogger, FaultyDriver]:
    plan = FaultPlan.model_validate({"seed": seed, "random": {
        "kinds": [*REQUIRED_CAUSE, *HARMLESS], "mean_interval_s": 15.0, "min_gap_s": 8.0,
        "duration_s": [1.0, 3.0], "start_s": 10.0, "until_s": duration_s - 10.0}})
    resolved = load_station("sim")
    safety = resolved.config.safety
    resolved = replace(resolved, config=resolved.config.model_copy(update={"safety": safety.model_copy(update={
        "sensors": safety.sensors.model_copy(update={"frozen_s": FROZEN_S})})}))
    st = build_station(resolved, lockstep=True, log_path=None, driver_overrides={"start_depth_m": 1.0, "seed": seed})
    faulty = FaultyDriver(st.loop.driver, plan)
    st.loop.driver = faulty
    logger = RecordingLogger()
    st.loop.logger = logger  # type: ignore[assignment]
    st.loop.stats.compute_s = deque(maxlen=1000)  # the timing window: bounded by design, cut so growth shows
    st.loop.stats.lateness_s = deque(maxlen=1000)
    report = SoakReport(faults=len(faulty.schedule))

    inner = faulty.inner
    inner_write = inner.write
    sup = st.loop.supervisor

    def spy_write(commands: ThrusterCommands) -> None:
        if not sup.armed and not commands.is_neutral:
            report.thrust_while_disarmed += 1
        inner_write(commands)

    inner.write = spy_write  # type: ignore[method-assign]
    last_request = [-math.inf]
    heading_deg = [0.0]

    def operator(result) -> None:
        """Clear a failsafe once its fault is over; arm again; move the heading now and then."""
        t = result.t_s
        if faulty.active_labels() or t - last_request[0] < 2.0:
            return
        ended = [when for when, what, _ in faulty.log if what == "end"]
        if ended and t - ended[-1] < 1.0:
            return
        if result.safety_state == SafetyState.FAILSAFE:
            st.loop.request(Request("clear_failsafe"))
            last_request[0] = t
        elif result.safety_state == SafetyState.DISARMED:
            st.loop.arm()
            st.loop.request(Request("setpoint", targets=(None, None, 2.0, math.radians(heading_deg[0]))))
            report.re_arms += 1
            last_request[0] = t
        elif int(t) % 60 == 0 and t - last_request[0] > 30.0:
            heading_deg[0] = 90.0 - heading_deg[0]
            st.loop.request(Request("setpoint", targets=(None, None, 2.0, math.radians(heading_deg[0]))))
            last_request[0] = t

    trace_after_s = duration_s - trace_window_s
    assert warmup_s <= trace_after_s
    try:
        st.loop.run(warmup_s, on_tick=operator)
        blocks = sys.getallocatedblocks()
        st.loop.run(trace_after_s - warmup_s, on_tick=operator)
        tracemalloc.start()
        base, _ = tracemalloc.get_traced_memory()
        st.loop.run(trace_window_s, on_tick=operator)
        end, _ = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        report.growth_bytes = end - base
        report.growth_blocks = sys.getallocatedblocks() - blocks
    finally:
        if tracemalloc.is_tracing():
            tracemalloc.stop()
        st.close()
    report.ticks = st.loop.stats.ticks

    t0 = faulty._t0 or 0.0
    report.failsafes = sum(tr.state == SafetyState.FAILSAFE for tr in logger.transitions)
    for spec in faulty.schedule:
        cause = REQUIRED_CAUSE.get(spec.label)
        if cause is None:
            continue
        start, end = t0 + spec.start_s, t0 + spec.end_s
        armed_at_start = _armed_at(logger.transitions, start)
        if not armed_at_start:
            continue  # still recovering from the previous fault: nothing thrusting to fail safe
        report.checked += 1
        hit = any(start <= tr.time_s <= end + DETECT_WITHIN_S and tr.state == SafetyState.FAILSAFE
                  and tr.cause.startswith(cause) for tr in logger.transitions)
        if not hit:
            report.missed.append(f"{spec.label} at {spec.start_s:.1f} s")
    return report, logger, faulty


def _armed_at(transitions: list[Transition], t_s: float) -> bool:
    state = SafetyState.DISARMED
    for tr in transitions:
        if tr.time_s >= t_s:  # the state just before the fault
            break
        state = tr.state
    return state in (SafetyState.ARMED, SafetyState.HOLD, SafetyState.MISSION, SafetyState.MANUAL)


def check(report: SoakReport, logger: RecordingLogger, faulty: FaultyDriver, duration_s: float) -> None:
    assert report.ticks == round(duration_s * 50)
    texts = [text for _, _, text in logger.events]
    for spec in faulty.schedule:  # every fault logged, start and end
        assert f"fault injected: {spec.label} from {spec.start_s:g} s for {spec.duration_s:g} s" in texts
    assert sum(t.startswith("fault ended: ") for t in texts) == len(faulty.schedule)
    detectable = sum(1 for s in faulty.schedule if s.label in REQUIRED_CAUSE)
    assert report.checked >= 0.9 * detectable, (report.checked, detectable)  # the station was armed for nearly all
    assert report.missed == [], report.missed
    assert report.thrust_while_disarmed == 0
    assert report.growth_bytes < MEMORY_BOUND_BYTES, report.growth_bytes
    assert report.growth_blocks < BLOCKS_BOUND, report.growth_blocks
    kinds: dict[str, int] = {}
    for spec in faulty.schedule:
        kinds[spec.label] = kinds.get(spec.label, 0) + 1
    logged = sum(t.startswith("fault injected: ") for t in texts)
    print(f"soak {duration_s:g} s: {report.ticks} ticks, {report.faults} faults injected, {logged} logged, "
          f"{report.checked} required a failsafe and reached it, {report.failsafes} failsafe transitions, "
          f"{report.re_arms} re-arms; tracemalloc growth {report.growth_bytes / 1e3:.0f} kB "
          f"(bound {MEMORY_BOUND_BYTES / 1e3:.0f} kB), allocated blocks {report.growth_blocks:+d} "
          f"(bound {BLOCKS_BOUND}); by kind: {dict(sorted(kinds.items()))}")


def test_soak_short():
    duration_s = 90.0
    report, logger, faulty = run_soak(duration_s, seed=4, warmup_s=20.0, trace_window_s=30.0)
    assert report.faults >= 4
    check(report, logger, faulty, duration_s)


@pytest.mark.soak
@pytest.mark.timeout(3600)
def test_soak_two_hours():
    duration_s = 7200.0
    report, logger, faulty = run_soak(duration_s, seed=2026, warmup_s=600.0, trace_window_s=600.0)
    assert report.faults >= 200
    check(report, logger, faulty, duration_s)
