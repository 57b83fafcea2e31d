"""docs/results.md from the results of :mod:`station.review.results`: every number and every
"better / equal / worse" on the page is computed here from the runs, none is typed in."""

from __future__ import annotations

import math
import platform
from pathlib import Path
from typing import Any

import numpy as np

import station
from station.control.types import AXES
from station.review.compare import CompareResult, ControllerOutcome
from station.review.results_model import COMMAND, CROSSCHECK_MISSION, Results
from station.review.verdict import ABS_TOL, Verdict, paired_verdict

AXIS_KEYS = ("iae", "overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error", "effort")
RUN_KEYS = ("chatter_tv_per_s", "chatter_hf_share", "saturation_fraction")
LABELS = {
    "iae": "IAE",
    "overshoot_pct": "overshoot (%)",
    "rise_time_s": "rise time (s)",
    "settling_time_s": "2 % settling (s)",
    "steady_state_error": "steady-state error",
    "effort": "effort (int F^2)",
    "chatter_tv_per_s": "command TV (1/s)",
    "chatter_hf_share": "power > 2 Hz (share)",
    "saturation_fraction": "time saturated (share)",
}
UNITS = ("m", "m", "m", "rad")


def stepped_axis(result: CompareResult) -> int:
    """The axis the mission steps (the largest step, m or rad)."""
    amp = np.abs(result.outcomes[0].evaluation.step_amplitude)
    return int(np.argmax(amp))


def values(outcome: ControllerOutcome, key: str, axis: int) -> np.ndarray:
    ev = outcome.evaluation
    data = ev.axes[key][..., axis] if key in ev.axes else ev.run[key]
    return np.atleast_1d(np.asarray(data, dtype=float))


def verdicts(result: CompareResult, other: str) -> dict[str, Verdict]:
    """FSMC against ``other`` on every key metric of the mission's stepped axis."""
    axis = stepped_axis(result)
    by = {o.spec.label: o for o in result.outcomes}
    return {
        key: paired_verdict(values(by["fsmc"], key, axis), values(by[other], key, axis), ABS_TOL.get(key, 0.0))
        for key in (*AXIS_KEYS, *RUN_KEYS)
    }


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"about {seconds / 60:.0f} minutes"


def _fmt(v: float) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.2e}"


def _sentence(name: str, other: str, found: dict[str, Verdict]) -> str:
    groups: dict[str, list[str]] = {"better": [], "equal": [], "worse": [], "n/a": []}
    for key, v in found.items():
        groups[v.word].append(LABELS[key])
    parts = [f"**{word}** in {', '.join(keys)}" for word, keys in groups.items() if keys and word != "n/a"]
    return f"FSMC against {other.upper()} on {name}: " + "; ".join(parts) + "."


def _stat_table(result: CompareResult) -> list[str]:
    axis = stepped_axis(result)
    runs = result.settings.runs
    head = "| controller | " + " | ".join(LABELS[k] for k in (*AXIS_KEYS, *RUN_KEYS)) + " | diverged | not settled |"
    lines = [head, "|---|" + "---|" * (len(AXIS_KEYS) + len(RUN_KEYS) + 2)]
    for o in result.outcomes:
        cells = []
        for key in (*AXIS_KEYS, *RUN_KEYS):
            v = values(o, key, axis)
            finite = v[np.isfinite(v)]
            if finite.size == 0:
                cells.append("-")
            elif runs == 1:
                cells.append(_fmt(float(finite[0])))
            else:
                cells.append(f"{_fmt(float(np.median(finite)))} [{_fmt(float(np.percentile(finite, 95)))}]")
        settle = values(o, "settling_time_s", axis)
        diverged = int(np.sum(values(o, "diverged", axis) > 0))
        lines.append(
            f"| {o.spec.label} | " + " | ".join(cells) + f" | {diverged}/{runs} | {int(np.sum(~np.isfinite(settle)))}/{runs} |"
        )
    return lines


def _verdict_rows(results: Results) -> list[str]:
    columns = ("FSMC vs SMC, nominal", "FSMC vs SMC, Monte Carlo", "FSMC vs PID, nominal", "FSMC vs PID, Monte Carlo")
    lines = ["| mission | metric | " + " | ".join(columns) + " |", "|---|---|---|---|---|---|"]
    for name, pair in results.comparisons.items():
        found = {(o, s): verdicts(pair[s], o) for o in ("smc", "pid") for s in ("nominal", "monte_carlo")}
        for key in (*AXIS_KEYS, *RUN_KEYS):
            cells = [found[(o, s)][key].text() for o in ("smc", "pid") for s in ("nominal", "monte_carlo")]
            lines.append(f"| {name} | {LABELS[key]} | " + " | ".join(cells) + " |")
    return lines


