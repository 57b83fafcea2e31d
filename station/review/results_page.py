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
from station.review.results_model import COMMAND, CROSSCHECK_MISSION, DEADBAND_VEHICLES, Results
from station.review.verdict import ABS_TOL, Verdict, paired_verdict

AXIS_KEYS = ("iae", "overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error", "effort")
RUN_KEYS = ("chatter_tv_per_s", "chatter_free_tv_per_s", "neutral_crossings_max_per_s", "chatter_hf_share", "saturation_fraction")
LABELS = {
    "iae": "IAE",
    "overshoot_pct": "overshoot (%)",
    "rise_time_s": "rise time (s)",
    "settling_time_s": "2 % settling (s)",
    "steady_state_error": "steady-state error",
    "effort": "effort (int F^2)",
    "chatter_tv_per_s": "command TV (1/s)",
    "chatter_free_tv_per_s": "dead-band-free TV (1/s)",
    "neutral_crossings_max_per_s": "neutral flips, worst thruster (1/s)",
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
    spread = s.get("spread", {})
    box = f"[1/{s['range_factor']:g}, {s['range_factor']:g}]"
    per_gain = s["random_per_gain"] + s["refine_per_gain"]
    budget = ", ".join(f"{k} {v}" for k, v in t["budget_per_axis"].items())
    corners = bool(s.get("corners"))
    worst = float(s.get("worst_weight", 0.0)) if corners or s.get("worst_weight") else 0.0
    scored = f"the same {s['vehicles']} random vehicles of the ensemble"
    if corners:
        scored += (
            " and that axis's corner vehicles of it (station/review/ensemble.py `corners`: for the tuned axis and "
            "each axis following it, its damping at the low end with every other DOF as filed, mass and added mass "
            "at either end, no current or the largest along that axis; then every damping low with mass at either "
            "end and the largest current across the north leg, and every damping high with mass low; no extra "
            "latency on the corners)"
        )
    cost = (
        f"cost J = the mean over them plus {worst:g} x the worst of them" if worst else "cost J = the mean over them"
    ) + (
        f" of IAE / |step| + {s['chatter_weight_s2']:g} s^2 x dead-band-free command TV per second + "
        f"{s['limit_cycle_weight_s']:g} s x peak-to-peak / limit-cycle bound"
        + (" (the largest over surge, sway, heave and yaw)" if s.get("cycle_all_axes") else "")
        + ", 100 s for a vehicle that diverged"
        + (f" or tipped beyond {s['tip_limit_deg']:g} deg of roll or pitch" if s.get("tip_limit_deg") is not None else "")
    )
    lines = [
        f"Seeded search (seed {s['seed']}), the same for every controller and the same budget per tuned gain: per axis "
        f"the starting gains plus {per_gain} candidates per tuned gain ({s['random_per_gain']} log-uniform in {box} "
        f"times each starting gain, {s['refine_per_gain']} log-normal around the best, spread {s['refine_spread']:g}; "
        f"{budget} candidates per axis), then up to {s['max_widenings']} widening rounds of {s['refine_per_gain']} per "
        "gain while a gain of the best candidate sits on its box's edge (that side of the box widened by the same "
        f"factor). Every candidate flies {scored}; the random ones: damping x"
        f"{1 - spread.get('damping', 0):g}..{1 + spread.get('damping', 0):g}, mass x{1 - spread.get('mass', 0):g}.."
        f"{1 + spread.get('mass', 0):g}, added mass x{1 - spread.get('added_mass', 0):g}..{1 + spread.get('added_mass', 0):g}, "
        f"current 0..{spread.get('current_m_s', 0):g} m/s from any direction, own sensor noise"
        + (
            f", measurement latency 0..{spread['latency_s']:g} s on top of the sensors' own (what the controller sees "
            "arrives that much later, as the station's latency fault: gains tuned without it limit-cycled yaw at "
            "0.15 s, tests/station/test_incidents.py)"
            if spread.get("latency_s")
            else ""
        )
        + f"; the station's model the nominal file; {cost}; each axis on its own mission (surge: paper_northbound, "
        "heave: depth_step, yaw: paper_yaw; sway flies surge's candidates, holding station, during the surge search). "
        "The winners are the shipped `configs/controllers/<kind>.toml` (one set). Procedure: `station/review/tuning.py` "
        "(`tune_ensemble`); record: [figures/tuning.json](figures/tuning.json)"
        + (f"; it took {_duration(t['wall_s'])} on this shared machine (2 cores, 4 helpers' jobs)" if "wall_s" in t else "")
        + ".",
    ]
    limit = s.get("horizontal_force_limit_n")
    if limit is not None and any("surge" in d["axes"] and not d["axes"]["surge"].get("kept") for d in t["controllers"].values()):
        lines[-1] += (
            f" Before the surge search the procedure sets every controller's surge and sway force limit to {limit:g} N "
            "(the earlier files had 90 N; a limit is structure, the same for every controller, not a searched gain): "
            "on the vehicles of the earlier 1,000-vehicle Monte Carlo that tipped over on paper_northbound (surge "
            "damping x0.5..0.6), 90 N of surge drove the hull to the speed at which it pitched over, and 70 N held "
            "every one of them without a divergence (measured with the gains of a first robust re-tune; "
            "station/review/tuning.py's docstring has the numbers)."
        )
    kept = list(dict.fromkeys(a for doc in t["controllers"].values() for a, e in doc["axes"].items() if e.get("kept")))
    if kept:
        prev = t.get("previous_settings", {})
        tuned = ", ".join(t.get("tuned_axes", ()))
        lines += [
            "",
            f"**Only {tuned} re-tuned by this procedure** (sway following surge); {', '.join(kept)} keep the gains of "
            f"the earlier tuning, marked kept in the table: the same search and budget, but over "
            f"{prev.get('vehicles', '?')} random vehicles only, the mean cost, no corners, the limit cycle of the tuned "
            "axis alone. Why: the 1,000-vehicle Monte Carlo of those earlier gains (this page at c8dc707) failed "
            "(diverged or limit-cycled) only on paper_northbound, every failed run on a vehicle whose surge or sway "
            "damping was at most x0.66 of the file's; paper_yaw and depth_step had no failed run, so their axes were "
            "kept to fit the session's time.",
        ]
    lines += [
        "",
        "| controller | axis | mission | J start | J tuned | vehicles (corners) | worst vehicle's J (which) | candidates "
        "| widenings | on the box edge | tuned gains |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for kind, doc in t["controllers"].items():
        for axis, a in doc["axes"].items():
            gains = ", ".join(f"{k} {v:.3g}" for k, v in a["gains"].items())
            costs = f"{a['shipped_cost']:.4g} | {a['tuned_cost']:.4g}"
            edge = ", ".join(a.get("on_edge", ())) or "none"
            if a.get("kept"):
                flown = f"kept: {a.get('settings', {}).get('vehicles', '?')} (0)"
                worst_cell = "- (mean cost)"
            else:
                flown = f"{a.get('vehicles', '?')} ({len(a.get('corners', ()))})"
                worst_cell = f"{a['worst_cost']:.4g} ({a.get('worst_vehicle', '')})" if "worst_cost" in a else "-"
            lines.append(
                f"| {kind} | {axis} | {a['mission']} | {costs} | {flown} | {worst_cell} | {a['evaluations']} "
                f"| {a.get('widenings', 0)} | {edge} | {gains} |"
            )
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
        f"Monte Carlo, {runs:,} vehicles (median [p95]):",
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


ATTITUDE_NAMES = ("roll", "pitch")


def _p95(v: np.ndarray) -> float:
    finite = v[np.isfinite(v)]
    return float(np.percentile(finite, 95)) if finite.size else math.nan


def _own_p95(o: ControllerOutcome, axis: int) -> float:
    """p95 steady-state error of the estimate against the reference (NaN when not recorded)."""
    return math.nan if o.estimate_steady_state is None else _p95(np.atleast_2d(o.estimate_steady_state)[:, axis])


def _window_s(results: Results) -> float:
    """The steady-state window (s) the Monte Carlo was judged over."""
    return float(next(iter(results.comparisons.values()))["monte_carlo"].settings.metrics.steady_window_s)


def _every_axis(results: Results) -> list[str]:
    """FSMC against SMC and PID on IAE of every axis (Monte Carlo, paired), with each
    controller's p95 steady-state error and limit-cycle peak-to-peak, and roll/pitch."""
    lines = [
        "Every controlled axis, not only the stepped one (Monte Carlo, paired; p95 over the vehicles). Steady-state "
        f"error and peak-to-peak are over the last {_window_s(results):g} s; heading in degrees. Steady state is of the true position; "
        "'of the estimate' is the same error of what the controller saw (the true error adds the estimator's drift, "
        "which no controller can see).",
        "",
        "| mission | axis | IAE FSMC vs SMC | IAE FSMC vs PID | steady-state p95 fsmc / smc / pid "
        "| of the estimate (controller's own) p95 fsmc / smc / pid | peak-to-peak p95 fsmc / smc / pid |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, pair in results.comparisons.items():
        mc = pair["monte_carlo"]
        by = {o.spec.label: o for o in mc.outcomes}
        for axis, axis_name in enumerate(AXES):
            scale = math.degrees(1.0) if axis == 3 else 1.0
            unit = "deg" if axis == 3 else "m"
            cells = []
            for other in ("smc", "pid"):
                v = paired_verdict(values(by["fsmc"], "iae", axis), values(by[other], "iae", axis), ABS_TOL.get("iae", 0.0))
                cells.append(v.text())
            ss = " / ".join(_fmt(scale * _p95(values(by[k], "steady_state_error", axis))) for k in ("fsmc", "smc", "pid"))
            p2p = " / ".join(_fmt(scale * _p95(values(by[k], "limit_cycle_p2p", axis))) for k in ("fsmc", "smc", "pid"))
            own = " / ".join(_fmt(scale * _own_p95(by[k], axis)) for k in ("fsmc", "smc", "pid"))
            lines.append(f"| {name} | {axis_name} | {cells[0]} | {cells[1]} | {ss} {unit} | {own} {unit} | {p2p} {unit} |")
        for i, att in enumerate(ATTITUDE_NAMES):
            worst = []
            for k in ("fsmc", "smc", "pid"):
                a = by[k].evaluation.attitude
                worst.append(_fmt(math.degrees(_p95(np.atleast_2d(a["max_abs"])[:, i]))) if a else "-")
            lines.append(f"| {name} | {att} (largest, p95) | | | {' / '.join(worst)} deg | | |")
    return lines


def _counts(result: CompareResult, label: str) -> tuple[int, int]:
    o = next(o for o in result.outcomes if o.spec.label == label)
    ev = o.evaluation
    return int(np.sum(np.atleast_1d(ev.run["diverged"]) > 0)), int(np.sum(np.atleast_1d(ev.run["limit_cycle"]) > 0))


def _steady_state_note(results: Results) -> list[str]:
    """Where the true steady state misses its bound, how much of it the controller could see."""
    missed = _missed_steady_state(results)
    if not missed:
        return []
    parts = []
    for (name, axis), by in missed.items():
        cells = ", ".join(f"{k} {100 * t:.2g} cm true / {100 * o:.2g} cm on the estimate" for k, (t, o) in by.items())
        parts.append(f"{name} {axis} ({cells})")
    drift = []
    for name in sorted({n for n, _ in missed}):
        mc = results.comparisons[name]["monte_carlo"]
        drift.append(
            f"{name}: "
            + ", ".join(f"{o.spec.label} {100 * _p95(o.final_estimate_error_m):.2g} cm" for o in mc.outcomes)
        )
    lines = [
        "",
        "Steady state, where the true error misses 2 cm at p95: " + "; ".join(parts) + ". Estimator drift at the end "
        "(true against dead-reckoned horizontal position, p95): " + "; ".join(drift) + ".",
    ]
    theirs = [
        f"{k} on {name} {axis}" for (name, axis), by in missed.items() for k, (_, o) in by.items() if math.isfinite(o) and o <= 0.02
    ]
    if theirs:
        lines[-1] += (
            f" Of these {sum(len(by) for by in missed.values())} misses, {len(theirs)} have the controller's own error "
            "(the estimate against the reference) within 2 cm at p95, so the rest of the miss is the estimator's drift, which no "
            "controller can see: " + ", ".join(theirs) + "."
        )
    dive = [by for (name, axis), by in missed.items() if name == "depth_step" and axis in ("surge", "sway")]
    if dive and all(math.isfinite(o) and o < t / 2 for by in dive for t, o in by.values()):
        within = all(o <= 0.02 for by in dive for _, o in by.values())
        lines[-1] += (
            " On depth_step's surge and sway the controllers' own error (the estimate against the reference) is "
            + ("within 2 cm: the miss there is the estimate's, not the control law's. " if within else
               "under half the true error: most of the miss there is the estimate's, not the control law's. ")
            + "depth_step starts at the surface, above the DVL's minimum depth (no bottom lock), so the "
            "estimator holds north/east still (station/estimator.py: no dead reckoning while the DVL is stale) while "
            "the current carries the vehicle, for the first few seconds of the dive; once the DVL locks, dead "
            "reckoning goes on from the held position and nothing on the vehicle (no absolute position fix) can see "
            "the offset. The dead reckoning turns the DVL's body-frame (u, v, w) into north/east by the measured "
            "roll, pitch and heading (station/estimator.py body_to_horizontal), so the dive's roll and pitch do not "
            "fold the descent rate into the horizontal; what is left is the held start and the DVL's own noise and "
            "bias. No control law can reach 2 cm on these axes with these sensors; what would is an absolute fix "
            "(USBL, or GPS at the surface) or starting the mission below the DVL's minimum depth."
        )
    return lines


def _missed_steady_state(results: Results) -> dict[tuple[str, str], dict[str, tuple[float, float]]]:
    missed: dict[tuple[str, str], dict[str, tuple[float, float]]] = {}
    for name, pair in results.comparisons.items():
        for o in pair["monte_carlo"].outcomes:
            for axis in range(3):  # position axes; heading's own bound is 1 deg and is stated in the table
                p95 = _p95(values(o, "steady_state_error", axis))
                own = _own_p95(o, axis)
                if p95 > 0.02:
                    missed.setdefault((name, AXES[axis]), {})[o.spec.label] = (p95, own)
    return missed


def _targets(results: Results) -> list[str]:
    """Issue 11's numbers, each reached or not, from the Monte Carlo."""
    runs = results.config.runs
    lines = [
        f"Issue 11 asks these of a 1,000-vehicle Monte Carlo over the ensemble; this page flies **{runs:,}** vehicles "
        "per controller and mission"
        + (" (the machine is shared: see Setup)" if runs < 1000 else "")
        + ". Each line says whether it is reached here.",
        "",
        "| target | fsmc | smc | pid |",
        "|---|---|---|---|",
    ]
    cells = {}
    for k in ("fsmc", "smc", "pid"):
        div = lc = 0
        for pair in results.comparisons.values():
            d, c = _counts(pair["monte_carlo"], k)
            div, lc = div + d, lc + c
        cells[k] = (
            f"{'reached' if div == 0 and lc == 0 else 'NOT reached'}: {div} diverged, {lc} limit-cycling "
            f"of {runs * len(results.comparisons)}"
        )
    first_mc = next(iter(results.comparisons.values()))["monte_carlo"]
    lines.append(
        f"| no divergence, no limit cycle above {_bound_text(first_mc)} (all missions) | "
        + " | ".join(cells[k] for k in ("fsmc", "smc", "pid"))
        + " |"
    )
    # steady state on the held axes at p95 (the ensemble's currents reach 0.25 m/s)
    ss_cells = {}
    for k in ("fsmc", "smc", "pid"):
        worst_pos = worst_yaw = 0.0
        own_pos = own_yaw = 0.0
        where = ""
        for name, pair in results.comparisons.items():
            o = next(o for o in pair["monte_carlo"].outcomes if o.spec.label == k)
            for axis in range(4):
                p95 = _p95(values(o, "steady_state_error", axis))
                own = _own_p95(o, axis)
                if axis == 3:
                    worst_yaw = max(worst_yaw, math.degrees(p95))
                    own_yaw = max(own_yaw, math.degrees(own)) if math.isfinite(own) else own_yaw
                else:
                    if p95 > worst_pos:
                        worst_pos, where = p95, f"{name} {AXES[axis]}"
                    own_pos = max(own_pos, own) if math.isfinite(own) else own_pos
        ok = worst_pos <= 0.02 and worst_yaw <= 1.0
        ss_cells[k] = (
            f"{'reached' if ok else 'NOT reached'}: worst p95 {100 * worst_pos:.2g} cm"
            + (f" ({where})" if not ok and where else "")
            + f", {worst_yaw:.2g} deg; estimate against reference (the controller's own error) worst p95 "
            f"{100 * own_pos:.2g} cm, {own_yaw:.2g} deg"
        )
    lines.append(
        "| steady state within 2 cm and 1 deg at p95 (every axis, every mission; currents up to the ensemble's) | "
        + " | ".join(ss_cells[k] for k in ("fsmc", "smc", "pid"))
        + " |"
    )
    iae_lines = []
    chatter_lines = []
    for name, pair in results.comparisons.items():
        mc = pair["monte_carlo"]
        by = {o.spec.label: o for o in mc.outcomes}
        for axis, axis_name in enumerate(AXES):
            vs = paired_verdict(values(by["fsmc"], "iae", axis), values(by["smc"], "iae", axis), ABS_TOL.get("iae", 0.0))
            vp = paired_verdict(values(by["fsmc"], "iae", axis), values(by["pid"], "iae", axis), ABS_TOL.get("iae", 0.0))
            if vs.word == "worse" or vp.word != "better":
                iae_lines.append(f"{name} {axis_name} (vs SMC {vs.word}, vs PID {vp.word})")
        for other in ("smc", "pid"):
            v = paired_verdict(values(by["fsmc"], "chatter_free_tv_per_s", 0), values(by[other], "chatter_free_tv_per_s", 0), 0.005)
            if v.word != "better":
                chatter_lines.append(f"{name} vs {other.upper()} ({v.text()})")
    lines.append(
        "| FSMC at least equal to SMC and better than PID on IAE of every axis | "
        + ("reached" if not iae_lines else "NOT reached: " + "; ".join(iae_lines))
        + " | | |"
    )
    lines.append(
        "| FSMC lower than both on dead-band-free chattering | "
        + ("reached" if not chatter_lines else "NOT reached: " + "; ".join(chatter_lines))
        + " | | |"
    )
    return lines


def _brief_row(o: ControllerOutcome, stepped: int) -> str:
    ev = o.evaluation

    def one(key: str, axis: int, scale: float = 1.0) -> str:
        return _fmt(scale * float(np.atleast_1d(ev.axes[key][..., axis])[0]))

    ss = ", ".join(one("steady_state_error", a, math.degrees(1.0) if a == 3 else 1.0) for a in range(4))
    p2p = ", ".join(one("limit_cycle_p2p", a, math.degrees(1.0) if a == 3 else 1.0) for a in range(4))
    worst_heading = one("max_abs_error", 3, math.degrees(1.0))
    run = ev.run
    flags = []
    if float(np.atleast_1d(run["diverged"])[0]) > 0:
        flags.append("diverged")
    if float(np.atleast_1d(run["limit_cycle"])[0]) > 0:
        flags.append("limit cycle")
    att = ev.attitude
    tilt = _fmt(math.degrees(float(np.max(np.atleast_2d(att["max_abs"])[0])))) if att else "-"
    return (
        f"| {o.spec.label} | {one('iae', stepped)} | {ss} | {p2p} | {worst_heading} | {tilt} | "
        f"{_fmt(float(np.atleast_1d(run['chatter_free_tv_per_s'])[0]))} | {', '.join(flags) or 'ok'} |"
    )


def _brief_head(result: CompareResult) -> list[str]:
    return [
        "| controller | IAE stepped axis | steady-state error surge, sway, heave (m), yaw (deg) | peak-to-peak last "
        f"{result.settings.metrics.steady_window_s:g} s (same units) | worst heading error (deg) | worst roll/pitch (deg) "
        "| dead-band-free TV (1/s) | verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]


def _off_design(results: Results) -> list[str]:
    if not results.off_design:
        return ["(skipped)"]
    damping, mass, current = results.config.off_design
    lines = [
        f"The simulated vehicle has damping x{damping:g} and mass x{mass:g} (inertia; added mass as filed) and flies in a "
        f"{current:g} m/s current flowing east (across the north leg); the station's model and gains are the nominal "
        "file's and the shipped files'. One vehicle, seed as the nominal runs "
        "([figures/off_design](figures/off_design)).",
        "",
    ]
    for name, result in results.off_design.items():
        lines += [f"**{name}**", "", *_brief_head(result)]
        axis = stepped_axis(result)
        lines += [_brief_row(o, axis) for o in result.outcomes]
        lines.append("")
    return lines


def _alternatives(results: Results) -> list[str]:
    if not results.alternatives:
        return ["(skipped)"]
    lines = [
        "The shipped gains on the other vehicle files, the station's model and the simulator both that file "
        "(nominal vehicle, no current; [figures/vehicles](figures/vehicles)). Issue 11 found both losing about 90 "
        "degrees of heading on paper_northbound; the cause was the Munk moment, which the nominal model now carries "
        "(station/control/model.py). Pitch authority, from each file (station/review/pitch.py):",
        "",
    ]
    from station.config.vehicle import load_vehicle
    from station.paths import shipped
    from station.review.pitch import pitch_authority

    for vehicle in results.alternatives:
        params = load_vehicle(shipped("vehicles", vehicle)).to_params()
        lines.append(f"- {pitch_authority(params).describe(vehicle)}")
    lines += [
        "",
        "So a vehicle without pitch authority pitches over on paper_northbound's 1 m/s north step whatever the law "
        "(the leveller's pitch moment has no thrusters to act through): it is the vehicle file's geometry and "
        "hydrodynamics (thrusters below the centre, BG 2 cm, |Z_wdot| > |X_udot|) and its rank-5 allocation, not the "
        "leveller or the allocator. The station cannot fix it in a 4-DOF law; what it can do is fly slower, so such a "
        "vehicle also flies the same step with the north/east reference limited to 0.6 u_crit (below).",
        "",
    ]
    for vehicle, by_mission in results.alternatives.items():
        for name, result in by_mission.items():
            lines += [f"**{vehicle}, {name}**", "", *_brief_head(result)]
            axis = stepped_axis(result)
            lines += [_brief_row(o, axis) for o in result.outcomes]
            lines.append("")
    return lines


def _fixed_k(results: Results) -> list[str]:
    if not results.fixed_k:
        return ["(skipped)"]
    runs = results.config.fixed_k_runs
    lines = [
        "The shipped FSMC against the same surface, reaching rate, boundary layer and integral with k fixed at "
        f"sqrt(k_min k_max) per axis (`fixed-k`), Monte Carlo over {runs} ensemble vehicles, paired "
        "([figures/fixed_k](figures/fixed_k)). Does the adaptation earn its place?",
        "",
        "| mission | IAE (stepped axis) | steady-state error | overshoot (%) | dead-band-free TV (1/s) |",
        "|---|---|---|---|---|",
    ]
    for name, result in results.fixed_k.items():
        axis = stepped_axis(result)
        by = {o.spec.label: o for o in result.outcomes}
        cells = []
        for key in ("iae", "steady_state_error", "overshoot_pct", "chatter_free_tv_per_s"):
            cells.append(
                paired_verdict(values(by["fsmc"], key, axis), values(by["fixed-k"], key, axis), ABS_TOL.get(key, 0.005)).text()
            )
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Verdict words are FSMC's (better: the adapter helps)."]
    fsmc = next((sp for sp in results.specs if sp.label == "fsmc"), None)
    if fsmc is not None:
        data = fsmc.config.model_dump(mode="json")
        ranges = {ax: data[ax]["k_max"] / data[ax]["k_min"] for ax in AXES if "k_max" in data.get(ax, {})}
        narrow = [ax for ax, r in ranges.items() if r < 1.5]
        text = (
            "Adaptation range of the shipped FSMC, k_max / k_min: "
            + ", ".join(f"{ax} {r:.3g}" for ax, r in ranges.items())
            + "."
        )
        if narrow:
            text += (
                f" On {' and '.join(narrow)} the range is under 1.5: the tuning chose what is in effect a fixed k there, "
                "so the fuzzy rules do not earn their place there (a verdict on such a mission is the surface's, "
                "not the adapter's); they are judged on the axes with a wide range."
            )
        lines += ["", text]
    return lines


DOF_INDEX = {"surge": 0, "sway": 1, "heave": 2, "yaw": 5}


def _limits(result: CompareResult) -> np.ndarray:
    """The limit-cycle bound per axis (m, m, m, rad) the comparison was judged with."""
    return np.asarray(result.settings.metrics.limit_cycle_limit, dtype=float)


def _bound_text(result: CompareResult) -> str:
    """The limit-cycle bound as the page words it ("5 cm / 2 deg"), from the settings."""
    lim = _limits(result)
    cm = sorted({f"{100.0 * x:g}" for x in lim[:3]})
    return f"{'/'.join(cm)} cm / {math.degrees(lim[3]):g} deg"


def _shape(swings: np.ndarray | None, i: int, flagged: list[int]) -> str:
    """'oscillating' when the error swings across its window's mean at least twice on a flagged
    axis, 'creeping' when it goes one way (station.review.metrics.swings), '-' if not recorded."""
    if swings is None or not flagged:
        return "-"
    return "oscillating" if float(np.max(np.atleast_2d(swings)[i, flagged])) >= 2.0 else "creeping"


def _failures(results: Results) -> list[str]:
    """Every diverged or limit-cycling Monte Carlo run: which vehicle (its row of the flown
    draw, with the numbers it was drawn with, kept in the result), which axis, how, and whether
    the flagged error oscillates or creeps."""
    rows = []
    worst_scale: list[float] = []  # each failed run's lower of surge and sway damping, as drawn
    worst_axes: list[str] = []  # its mission
    horizontal: np.ndarray | None = None  # every drawn vehicle's lower of surge and sway damping
    tipped = 0
    worst_ratio = 0.0  # the largest peak-to-peak / bound of a limit-cycling run (inf once one diverged)
    per: dict[str, int] = {sp.label: 0 for sp in results.specs}  # flagged runs per controller
    shapes: dict[str, dict[str, int]] = {sp.label: {} for sp in results.specs}  # controller -> shape -> count
    window_s = runs = seed = None
    first = None
    for name, pair in results.comparisons.items():
        mc = pair["monte_carlo"]
        first = first or mc
        window_s, runs, seed = mc.settings.metrics.steady_window_s, mc.settings.runs, mc.settings.seed
        drawn = getattr(mc, "drawn", None)
        limits = _limits(mc)
        for o in mc.outcomes:
            ev = o.evaluation
            bad = np.nonzero((np.atleast_1d(ev.run["diverged"]) > 0) | (np.atleast_1d(ev.run["limit_cycle"]) > 0))[0]
            p2p = np.atleast_2d(ev.axes["limit_cycle_p2p"])
            swings = getattr(o, "limit_cycle_swings", None)
            for i in bad:
                word = "diverged" if ev.run["diverged"][i] > 0 else "limit cycle"
                worst_ratio = max(worst_ratio, float(np.max(p2p[i] / limits)) if word == "limit cycle" else math.inf)
                flagged = [a for a in range(4) if p2p[i, a] > limits[a]]
                shape = "-" if word == "diverged" else _shape(swings, int(i), flagged)
                per[o.spec.label] = per.get(o.spec.label, 0) + 1
                tally = shapes.setdefault(o.spec.label, {})
                tally[shape] = tally.get(shape, 0) + 1
                beyond = ", ".join(
                    f"{AXES[a]} {_fmt(p2p[i, a] * (math.degrees(1.0) if a == 3 else 1.0))} {UNITS[a] if a != 3 else 'deg'}"
                    for a in flagged
                )
                att = ev.attitude.get("max_abs") if ev.attitude else None
                if att is not None and np.atleast_2d(att).shape[0] != p2p.shape[0]:
                    att = None  # not one row per vehicle: not shown
                worst_att = "-" if att is None else " / ".join(f"{math.degrees(x):.0f}" for x in np.atleast_2d(att)[i])
                if att is not None and math.degrees(float(np.max(np.atleast_2d(att)[i]))) > 45.0:
                    tipped += 1
                vehicle_cells = "- | - | -"
                if drawn is not None:
                    row = drawn[i]
                    worst_scale.append(min(row[0], row[1]))
                    worst_axes.append(name)
                    if horizontal is None:
                        horizontal = np.minimum(drawn[:, 0], drawn[:, 1])
                    speed = math.hypot(row[5], row[6])
                    towards = math.degrees(math.atan2(row[6], row[5])) % 360.0
                    vehicle_cells = (
                        ", ".join(f"{x:.2f}" for x in row[:4])
                        + f" | {row[4]:.2f}"
                        + f" | {speed:.2f} towards {towards:.0f}"
                    )
                rows.append(
                    f"| {name} | {o.spec.label} | {int(i)} | {word} | {shape} | {beyond or '-'} | {vehicle_cells} | {worst_att} |"
                )
    if not rows or first is None:
        return ["No Monte Carlo run diverged or limit-cycled."]
    lines = [
        f"Every Monte Carlo run that diverged or limit-cycled (peak-to-peak over the last {window_s:g} s beyond "
        f"{_bound_text(first)}), with its vehicle as the ensemble drew it and the flight kept it (damping and mass as "
        "multiples of the file's; the current in m/s and the compass direction it flows towards). The vehicle is "
        f"its row of the {runs:,}-vehicle draw of seed {seed} (station.review.ensemble.ensemble_cases: a vehicle's "
        "draw depends on the count as well as the seed; a row flies the same alone or in the batch). Shape: "
        "*oscillating* when the error on a flagged axis swings across its mean over the window at least twice "
        "(beyond a quarter of its peak-to-peak either side), *creeping* when it goes one way, a slow return that the "
        "peak-to-peak counts as well (station.review.metrics.swings):",
        "",
        "| mission | controller | vehicle | verdict | shape | axes beyond the bound (peak-to-peak) | damping surge, sway, "
        "heave, yaw | mass | current | largest roll / pitch (deg) |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    summary = "; ".join(
        f"{label} {n}" + (
            " (" + ", ".join(f"{c} {k}" for k, c in sorted(shapes[label].items()) if k != "-") + ")"
            if any(k != "-" for k in shapes.get(label, {})) else ""
        )
        for label, n in per.items()
    )
    lines += ["", f"Runs per controller: {summary}."]
    if worst_scale and horizontal is not None:
        top = max(worst_scale)
        share = int(np.sum(horizontal <= top + 1e-12))
        counted = ", ".join(f"{worst_axes.count(n)} on {n}" for n in results.comparisons if worst_axes.count(n))
        lines += [
            "",
            f"Of these {len(rows)} runs ({counted}), every one flies a vehicle whose surge or sway damping is at most "
            f"x{top:.2f} of the file's ({share} of the {horizontal.size:,} drawn vehicles are); {tipped} rolled or "
            "pitched beyond 45 deg.",
        ]
        if worst_ratio < 2.0:
            lines[-1] += (
                f" None diverged, and none is beyond {worst_ratio:.2f} x its bound: the peak-to-peak over the last "
                f"{window_s:g} s just over the bound, not a saturated cycle of issue 11's kind."
            )
        elif top < 0.7:
            lines[-1] += (
                " This is issue 11's mechanism at the ensemble's low-damping end: the sliding laws' model term "
                "(equation 21's alpha) and PID's model feed-forward cancel the file's drag; a hull with much less of "
                "it gets the difference as negative damping, growing with speed, and the axis saturates at its force "
                "limit and cycles"
                + ("; a cycle that grows into pitch or roll tips the vehicle over and the run diverges." if tipped else ".")
            )
            gains = {sp.label: sp.config.model_dump(mode="json").get("surge", {}) for sp in results.specs}
            fsmc, smc = gains.get("fsmc", {}), gains.get("smc", {})
            if "k_max" in fsmc and "k" in smc:
                narrow = " (its adaptation range narrow)" if fsmc["k_max"] < 1.5 * fsmc["k_min"] else ""
                lines[-1] += (
                    f" The shipped surge reaching gains: FSMC k {fsmc['k_min']:.3g}..{fsmc['k_max']:.3g}{narrow}, "
                    f"SMC a fixed k {smc['k']:.3g}."
                )
    return lines


def _deadband_vehicles(results: Results) -> int:
    """The dead-band study's vehicle count, as flown (rows kept before it was recorded: the constant)."""
    return int(results.deadband[0].get("vehicles", DEADBAND_VEHICLES)) if results.deadband else DEADBAND_VEHICLES


def _deadband(results: Results) -> list[str]:
    rows = results.deadband
    if not rows:
        return ["(skipped)"]
    lines = [
        f"Holding depth after depth_step's dive (window from 20 s) in a 0.1 m/s current, {_deadband_vehicles(results)} "
        "nominal vehicles with their "
        "own sensor noise, for each controller: no dead-band handling, the thruster map's branch hysteresis alone, "
        "the bias with a hysteresis band, and the shipped setting (the allocator's null-space bias alone; the band is "
        "off by default because it broke the heading hold against the simulated ArduSub in passthrough, see "
        "station/thruster_map.py) ([figures/deadband.json](figures/deadband.json)). Issue 11: no neutral flip faster "
        "than 1 Hz while holding.",
        "",
        "| controller | null-space bias (N) | hysteresis (N) | neutral flips, worst thruster (1/s) | command TV (1/s) "
        "| of it across the dead band | dead-band-free | depth IAE (m s) | heading IAE (rad s) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mark = " (shipped)" if r["shipped"] else ""
        lines.append(
            f"| {r['controller']}{mark} | {r['null_bias_n']:g} | {r['hysteresis_n']:g} | {_fmt(r['crossings_max_per_s'])} | "
            f"{_fmt(r['chatter_tv_per_s'])} | {_fmt(r['chatter_deadband_tv_per_s'])} | {_fmt(r['chatter_free_tv_per_s'])} | "
            f"{_fmt(r['depth_iae'])} | {_fmt(r['heading_iae'])} |"
        )
    return lines


def _observer(results: Results) -> list[str]:
    doc = results.observer
    if not doc:
        return ["(skipped)"]
    from station.review.observer import choice

    chosen = choice(doc)
    lines = [
        "Issue 11 left the integral action's form to measurement: an integral sliding surface (the shipped PI "
        "reaching law, ki tuned over the ensemble) or a disturbance observer (a first-order nominal-model observer "
        "per axis, `dob_bandwidth_rad_s`, station/control/smc.py). Each shipped sliding-mode file flies as it is and with "
        "ki = 0 and the observer on every axis; the observer's bandwidth is the best of "
        + ", ".join(f"{float(b):g}" for b in next(iter(doc["controllers"].values()))["bandwidth_costs"])
        + " rad/s on the tuning's ensemble and cost (a smaller search than ki had). Judged on "
        f"{doc['runs']} ensemble vehicles per mission (paired), the nominal vehicle holding station on "
        f"paper_northbound in a {doc['current_m_s']:g} m/s current from {doc['directions']} directions, and the "
        "nominal vehicle with damping x0.5 ([figures/observer.json](figures/observer.json)). Words are the "
        "observer's against the integral.",
        "",
        "| controller | bandwidth (rad/s) | IAE, stepped axis (every mission) | dead-band-free TV | steady state in "
        f"{doc['current_m_s']:g} m/s | damping x0.5 | measured choice |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, c in chosen.items():
        w, d = c["words"], c["details"]
        iae = "; ".join(f"{k.split(' ', 1)[1]} {v}" for k, v in d.items() if k.startswith("iae "))
        tv = "; ".join(f"{k.split(' ', 1)[1]} {v}" for k, v in d.items() if k.startswith("chatter_free_tv_per_s "))
        lines.append(
            f"| {label} | {c['bandwidth_rad_s']:g} | {w['iae']}: {iae} | {w['chatter_free_tv_per_s']}: {tv} | "
            f"{w.get('current', '-')}: {d.get('current', '-')} | {w['soft']}: {d['soft']} | **{c['choice']}** |"
        )
    kept = {c["choice"] for c in chosen.values()}
    if kept == {"integral"}:
        lines += ["", "Measured choice: the **integral sliding surface** stays the shipped integral action (the "
                  "observer is worse on at least one criterion above, or better on none)."]
    elif kept == {"observer"}:
        lines += ["", "Measured choice: the **disturbance observer** is not worse on any criterion and better on "
                  "one or more; the shipped files still carry the tuned integral (switching needs a re-tune with "
                  "the observer's bandwidth among the tuned gains)."]
    else:
        lines += ["", "Measured choice differs by controller (table); the shipped files keep the tuned integral."]
    return lines


WALL_SECTIONS = (
    ("nominal", "nominal runs"),
    ("monte_carlo", "Monte Carlo"),
    ("chattering", "sgn(s) study"),
    ("crosscheck", "station-loop cross-check"),
    ("off_design", "off-design"),
    ("vehicles", "other vehicle files"),
    ("fixed_k", "fuzzy against fixed k"),
    ("deadband", "dead band"),
    ("observer", "observer study"),
)


def _budget(results: Results, mc_wall: float) -> list[str]:
    """The vehicle count of each part of the page, and where the generator's time went."""
    cfg = results.config
    counts = (
        f"the Monte Carlo flies **{cfg.runs:,} vehicles** per controller and mission; the fuzzy-against-fixed-k "
        f"study {cfg.fixed_k_runs:,}, the observer study {cfg.observer_runs:,}, the dead-band study "
        f"{_deadband_vehicles(results)}; the nominal, "
        "off-design and other-vehicle runs one vehicle each"
    )
    if cfg.runs >= 1000:
        head = f"**Vehicle counts:** {counts} (issue 11 asks for 1,000 in the Monte Carlo)."
    else:
        head = (
            f"**Reduced budget: {cfg.runs:,} vehicles, not 1,000.** Issue 11 asks for a Monte Carlo of 1,000 "
            f"vehicles; this machine has 2 cores shared by 4 helpers' jobs, so {counts}, and the tuning flew the "
            "budget stated under Tuning. At this run's measured rate the Monte Carlo alone would take "
            f"{_duration(mc_wall * 1000 / max(cfg.runs, 1))} at 1,000 vehicles. Medians are stable at this size; "
            "p95 values and counts of rare failures are less so."
        )
    split = [f"{label} {_duration(results.wall_s[key])}" for key, label in WALL_SECTIONS if key in results.wall_s]
    if not split:
        return [head]
    return [head, "", f"Where this run's time went (wall, shared machine): {', '.join(split)}."]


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
        f"Generated by `{COMMAND}` from a checkout ({_duration(results.wall_s.get('total', 0.0))} on this machine, "
        f"shared); it flies every scenario below with the shipped `configs/controllers/*.toml` and rewrites this page "
        f"and `docs/figures/`; `{COMMAND} --tune` first re-tunes the shipped files over the ensemble (Tuning below). "
        "Nothing on this page is typed in by hand. Metric definitions: [metrics.md](metrics.md).",
        "",
        *_budget(results, mc_wall),
        "",
        "## Issue 11's targets",
        "",
        *_targets(results),
        *_steady_state_note(results),
        "",
        "## In short",
        "",
    ]
    for name, pair in results.comparisons.items():
        for other in ("smc", "pid"):
            lines.append(
                f"- {_sentence(name, other, verdicts(pair['monte_carlo'], other))}"
                f" ({pair['monte_carlo'].settings.runs:,} ensemble vehicles, stepped axis, paired.)"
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
        f"- Nominal: the nominal vehicle, no current, seed {cfg.seed}. Monte Carlo: {cfg.runs:,} vehicles of the "
        f"ensemble ({cfg.spread.describe()}; station/review/ensemble.py), seed {cfg.seed}; the station's model is the "
        "nominal file; every controller flies the same vehicles, one vectorised batch each.",
        f"- Thrusters: the allocator's null-space bias ({b.null_bias_n:g} N) and the thruster map's dead-band "
        f"hysteresis ({b.deadband_hysteresis_n:g} N), as in the station runtime (Dead band below).",
        f"- Missions: {', '.join(results.comparisons)} (configs/missions), whole mission as the window"
        + (f", truncated to {cfg.duration_s:g} s" if cfg.duration_s else "")
        + ".",
        f"- Batch speed in this run: {mc_steps:,} vehicle-steps in {mc_wall:.0f} s "
        f"({mc_steps / max(mc_wall, 1e-9):,.0f} per second, on a machine shared with other jobs); "
        f"paper_northbound at {north_mc.settings.runs:,} vehicles x "
        f"{north_mc.t_s.size} ticks took {walls} ({labels}).",
        f"- rov-station {station.__version__}, Python {platform.python_version()}, numpy {np.__version__}.",
        "",
        "## Tuning",
        "",
        *_tuning(results),
        "",
        "## Verdicts",
        "",
        "On each mission's stepped axis:",
        "",
        *_verdict_rows(results),
        "",
        "### Every axis",
        "",
        *_every_axis(results),
        "",
        "### Diverged and limit-cycling runs",
        "",
        *_failures(results),
        "",
        "## Off-design vehicle",
        "",
        *_off_design(results),
        "",
        "## The other vehicle files",
        "",
        *_alternatives(results),
        "",
        "## The fuzzy adapter against a fixed k",
        "",
        *_fixed_k(results),
        "",
        "## Dead band",
        "",
        *_deadband(results),
        "",
        "## Integral surface against a disturbance observer",
        "",
        *_observer(results),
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
        "- Gains come from one seeded random search per controller and axis over a small ensemble (see Tuning); "
        "another seed or budget can reorder close results. Gains still on their box's edge after the widening rounds "
        "are listed in the Tuning table.",
        *(
            [f"- {cfg.runs:,} Monte Carlo vehicles, not the 1,000 issue 11 asks for (shared machine)."]
            if cfg.runs < 1000
            else []
        ),
        f"- The studies fly fewer vehicles than the Monte Carlo: {cfg.fixed_k_runs:,} for fuzzy against fixed k, "
        f"{cfg.observer_runs:,} for the observer; their p95 values and rare-failure counts are less certain.",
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
