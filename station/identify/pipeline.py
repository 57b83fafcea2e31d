"""Logs + prior vehicle file -> identified vehicle, validated by replay.

:func:`identify` reads the logs (MCAP run logs, or MAVLink telemetry logs ``.tlog``), puts
them on the analysis grid, fits (:mod:`station.identify.fit`), builds the identified file
G from the prior F, and replays every log with G and with F (:mod:`station.identify.replay`).
G is *better* when its normalised RMS replay error, averaged over the axes it changed, is
lower than F's; the caller refuses to write G otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim.params import VehicleParams
from station.config.vehicle import VehicleConfig
from station.identify.data import IdentDataError, IdentLog, from_mcap
from station.identify.fit import AxisPrior, FitSettings, Identification, identify_logs
from station.identify.prepare import AXES, DOF, ROTATION, Prepared, prepare
from station.identify.replay import Replay, nrmse, replay
from station.identify.vehicle_file import Change, apply, changes
from station.sweep.engine import Executor


def priors_of(cfg: VehicleConfig) -> dict[str, AxisPrior]:
    p = cfg.to_params()
    out = {}
    restoring = p.r_g_m[2] * p.weight_n - p.r_b_m[2] * p.buoyancy_n
    for axis, i in DOF.items():
        rigid = p.mass_kg if i < 3 else p.inertia_kg_m2[{"roll": 0, "pitch": 1, "yaw": 2}[axis]]
        net = p.weight_n - p.buoyancy_n if axis == "heave" else restoring if axis in ("roll", "pitch") else 0.0
        out[axis] = AxisPrior(rigid, p.added_mass[i], p.linear_damping[i], p.quadratic_damping[i], net)
    return out


def load_log(path: Path | str, prior: VehicleConfig) -> IdentLog:
    """An MCAP run log or a MAVLink telemetry log (by suffix). Raises IdentDataError."""
    path = Path(path)
    if not path.exists():
        raise IdentDataError(f"{path}: file does not exist")
    if path.suffix.lower() == ".tlog":
        from station.identify.tlog import from_tlog

        log = from_tlog(path, [t.name for t in prior.thrusters])
    else:
        log = from_mcap(path)
    if log.n_thrusters != len(prior.thrusters):
        raise IdentDataError(
            f"{path}: the log has {log.n_thrusters} thrusters ({', '.join(log.thruster_names)}), the vehicle file "
            f"{len(prior.thrusters)} ({', '.join(t.name for t in prior.thrusters)}): expected the same vehicle"
        )
    return log


def thrust_chain(params: VehicleParams, log: IdentLog) -> VehicleParams:
    """``params`` with the thrusters that turned this log's commands into thrust: the file's
    own, or (a telemetry log of ArduSub motor outputs) the frame's, servo n pushing along
    motor n's factors from the file's thruster n's position (sim/ardusub/frame_plant.py)."""
    if log.frame_config is None:
        return params
    from sim.ardusub.frame_plant import frame_plant_params

    try:
        return frame_plant_params(params, log.frame_config)
    except ValueError as exc:
        raise IdentDataError(f"{log.source}: {exc}") from None


@dataclass(frozen=True)
class Result:
    prior: VehicleConfig
    identified: VehicleConfig
    ident: Identification
    changes: list[Change]
    preps: list[Prepared]
    replay_prior: list[Replay]
    replay_identified: list[Replay]
    nrmse_prior: dict[str, float]
    nrmse_identified: dict[str, float]

    @property
    def changed_axes(self) -> list[str]:
        """The axes whose values the identified file changes (excited, and replayed)."""
        return [a for a, f in self.ident.axes.items() if f.excited and a in AXES]

    @property
    def mean_nrmse(self) -> tuple[float, float]:
        """(identified, prior) mean normalised RMS error over the changed axes that the
        replay flies (surge, sway, heave, yaw)."""
        axes = [a for a in self.changed_axes if math.isfinite(self.nrmse_prior.get(a, math.nan))]
        if not axes:
            return math.nan, math.nan
        return (float(np.mean([self.nrmse_identified[a] for a in axes])),
                float(np.mean([self.nrmse_prior[a] for a in axes])))

    @property
    def better(self) -> bool:
        g, f = self.mean_nrmse
        return bool(self.changes) and math.isfinite(g) and g < f

    def reasons(self) -> dict[str, str]:
        """Why each axis that was not identified was not."""
        out = {}
        for axis in (*AXES, *ROTATION):
            fit = self.ident.axes.get(axis)
            if fit is None:
                out[axis] = next((p.missing[axis] for p in self.preps if axis in p.missing), "no data")
            elif not fit.excited:
                out[axis] = fit.reason
        return out

    def verdict(self) -> str:
        if not self.changed_axes:
            why = "; ".join(f"{a}: {r}" for a, r in self.reasons().items())
            return f"no axis was excited enough: nothing identified ({why})"
        g, f = self.mean_nrmse
        replayed = [a for a in self.changed_axes if a in AXES]
        if not math.isfinite(g):
            return ("the replay compared nothing (no usable measured velocity on a replayed axis: "
                    "surge, sway, heave, yaw)")
        word = "better" if g < f else "not better"
        return (f"replay: identified file {g:.3f} against prior {f:.3f} mean normalised RMS error over "
                f"{', '.join(replayed)}: {word}")


def _replay_job(job: tuple[Prepared, VehicleParams, tuple[float, float]]) -> Replay:
    return replay(*job)


def identify(
    paths: Sequence[Path | str], prior: VehicleConfig, settings: FitSettings = FitSettings(),
    *, executor: Executor | None = None,
) -> Result:
    """Fit, build the identified file, replay both files (as tasks on ``executor`` when
    given: one per log and file). Raises IdentDataError for a log that cannot be used."""
    if not paths:
        raise IdentDataError("no log given: expected at least one .mcap or .tlog file")
    params = prior.to_params()
    logs = [load_log(p, prior) for p in paths]
    preps = [prepare(log, settings.grid, params.hull_height_m) for log in logs]
    tcs = {t.time_constant_s for t in prior.thrusters}
    prior_tc = float(np.mean(sorted(tcs)))
    ident = identify_logs(preps, params, priors_of(prior), settings, prior_tc_s=prior_tc,
                          thrusters=[thrust_chain(params, log) for log in logs])
    found = changes(prior, ident)
    g = apply(prior, found)
    g_params = g.to_params()
    current = ident.current_ne_m_s
    jobs = {f"{which}-{i:04d}": (p, thrust_chain(vp, log), current)
            for which, vp in (("prior", params), ("identified", g_params)) for i, (p, log) in enumerate(zip(preps, logs))}
    done = dict(executor.map(_replay_job, jobs)) if executor is not None else {k: _replay_job(j) for k, j in jobs.items()}
    rep_f = [done[f"prior-{i:04d}"] for i in range(len(preps))]
    rep_g = [done[f"identified-{i:04d}"] for i in range(len(preps))]
    return Result(
        prior, g, ident, found, preps, rep_f, rep_g,
        {a: nrmse(preps, rep_f, a) for a in AXES},
        {a: nrmse(preps, rep_g, a) for a in AXES},
    )
