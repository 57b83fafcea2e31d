"""``rov-station report``: a run log (MCAP and its metadata, nothing else) -> summary.json,
summary.md and PNG plots.

The tick's topics share one log time, so every per-tick signal is aligned on the log times
of ``/control/reference``. The actual position is the station's own estimate
(``/vehicle/state``): all a log of a real vehicle holds. The default window runs from the
first tick the station was armed (ARMED, HOLD, MISSION or MANUAL on ``/safety``) to the
last tick of the log.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from station.control.types import AXES
from station.logging.reader import RunData, read_run
from station.review import plots
from station.review.evaluate import (
    AXIS_METRICS,
    RUN_METRICS,
    THRUSTER_METRICS,
    Evaluation,
    MetricSettings,
    RunSignals,
    evaluate,
    tracking_error,
)

REFERENCE_AXES = ("north", "east", "depth", "heading")
STATE_FIELDS = ("north_m", "east_m", "depth_m", "heading_rad")
ACTIVE = ("ARMED", "HOLD", "MISSION", "MANUAL")
TRIPS = ("FAILSAFE", "ESTOP")
NEEDED = ("/control/reference", "/vehicle/state", "/control/axes", "/thrusters", "/loop", "/safety")


class ReportError(ValueError):
    """The log lacks what a report needs; the message names the file and the topic."""


@dataclass(frozen=True, slots=True)
class LogSignals:
    """Per-tick arrays of a run log, aligned on the ticks. t_s (T,) from the first tick;
    reference, position, e1, s, k, force (T, 4); commands, saturated (T, n);
    compute_s, lateness_s (T,); safety (T,) state names; thruster_names (n,)."""

    t_s: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    e1: np.ndarray
    s: np.ndarray
    k: np.ndarray
    force: np.ndarray
    commands: np.ndarray
    saturated: np.ndarray
    compute_s: np.ndarray
    lateness_s: np.ndarray
    safety: tuple[str, ...]
    causes: tuple[str, ...]
    thruster_names: tuple[str, ...]
    controller: str


def _rows_by_time(run: RunData, topic: str, ticks_ns: np.ndarray) -> list[Any]:
    """The message of ``topic`` at each tick time (None where the tick has none)."""
    rows = run.on(topic)
    by_time = {t: msg for t, msg in rows}
    return [by_time.get(int(t)) for t in ticks_ns]


def _number(value: Any) -> float:
    if isinstance(value, bool):
        return float(value)
    return float(value) if isinstance(value, int | float) else math.nan


def _get(msg: Any, *keys: str | int) -> Any:
    node = msg
    for key in keys:
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def log_signals(run: RunData) -> LogSignals:
    """Extract and align the per-tick signals of a run log. Raises ReportError naming the
    file and the missing topic when the log cannot make a report."""
    for topic in NEEDED:
        if not run.on(topic):
            raise ReportError(f"{run.path}: topic {topic} has no messages: expected a run log written by rov-station")
    ticks_ns = np.array([t for t, _ in run.on("/control/reference")], dtype=np.int64)
    if ticks_ns.size < 2:
        raise ReportError(f"{run.path}: /control/reference has {ticks_ns.size} tick: expected at least 2")
    t_s = (ticks_ns - ticks_ns[0]) / 1e9
    ref_rows = [m for _, m in run.on("/control/reference")]
    state_rows = _rows_by_time(run, "/vehicle/state", ticks_ns)
    axes_rows = _rows_by_time(run, "/control/axes", ticks_ns)
    thr_rows = _rows_by_time(run, "/thrusters", ticks_ns)
    loop_rows = _rows_by_time(run, "/loop", ticks_ns)
    safety_rows = _rows_by_time(run, "/safety", ticks_ns)

    def table(rows: list[Any], paths: list[tuple[str | int, ...]]) -> np.ndarray:
        return np.array([[_number(_get(r, *p)) for p in paths] for r in rows], dtype=float)

    reference = table(ref_rows, [(a, "x_d") for a in REFERENCE_AXES])
    position = table(state_rows, [(f,) for f in STATE_FIELDS])
    per_axis = {name: table(axes_rows, [(a, name) for a in AXES]) for name in ("e1", "s", "k", "F")}
    first_thr = next((r for r in thr_rows if r is not None), None)
    names = tuple(str(_get(t, "name")) for t in (_get(first_thr, "thrusters") or []))
    if not names:
        raise ReportError(f"{run.path}: /thrusters carries no thruster list")
    n = len(names)
    commands = table(thr_rows, [("thrusters", j, "command") for j in range(n)])
    saturated = table(thr_rows, [("thrusters", j, "saturated") for j in range(n)]) > 0.5
    loop = table(loop_rows, [("compute_s",), ("lateness_s",)])
    safety = tuple(str(_get(r, "state") or "") for r in safety_rows)
    causes = tuple(str(_get(r, "cause") or "") for r in safety_rows)
    controller = str(_get(axes_rows[0], "controller") or run.metadata.get("run", {}).get("controller", ""))
    return LogSignals(
        t_s=t_s,
        reference=reference,
        position=position,
        e1=per_axis["e1"],
        s=per_axis["s"],
        k=per_axis["k"],
        force=per_axis["F"],
        commands=commands,
        saturated=saturated,
        compute_s=loop[:, 0],
        lateness_s=loop[:, 1],
        safety=safety,
        causes=causes,
        thruster_names=names,
        controller=controller,
    )


def default_window(sig: LogSignals) -> tuple[float, float]:
    """From the first armed tick to the last tick (the whole log if it was never armed)."""
    active = [i for i, s in enumerate(sig.safety) if s in ACTIVE]
    start = sig.t_s[active[0]] if active else sig.t_s[0]
    return float(start), float(sig.t_s[-1])


def safety_events(sig: LogSignals) -> list[dict[str, Any]]:
    """Every change of safety state: time, state entered, cause."""
    events = []
    previous = None
    for t, state, cause in zip(sig.t_s, sig.safety, sig.causes, strict=True):
        if state != previous:
            events.append({"t_s": float(t), "state": state, "cause": cause})
            previous = state
    return events


def failsafe_count(sig: LogSignals, window: tuple[float, float]) -> int:
    """Entries into FAILSAFE or ESTOP inside the window."""
    return sum(1 for e in safety_events(sig)[1:] if e["state"] in TRIPS and window[0] <= e["t_s"] <= window[1])


def _clean(value: float) -> float | None:
    return None if not math.isfinite(value) else float(value)


def summary(run: RunData, sig: LogSignals, ev: Evaluation, settings: MetricSettings) -> dict[str, Any]:
    """The content of summary.json."""
    mask = (sig.t_s >= ev.window[0]) & (sig.t_s <= ev.window[1])
    compute = sig.compute_s[mask]
    lateness = sig.lateness_s[mask]
    return {
        "log": str(run.path),
        "run": run.metadata.get("run", {}),
        "controller": sig.controller,
        "ticks": int(sig.t_s.size),
        "window_s": list(ev.window),
        "settings": settings.as_dict(),
        "position_source": "/vehicle/state (the station's estimate)",
        "steps": {
            axis: {"amplitude": float(ev.step_amplitude[i]), "time_s": _clean(float(ev.step_time_s[i]))} for i, axis in enumerate(AXES)
        },
        "axes": {axis: {k: _clean(float(v[i])) for k, v in ev.axes.items()} for i, axis in enumerate(AXES)},
        "thrusters": {name: {k: _clean(float(v[j])) for k, v in ev.thrusters.items()} for j, name in enumerate(sig.thruster_names)},
        "run_metrics": {k: _clean(float(v)) for k, v in ev.run.items()},
        "loop": {
            "compute_p50_us": _clean(float(np.nanpercentile(compute, 50)) * 1e6),
            "compute_p99_us": _clean(float(np.nanpercentile(compute, 99)) * 1e6),
            "lateness_p99_us": _clean(float(np.nanpercentile(lateness, 99)) * 1e6),
            "overruns": _loop_overruns(run),
        },
        "safety_events": safety_events(sig),
    }


def _loop_overruns(run: RunData) -> int:
    """The loop's own overrun count at the end of the log (0 when it never logged one)."""
    counts = [_number(_get(m, "overruns")) for _, m in run.on("/loop")]
    finite = [c for c in counts if math.isfinite(c)]
    return int(max(finite)) if finite else 0


