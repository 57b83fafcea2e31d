"""Validation: the logged thruster commands replayed through the simulator.

Each stretch of a log without a gap in the commands is flown open loop by
:class:`sim.vehicle.SimVehicle` (the decoupled 4-DOF plant, the model the fitter and the
control law assume; roll and pitch held level) over horizons of ``horizon_s`` (5 s: the
prediction a controller relies on; an open-loop replay of a whole closed-loop run drifts
with the heading it integrates), each started at the measured depth, heading and body
velocity, in the identified current, with each command held from its time stamp to
the next. The simulated body velocity (u, v, w, r) is compared with the measured one on
the analysis grid: normalised RMS error = RMS(simulated - measured) / RMS(measured), per
axis, over the points where the measurement is usable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim.params import CurrentParams, VehicleParams
from sim.vehicle import SimVehicle
from station.identify.prepare import AXES, DOF, Prepared
from station.identify.signals import runs


@dataclass(frozen=True)
class Replay:
    """One log replayed with one vehicle: simulated velocity per axis on the grid (NaN
    where not simulated)."""

    t_s: np.ndarray
    velocity: dict[str, np.ndarray]


def replay(
    prep: Prepared, params: VehicleParams, current_ne_m_s: tuple[float, float], *, horizon_s: float = 5.0,
    min_run_s: float = 1.0,
) -> Replay:
    """Fly the log's commands through ``params`` (see the module docstring), restarting
    from the measured state every ``horizon_s``."""
    t = prep.t_s
    out = {a: np.full(t.shape, np.nan) for a in AXES}
    tk = prep.log.commands.t_s
    cmd = prep.log.commands.values
    current = CurrentParams(velocity_ned_m_s=(current_ne_m_s[0], current_ne_m_s[1], 0.0))
    dt = t[1] - t[0] if len(t) > 1 else 0.05
    chunk = max(int(round(horizon_s / dt)), 2)
    pieces = [slice(i, min(i + chunk + 1, r.stop)) for r in runs(~prep.stale) for i in range(r.start, r.stop, chunk)]
    for run in pieces:
        if (run.stop - run.start) * dt < min_run_s:
            continue
        g = t[run]
        start = _start_state(prep, run.start)
        if start is None:
            continue
        eta, nu = start
        sim = SimVehicle(params, model="4dof", current=current, physics_dt_s=0.02, initial_eta=eta, initial_nu=nu)
        k0 = max(int(np.searchsorted(tk, g[0], side="right")) - 1, 0)
        k1 = int(np.searchsorted(tk, g[-1], side="right"))
        times = np.concatenate(([g[0]], tk[k0 + 1 : k1], [g[-1]]))
        sample_t = [times[0]]
        sample_nu = [sim.nu]
        for j in range(len(times) - 1):
            k = k0 + j
            sim.set_commands(cmd[min(k, len(cmd) - 1)])
            step = times[j + 1] - times[j]
            if step > 1e-9:
                sim.step(step)
            sample_t.append(times[j + 1])
            sample_nu.append(sim.nu)
        st = np.array(sample_t)
        snu = np.array(sample_nu)
        for a in AXES:
            out[a][run] = np.interp(g, st, snu[:, DOF[a]])
    return Replay(t, out)


def _start_state(prep: Prepared, i: int) -> tuple[list[float], list[float]] | None:
    depth = prep.depth[i] if math.isfinite(prep.depth[i]) else 1.0
    heading = prep.heading[i] if math.isfinite(prep.heading[i]) else 0.0
    nu = [0.0] * 6
    for a in AXES:
        sig = prep.axes.get(a)
        if sig is not None and math.isfinite(sig.velocity[i]):
            nu[DOF[a]] = float(sig.velocity[i])
    return [0.0, 0.0, float(depth), 0.0, 0.0, float(heading)], nu


def nrmse(preps: Sequence[Prepared], replays: Sequence[Replay], axis: str) -> float:
    """Normalised RMS error of one axis over every log (NaN when nothing to compare)."""
    err, ref = [], []
    for prep, rep in zip(preps, replays):
        sig = prep.axes.get(axis)
        if sig is None:
            continue
        sim = rep.velocity[axis]
        ok = sig.good & np.isfinite(sim) & np.isfinite(sig.velocity)
        err.append(sim[ok] - sig.velocity[ok])
        ref.append(sig.velocity[ok])
    if not err:
        return math.nan
    e, r = np.concatenate(err), np.concatenate(ref)
    if len(r) == 0 or not np.any(r):
        return math.nan
    return float(np.sqrt(np.mean(e * e)) / np.sqrt(np.mean(r * r)))