def _answer(words: list[str], yes: str, same: str, opposite: str) -> str:
    if "better" in words and "worse" not in words:
        return yes
    return opposite if "worse" in words else same


def _claims(results: Results) -> list[str]:
    north = results.comparisons["paper_northbound"]
    mc, nom = verdicts(north["monte_carlo"], "smc"), verdicts(north["nominal"], "smc")
    rise, settle, over = mc["rise_time_s"], mc["settling_time_s"], mc["overshoot_pct"]
    faster = _answer([rise.word, settle.word], "supported", "not supported: equal", "not supported: slower")
    smaller = _answer([over.word], "supported", "not supported: equal", "not supported: larger")
    missions = list(results.comparisons)
    chatter = [verdicts(results.comparisons[m]["monte_carlo"], "smc")["chatter_tv_per_s"] for m in missions]
    less = _answer([v.word for v in chatter], "supported", "not supported: equal", "not supported: more")
    yaw = verdicts(results.comparisons["paper_yaw"]["monte_carlo"], "smc")
    chatter_text = "; ".join(f"{m}: {v.text()}" for m, v in zip(missions, chatter, strict=True))
    return [
        "| paper's claim | what it would need here | found (Monte Carlo, paired; nominal in brackets) |",
        "|---|---|---|",
        f"| Fig. 4: FSMC responds faster than SMC (northbound) | shorter rise or settling time | {faster}: rise "
        f"{rise.text()}, settling {settle.text()}"
        f" (nominal: {nom['rise_time_s'].word}, {nom['settling_time_s'].word}) |",
        f"| Fig. 4: FSMC overshoots less than SMC | smaller overshoot | {smaller}: {over.text()}"
        f" (nominal: {nom['overshoot_pct'].word}) |",
        f"| Abstract: FSMC greatly reduces the chattering of SMC | lower command total variation | {less}: {chatter_text} |",
        f"| Fig. 5: good yaw tracking | yaw step against SMC | IAE {yaw['iae'].text()}, overshoot "
        f"{yaw['overshoot_pct'].text()}, settling {yaw['settling_time_s'].text()} |",
    ]


def _tuning(results: Results) -> list[str]:
    t = results.tuning
    s = t["settings"]
    box = f"[1/{s['range_factor']:g}, {s['range_factor']:g}]"
    lines = [
        f"Seeded search (seed {s['seed']}), the same for every controller: per axis {t['budget_per_axis']} candidates "
        f"(the shipped gains, {s['random_candidates']} log-uniform in {box} times each shipped gain, then "
        f"{s['refine_candidates']} log-normal around the best, spread {s['refine_spread']:g}), each flown on the "
        f"nominal vehicle in the same {s['vehicles']} realisations of sensor noise and a current of "
        f"0..{s['current_m_s']:g} m/s; cost J = mean over them of IAE / |step| + {s['chatter_weight_s2']:g} s^2 x "
        "mean thruster command TV per second (inf if any diverged); each axis on its own mission (surge: "
        "paper_northbound, heave: depth_step, yaw: paper_yaw; sway flies surge's candidates, holding station, "
        "during the surge search). Procedure: `station/review/tuning.py`; record: "
        "[figures/tuning.json](figures/tuning.json).",
        "",
        "| controller | axis | mission | J shipped | J tuned | tuned gains | file |",
        "|---|---|---|---|---|---|---|",
    ]
    for kind, doc in t["controllers"].items():
        for axis, a in doc["axes"].items():
            gains = ", ".join(f"{k} {v:.3g}" for k, v in a["gains"].items())
            costs = f"{a['shipped_cost']:.4g} | {a['tuned_cost']:.4g}"
            lines.append(f"| {kind} | {axis} | {a['mission']} | {costs} | {gains} | `{doc['file']}` |")
    return lines


