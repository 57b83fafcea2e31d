"""Integral surface against a disturbance observer, measured (issue 11: "an integral sliding
surface or a disturbance observer; your choice, measured").

For each sliding-mode controller (the shipped FSMC and SMC, whose integral gains ki were
tuned over the ensemble), the same file with the integral off (ki = 0) and the nominal-model
disturbance observer on (``dob_bandwidth_rad_s`` L on every axis, station/control/smc.py). L gets a
small search of its own: each of ``BANDWIDTHS`` flies the tuning's ensemble (the tuning's
vehicles, latency included) on the three tuning missions and the one with the lowest summed
tuning cost (station.review.tuning.run_cost) is kept. Then both variants fly:

- ``ensemble``: every mission over ``runs`` vehicles of the judging ensemble (paired): IAE of
  the stepped axis, dead-band-free command TV, diverged and limit-cycling counts;
- ``current``: the nominal vehicle holding station on paper_northbound in a 0.25 m/s current
  from 8 directions: the steady-state error of every axis (worst over the directions);
- ``soft``: the nominal vehicle with its damping x0.5 on every mission: IAE of the stepped
  axis, largest peak-to-peak over the last 5 s, diverged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from sim.perturb import VehicleScale, scale_vehicle
from station.config.controller import ControllerConfig, controller_from_data
from station.config.mission import MissionConfig
from station.review.batch import BatchSettings, VehicleCase, run_batch
from station.review.compare import ControllerSpec
from station.review.ensemble import EnsembleSpread, ensemble_cases
from station.review.evaluate import Evaluation, evaluate
from station.review.tuning import AXIS_INDEX, AXIS_MISSIONS, TuningSettings, run_cost
from vehicle.params import VehicleParams

BANDWIDTHS = (0.5, 1.0, 2.0, 4.0)  # rad/s
AXES = ("surge", "sway", "heave", "yaw")
CURRENT_M_S = 0.25
DIRECTIONS = 8


def with_observer(config: ControllerConfig, bandwidth: float) -> ControllerConfig:
    """``config`` with the integral off and the disturbance observer on at ``bandwidth``
    (rad/s) on every axis; the integral limit stays, as the observer's bound."""
    data = config.model_dump(mode="json")
    for axis in AXES:
        data[axis]["ki"] = 0.0
        data[axis]["dob_bandwidth_rad_s"] = float(bandwidth)
    return controller_from_data(data, f"<{config.kind} with a disturbance observer at {bandwidth:g} rad/s>")


@dataclass(frozen=True, slots=True)
class ObserverSettings:
    runs: int = 50
    seed: int = 4
    bandwidths: tuple[float, ...] = BANDWIDTHS


def _stepped(ev: Evaluation) -> int:
    return int(np.argmax(np.abs(ev.step_amplitude)))


def _fly(
    mission: MissionConfig, config: ControllerConfig, cases: Sequence[VehicleCase], batch: BatchSettings, nominal: VehicleParams
) -> Evaluation:
    return evaluate(run_batch(mission, config, list(cases), batch, nominal=nominal).signals())


def pick_bandwidth(
    config: ControllerConfig,
    vehicle: VehicleParams,
    batch: BatchSettings,
    tuning: TuningSettings,
    missions: Mapping[str, MissionConfig],
    bandwidths: Sequence[float],
) -> tuple[float, dict[str, float]]:
    """The bandwidth with the lowest summed tuning cost over the tuning's ensemble."""
    cases = ensemble_cases(vehicle, tuning.vehicles, tuning.spread, seed=tuning.seed)
    configs = [with_observer(config, bw) for bw in bandwidths]
    totals = np.zeros(len(configs))
    for axis, name in AXIS_MISSIONS.items():  # every bandwidth in one batch, a block of rows each
        result = run_batch(missions[name], configs, cases * len(configs), batch, nominal=vehicle)
        cost = run_cost(evaluate(result.signals()), AXIS_INDEX[axis], tuning.chatter_weight_s2, tuning.limit_cycle_weight_s)
        totals += cost.reshape(len(configs), len(cases)).mean(axis=1)
    costs = {f"{bw:g}": float(t) for bw, t in zip(bandwidths, totals, strict=True)}
    best = min(costs, key=lambda k: costs[k])
    return float(best), costs