def _fmt(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value:.4g}"


def markdown(doc: dict[str, Any]) -> str:
    """summary.md: the run, the window, one table per metric group."""
    run = doc["run"]
    lines = [
        f"# Run report: {Path(doc['log']).name}",
        "",
        f"controller {doc['controller'] or '-'}, vehicle {run.get('vehicle') or '-'},"
        f" mission {run.get('mission') or 'none (operator commands)'},"
        f" {doc['ticks']} ticks at {run.get('rate_hz', '-')} Hz."
        f" Window {doc['window_s'][0]:.3f}..{doc['window_s'][1]:.3f} s;"
        " actual = the station's estimate. Definitions: docs/metrics.md.",
        "",
        "## Axes",
        "",
        "| axis | step | " + " | ".join(AXIS_METRICS) + " |",
        "|---|---|" + "---|" * len(AXIS_METRICS),
    ]
    for axis, values in doc["axes"].items():
        amp = doc["steps"][axis]["amplitude"]
        lines.append(f"| {axis} | {_fmt(amp) if amp else 'hold'} | " + " | ".join(_fmt(values[k]) for k in AXIS_METRICS) + " |")
    lines += [
        "",
        "## Thrusters",
        "",
        "| thruster | " + " | ".join(THRUSTER_METRICS) + " |",
        "|---|" + "---|" * len(THRUSTER_METRICS),
    ]
    for name, values in doc["thrusters"].items():
        lines.append(f"| {name} | " + " | ".join(_fmt(values[k]) for k in THRUSTER_METRICS) + " |")
    lines += ["", "## Run", "", "| " + " | ".join(RUN_METRICS) + " |", "|" + "---|" * len(RUN_METRICS)]
    lines.append("| " + " | ".join(_fmt(doc["run_metrics"][k]) for k in RUN_METRICS) + " |")
    loop = doc["loop"]
    lines += [
        "",
        "## Loop",
        "",
        f"compute p50 {_fmt(loop['compute_p50_us'])} us, p99 {_fmt(loop['compute_p99_us'])} us;"
        f" lateness p99 {_fmt(loop['lateness_p99_us'])} us; overruns {loop['overruns']}.",
        "",
        "## Safety events",
        "",
        "| t (s) | state | cause |",
        "|---|---|---|",
    ]
    for e in doc["safety_events"]:
        lines.append(f"| {e['t_s']:.3f} | {e['state']} | {e['cause']} |")
    lines.append("")
    return "\n".join(lines)