def _crosscheck(results: Results) -> list[str]:
    doc = results.crosscheck
    if doc is None:
        return ["(skipped)"]
    batch = next(o for o in results.comparisons[CROSSCHECK_MISSION]["nominal"].outcomes if o.spec.label == "fsmc")
    keys = ("iae", "overshoot_pct", "rise_time_s", "settling_time_s", "effort")
    lines = [
        f"The same scenario (tuned FSMC, {CROSSCHECK_MISSION}, nominal vehicle) through the station's own loop, "
        f"estimator and sensor models: `{doc['command']}`, then `rov-station report` "
        "([summary](figures/crosscheck/summary.md)). The loop's report judges the station's estimate, so its sensor "
        "noise shows in the error (a noisy heading crosses the 2 % band long after the true heading has settled); the "
        "batch judges the true state. Both run the same sensor models and estimator rules; the batch samples on the "
        "control-tick grid.",
        "",
        "| yaw | " + " | ".join(LABELS[k] for k in keys) + " | command TV (1/s) |",
        "|---|" + "---|" * (len(keys) + 1),
        "| batch (station.review.batch) | "
        + " | ".join(_fmt(float(values(batch, k, 3)[0])) for k in keys)
        + f" | {_fmt(float(values(batch, 'chatter_tv_per_s', 3)[0]))} |",
        "| station loop (rov-station sim) | "
        + " | ".join(_fmt(doc["axes"]["yaw"][k] if doc["axes"]["yaw"][k] is not None else math.nan) for k in keys)
        + f" | {_fmt(doc['run_metrics']['chatter_tv_per_s'])} |",
    ]
    return lines


def _drift(nominal: CompareResult, mc: CompareResult) -> str:
    """The dead-reckoning error at the end, which the controllers cannot see."""
    nom = ", ".join(f"{o.spec.label} {_fmt(float(o.final_estimate_error_m[0]))}" for o in nominal.outcomes)
    many = ", ".join(
        f"{o.spec.label} {_fmt(float(np.median(o.final_estimate_error_m)))} "
        f"[{_fmt(float(np.percentile(o.final_estimate_error_m, 95)))}]"
        for o in mc.outcomes
    )
    return (
        "Estimator error at the end (horizontal distance between the true and the dead-reckoned position, m; the "
        f"controllers act on the estimate and cannot see it): nominal {nom}; Monte Carlo median [p95] {many}."
    )


def _mission_section(name: str, pair: dict[str, CompareResult], runs: int) -> list[str]:
    nominal, mc = pair["nominal"], pair["monte_carlo"]
    axis = stepped_axis(nominal)
    amp = nominal.outcomes[0].evaluation.step_amplitude[axis]
    lines = [
        f"### {name}: {nominal.mission.description}",
        "",
        f"Stepped axis: {AXES[axis]} ({amp:.3g} {UNITS[axis]}); metrics of that axis, run metrics over all thrusters.",
        "",
        "Nominal vehicle:",
        "",
        *_stat_table(nominal),
        "",
        f"Monte Carlo, {runs} vehicles (median [p95]):",
        "",
        *_stat_table(mc),
        "",
        _drift(nominal, mc),
        "",
    ]
    for scenario in ("nominal", "monte_carlo"):
        base = f"figures/{name}/{scenario}"
        lines.append(f"{scenario.replace('_', ' ')}: [table]({base}/compare.md), [json]({base}/compare.json)")
        lines.append("")
        figs = ["fig4_north_error.png", "envelopes.png", "gain_k.png"] if axis != 3 else ["fig5_yaw.png", "envelopes.png", "gain_k.png"]
        lines += [f"![{name} {scenario} {f}]({base}/{f})" for f in figs]
        lines.append("")
    return lines