def observer_study(
    specs: Sequence[ControllerSpec],
    missions: Mapping[str, MissionConfig],
    vehicle: VehicleParams,
    batch: BatchSettings,
    tuning: TuningSettings,
    spread: EnsembleSpread,
    settings: ObserverSettings = ObserverSettings(),
    log: Callable[[str], None] = lambda _text: None,
) -> dict[str, Any]:
    """The study of the module docstring, as JSON-ready numbers."""
    doc: dict[str, Any] = {"runs": settings.runs, "current_m_s": CURRENT_M_S, "directions": DIRECTIONS, "controllers": {}}
    ensemble = ensemble_cases(vehicle, settings.runs, spread, seed=settings.seed)
    angles = np.arange(DIRECTIONS) * 2.0 * math.pi / DIRECTIONS
    current = [VehicleCase(vehicle, (CURRENT_M_S * math.cos(a), CURRENT_M_S * math.sin(a), 0.0), 100 + i) for i, a in enumerate(angles)]
    soft = [VehicleCase(scale_vehicle(vehicle, VehicleScale(damping=0.5)), (0.0, 0.0, 0.0), 7)]
    for spec in specs:
        if spec.config.kind not in ("fsmc", "smc"):
            continue
        log(f"observer: {spec.label}: picking the bandwidth over {', '.join(f'{b:g}' for b in settings.bandwidths)} rad/s")
        bw, costs = pick_bandwidth(spec.config, vehicle, batch, tuning, missions, settings.bandwidths)
        variants = {"integral": spec.config, "observer": with_observer(spec.config, bw)}
        entry: dict[str, Any] = {"bandwidth_rad_s": bw, "bandwidth_costs": costs, "missions": {}}
        for name, mission in missions.items():
            log(f"observer: {spec.label} {name}")
            row: dict[str, Any] = {}
            for label, config in variants.items():
                ev = _fly(mission, config, ensemble, batch, vehicle)
                axis = _stepped(ev)
                sv = _fly(mission, config, soft, batch, vehicle)
                row[label] = {
                    "iae": np.atleast_2d(ev.axes["iae"])[:, axis].tolist(),
                    "chatter_free_tv_per_s": np.atleast_1d(ev.run["chatter_free_tv_per_s"]).tolist(),
                    "diverged": int(np.sum(np.atleast_1d(ev.run["diverged"]) > 0)),
                    "limit_cycle": int(np.sum(np.atleast_1d(ev.run["limit_cycle"]) > 0)),
                    "soft_iae": float(np.atleast_1d(sv.axes["iae"][..., axis])[0]),
                    "soft_p2p": [float(x) for x in np.atleast_2d(sv.axes["limit_cycle_p2p"])[0]],
                    "soft_diverged": bool(np.atleast_1d(sv.run["diverged"])[0] > 0),
                }
                if name == "paper_northbound":
                    cv = _fly(mission, config, current, batch, vehicle)
                    worst = np.max(np.atleast_2d(cv.axes["steady_state_error"]), axis=0)
                    row[label]["current_steady_state"] = [float(x) for x in worst]
            row["stepped_axis"] = axis
            entry["missions"][name] = row
        doc["controllers"][spec.label] = entry
    return doc


def quick(settings: ObserverSettings) -> ObserverSettings:
    return replace(settings, runs=min(settings.runs, 4), bandwidths=settings.bandwidths[:2])


def choice(doc: Mapping[str, Any]) -> dict[str, Any]:
    """Per controller, the observer against the integral on each criterion ("better" /
    "equal" / "worse", the observer's word) and the measured choice: the observer only when
    it is worse on none of them and better on at least one; else the integral stays."""
    from station.review.verdict import paired_verdict

    out: dict[str, Any] = {}
    for label, entry in doc["controllers"].items():
        words: dict[str, str] = {}
        details: dict[str, str] = {}
        missions = entry["missions"]
        for key, tol in (("iae", 0.0), ("chatter_free_tv_per_s", 0.005)):
            ws = []
            for name, row in missions.items():
                v = paired_verdict(np.array(row["observer"][key]), np.array(row["integral"][key]), tol)
                ws.append(v.word)
                details[f"{key} {name}"] = v.text()
            words[key] = "worse" if "worse" in ws else ("better" if "better" in ws else "equal")
        north = missions.get("paper_northbound")
        if north is not None and "current_steady_state" in north["observer"]:
            def worst(ss: Sequence[float]) -> tuple[float, float]:
                return max(ss[:3]), math.degrees(ss[3])

            (po, yo), (pi, yi) = worst(north["observer"]["current_steady_state"]), worst(north["integral"]["current_steady_state"])
            within = po <= 0.02 and yo <= 1.0
            if abs(po - pi) <= 0.002 and abs(yo - yi) <= 0.1:
                words["current"] = "equal"
            else:
                words["current"] = "better" if po <= pi and yo <= yi else "worse"
            details["current"] = f"worst {100 * po:.2g} cm, {yo:.2g} deg vs {100 * pi:.2g} cm, {yi:.2g} deg" + (
                "" if within else " (observer beyond 2 cm / 1 deg)"
            )
        soft_o = [row["observer"] for row in missions.values()]
        soft_i = [row["integral"] for row in missions.values()]
        do = sum(r["soft_diverged"] for r in soft_o)
        di = sum(r["soft_diverged"] for r in soft_i)
        io = sum(r["soft_iae"] for r in soft_o)
        ii = sum(r["soft_iae"] for r in soft_i)
        if do != di:
            words["soft"] = "better" if do < di else "worse"
        else:
            words["soft"] = "equal" if abs(io - ii) <= 0.05 * ii else ("better" if io < ii else "worse")
        details["soft"] = f"summed stepped-axis IAE {io:.3g} vs {ii:.3g}, diverged {do} vs {di}"
        chosen = "observer" if "worse" not in words.values() and "better" in words.values() else "integral"
        out[label] = {"words": words, "details": details, "choice": chosen, "bandwidth_rad_s": entry["bandwidth_rad_s"]}
    return out