def report(
    log_path: Path | str,
    out: Path | str,
    *,
    window: tuple[float | None, float | None] = (None, None),
    chatter_cutoff_hz: float = 2.0,
) -> list[Path]:
    """Write summary.json, summary.md and the plots of a run log into ``out``.

    window: (start_s, end_s) in seconds of run time; a None end takes the default (from
    the first armed tick, to the last tick).
    """
    run = read_run(log_path)
    sig = log_signals(run)
    default = default_window(sig)
    start = default[0] if window[0] is None else window[0]
    end = default[1] if window[1] is None else window[1]
    settings = MetricSettings(start_s=start, end_s=end, chatter_cutoff_hz=chatter_cutoff_hz)
    signals = RunSignals(
        sig.t_s,
        sig.reference,
        sig.position,
        sig.force,
        sig.commands,
        sig.saturated,
        np.asarray(failsafe_count(sig, (start, end))),
    )
    ev = evaluate(signals, settings)
    doc = summary(run, sig, ev, settings)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    (out / "summary.md").write_text(markdown(doc))
    title = f"{Path(log_path).name} ({sig.controller})"
    t = sig.t_s
    return [
        out / "summary.json",
        out / "summary.md",
        plots.tracking(out / "tracking.png", t, sig.reference, sig.position, f"{title}: setpoint vs actual"),
        plots.errors(out / "errors.png", t, tracking_error(sig.reference, sig.position), f"{title}: tracking error"),
        plots.sliding(out / "sliding.png", t, sig.s, sig.k, f"{title}: sliding variable s and gain k"),
        plots.thrusters(out / "thrusters.png", t, sig.commands, sig.thruster_names, f"{title}: thruster commands"),
        plots.loop_timing(out / "loop.png", t, sig.compute_s, sig.lateness_s, f"{title}: loop timing"),
    ]