def render(results: Results) -> str:
    cfg = results.config
    b = results.batch
    mc_steps = sum(r["monte_carlo"].vehicle_steps * len(r["monte_carlo"].outcomes) for r in results.comparisons.values())
    mc_wall = sum(o.wall_s for r in results.comparisons.values() for o in r["monte_carlo"].outcomes)
    north_mc = results.comparisons["paper_northbound"]["monte_carlo"]
    walls = ", ".join(f"{o.wall_s:.1f} s" for o in north_mc.outcomes)
    labels = ", ".join(o.spec.label for o in north_mc.outcomes)
    lines = [
        "# Results: FSMC against SMC and PID on the BlueROV2 Heavy",
        "",
        f"Generated by `{COMMAND}` from a checkout ({_duration(results.wall_s.get('total', 0.0))} on this machine); "
        "it tunes the three controllers, flies every scenario below and rewrites this page, `docs/figures/` and "
        "`configs/controllers/tuned/`. Nothing on this page is typed in by hand. Metric definitions: "
        "[metrics.md](metrics.md).",
        "",
        "## In short",
        "",
    ]
    for name, pair in results.comparisons.items():
        for other in ("smc", "pid"):
            lines.append(
                f"- {_sentence(name, other, verdicts(pair['monte_carlo'], other))}"
                f" ({pair['monte_carlo'].settings.runs} perturbed vehicles, paired.)"
            )
    lines += [
        "",
        'Better / equal / worse: lower is better for every metric; "equal" when the median paired difference is '
        "within 5 % (or a small absolute tolerance) or, for the Monte Carlo, when the Wilcoxon signed-rank test does "
        'not reject "no difference" at p < 0.01 (station/review/verdict.py).',
        "",
        "## The paper's claims",
        "",
        *_claims(results),
        "",
        "## Setup",
        "",
        f"- Vehicle `{cfg.vehicle}` (configs/vehicles), {b.plant} plant, physics step {b.physics_dt_s:g} s, control "
        f"at {b.rate_hz:g} Hz, the station's roll/pitch leveller {'on' if b.level else 'off'}, allocation and "
        "thruster map as in the station runtime.",
        "- The controllers see the vehicle file's sensors (rates, latency, bias, noise, dropouts, DVL loss near the "
        "surface and in its periodic-cycling gap) through the station estimator's rules, vectorised "
        "(station/review/sensing.py); the metrics judge the true simulated position.",
        f"- Nominal: the nominal vehicle, no current, seed {cfg.seed}. Monte Carlo: {cfg.runs} vehicles with mass, "
        f"added mass and damping each scaled uniformly in [1 - {cfg.perturb:g}, 1 + {cfg.perturb:g}], a current of "
        f"0..{cfg.current_m_s:g} m/s in a random horizontal direction and their own sensor noise, seed {cfg.seed}; "
        "every controller flies the same vehicles, one vectorised batch each.",
        f"- Missions: {', '.join(results.comparisons)} (configs/missions), whole mission as the window"
        + (f", truncated to {cfg.duration_s:g} s" if cfg.duration_s else "")
        + ".",
        f"- Batch speed in this run: {mc_steps:,} vehicle-steps in {mc_wall:.0f} s "
        f"({mc_steps / max(mc_wall, 1e-9):,.0f} per second); paper_northbound at {north_mc.settings.runs} vehicles x "
        f"{north_mc.t_s.size} ticks took {walls} ({labels}).",
        f"- rov-station {station.__version__}, Python {platform.python_version()}, numpy {np.__version__}.",
        "",
        "## Tuning",
        "",
        *_tuning(results),
        "",
        "## Verdicts",
        "",
        *_verdict_rows(results),
        "",
        "## Per mission",
        "",
    ]
    for name, pair in results.comparisons.items():
        lines += _mission_section(name, pair, cfg.runs)
    if results.chattering is not None:
        lines += [
            "## Chattering: boundary layer against sgn(s)",
            "",
            "The tuned FSMC with its boundary layer (sat(s/phi)) and the same gains with the paper's sgn(s), nominal "
            "vehicle, paper_northbound ([table](figures/chattering/compare.md)).",
            "",
            *_stat_table(results.chattering),
            "",
            "![chattering](figures/chattering/envelopes.png)",
            "",
        ]
    lines += [
        "## Batch against the station loop",
        "",
        *_crosscheck(results),
        "",
        "## Limitations",
        "",
        "- Simulation only: the plant is the simulator's 6-DOF model of the vehicle file; no pool data.",
        "- The batch samples sensors on the control-tick grid (the simulator interpolates between physics steps) and "
        "has no safety supervisor; the cross-check above shows how close it comes to the station loop.",
        "- Gains come from one seeded random search per controller and axis; another seed or budget can reorder close "
        "results, and the search box limits some gains (factors at 1/10 or 10 in figures/tuning.json).",
        "- The paper gives no gains, membership shapes or vehicle data; every such number is ours "
        "(configs/controllers, station/control/fuzzy.py).",
        "- Reference shaping: the missions' own [shaping] limits; rise and settling times include the reference's travel.",
        "",
    ]
    return "\n".join(lines)


def write_page(results: Results) -> Path:
    path = results.config.docs / "results.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(results))
    return path


def describe(results: Results) -> dict[str, Any]:
    """Verdict words per mission, scenario and opponent (for tests and scripts)."""
    return {
        name: {s: {o: {k: v.word for k, v in verdicts(pair[s], o).items()} for o in ("smc", "pid")} for s in pair}
        for name, pair in results.comparisons.items()
    }
