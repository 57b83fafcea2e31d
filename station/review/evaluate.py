"""The metric set of one run, or of a batch of runs, over a stated window.

One code path for the run report (one vehicle read back from its log) and the Monte Carlo
comparison (N vehicles from the batch runner): :func:`evaluate` takes :class:`RunSignals`
and returns arrays with the batch shape. Definitions: ``docs/metrics.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from station.review import metrics as m

POSITION_NAMES = ("north_m", "east_m", "depth_m", "heading_rad")
YAW_AXIS = 3

# name -> (unit, description); the order is the order of the tables.
AXIS_METRICS: dict[str, tuple[str, str]] = {
    "iae": ("m s | rad s", "integral of |e|"),
    "ise": ("m^2 s | rad^2 s", "integral of e^2"),
    "itae": ("m s^2 | rad s^2", "integral of t |e|"),
    "overshoot_pct": ("%", "peak beyond the step, python-control convention"),
    "rise_time_s": ("s", "10-90 % rise time"),
    "settling_time_s": ("s", "2 % settling time after the step"),
    "steady_state_error": ("m | rad", "|mean e| over the steady-state window"),
    "effort": ("N^2 s | N^2 m^2 s", "integral of F^2"),
    "force_tv_per_s": ("N/s | N m/s", "total variation of F per second"),
    "max_abs_error": ("m | rad", "largest |e| in the window"),
    "limit_cycle_p2p": ("m | rad", "peak-to-peak of e over the steady-state window"),
}
# roll and pitch (rad), judged against level: the 4-DOF law assumes they stay small
ATTITUDE_METRICS: dict[str, tuple[str, str]] = {
    "max_abs": ("rad", "largest |angle| in the window"),
    "rms": ("rad", "RMS of the angle in the window"),
    "limit_cycle_p2p": ("rad", "peak-to-peak over the steady-state window"),
}
THRUSTER_METRICS: dict[str, tuple[str, str]] = {
    "command_tv_per_s": ("1/s", "total variation of the normalised command per second"),
    "command_tv_free_per_s": ("1/s", "the same, of the command with the dead band taken out"),
    "neutral_crossings_per_s": ("1/s", "flips of the command across neutral per second"),
    "command_hf_share": ("1", "share of command power above the cutoff"),
    "saturation_s": ("s", "time this thruster was saturated"),
}
RUN_METRICS: dict[str, tuple[str, str]] = {
    "saturation_s": ("s", "time any thruster was saturated"),
    "saturation_fraction": ("1", "share of the window with any thruster saturated"),
    "failsafe_events": ("1", "entries into FAILSAFE or ESTOP"),
    "diverged": ("1", "non-finite state or final error beyond the divergence limit"),
    "chatter_tv_per_s": ("1/s", "mean over thrusters of command_tv_per_s"),
    "chatter_hf_share": ("1", "mean over thrusters of command_hf_share"),
    "chatter_deadband_tv_per_s": ("1/s", "part of chatter_tv_per_s that is jumps across the dead band"),
    "chatter_free_tv_per_s": ("1/s", "the rest: mean over thrusters of command_tv_free_per_s"),
    "neutral_crossings_max_per_s": ("1/s", "largest neutral_crossings_per_s over the thrusters"),
    "limit_cycle": ("1", "peak-to-peak beyond the limit-cycle bound on any axis"),
}


@dataclass(frozen=True, slots=True)
class MetricSettings:
    """How the metrics are taken. Windows in seconds of run time (None: the run's ends).

    min_step: smallest setpoint change per axis (m, m, m, rad) that counts as a step; axes
    below it are holds and get no rise/settling/overshoot.
    divergence_limit: final mean |e| per axis (m, m, m, rad) beyond which a run diverged.
    limit_cycle_limit: peak-to-peak of e over the steady-state window per axis (m, m, m, rad)
    beyond which a run is counted as limit-cycling (issue 11: 5 cm, 2 degrees).
    deadband_command: half-width of the thrusters' dead band in normalised command (T200:
    1472..1528 us, 0.07), for the split of the chattering metric.
    """

    start_s: float | None = None
    end_s: float | None = None
    settling_threshold: float = 0.02
    rise_limits: tuple[float, float] = (0.1, 0.9)
    steady_window_s: float = 5.0
    chatter_cutoff_hz: float = 2.0
    min_step: tuple[float, float, float, float] = (0.05, 0.05, 0.05, math.radians(2.0))
    divergence_limit: tuple[float, float, float, float] = (2.0, 2.0, 2.0, math.radians(45.0))
    limit_cycle_limit: tuple[float, float, float, float] = (0.05, 0.05, 0.05, math.radians(2.0))
    deadband_command: float = 0.07

    def as_dict(self) -> dict[str, object]:
        return {
            "start_s": self.start_s,
            "end_s": self.end_s,
            "settling_threshold": self.settling_threshold,
            "rise_limits": list(self.rise_limits),
            "steady_window_s": self.steady_window_s,
            "chatter_cutoff_hz": self.chatter_cutoff_hz,
            "min_step": list(self.min_step),
            "divergence_limit": list(self.divergence_limit),
            "limit_cycle_limit": list(self.limit_cycle_limit),
            "deadband_command": self.deadband_command,
        }


@dataclass(frozen=True, slots=True)
class RunSignals:
    """Sampled signals of one run (batch shape ()) or N runs (batch shape (N,)).

    t_s: (T,) run time, s. reference: (T, 4) desired earth-frame position [north_m, east_m,
    depth_m, heading_rad], shared by every run of a batch. position: (T, *batch, 4) the
    earth-frame position the metrics judge. force: (T, *batch, 4) F per axis (N, N m).
    commands: (T, *batch, n) normalised thruster commands in [-1, 1]. saturated:
    (T, *batch, n) per-thruster saturation flags. failsafe_events: (*batch,) counts.
    attitude: (T, *batch, 2) roll and pitch (rad), or None when not recorded.
    """

    t_s: np.ndarray
    reference: np.ndarray
    position: np.ndarray
    force: np.ndarray
    commands: np.ndarray
    saturated: np.ndarray
    failsafe_events: np.ndarray = field(default_factory=lambda: np.zeros(()))
    attitude: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class Evaluation:
    """Metric name -> array: axes (*batch, 4), thrusters (*batch, n), run (*batch,),
    attitude (*batch, 2) over (roll, pitch) (empty when the run has no attitude record).

    step_amplitude: (4,) setpoint change per axis in the window (0 for holds);
    step_time_s: (4,) when each step began (NaN for holds); window: (start_s, end_s).
    """

    axes: dict[str, np.ndarray]
    thrusters: dict[str, np.ndarray]
    run: dict[str, np.ndarray]
    step_amplitude: np.ndarray
    step_time_s: np.ndarray
    window: tuple[float, float]
    attitude: dict[str, np.ndarray] = field(default_factory=dict)


def wrap_pi(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped to [-pi, pi) (rad)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def tracking_error(reference: np.ndarray, position: np.ndarray) -> np.ndarray:
    """position - reference per axis, heading difference wrapped; shape of ``position``."""
    ref = reference.reshape(reference.shape[:1] + (1,) * (position.ndim - 2) + (4,))
    e = position - ref
    e[..., YAW_AXIS] = wrap_pi(e[..., YAW_AXIS])
    return e


def window_mask(t_s: np.ndarray, settings: MetricSettings) -> np.ndarray:
    """The samples of ``t_s`` (s) the metrics judge: start_s..end_s (default: all); at least 2."""
    start = t_s[0] if settings.start_s is None else settings.start_s
    end = t_s[-1] if settings.end_s is None else settings.end_s
    mask = (t_s >= start) & (t_s <= end)
    if mask.sum() < 2:
        raise ValueError(
            f"window {start:g}..{end:g} s holds {int(mask.sum())} samples of the run ({t_s[0]:g}..{t_s[-1]:g} s): expected at least 2"
        )
    return mask


def _step_metrics(
    t_s: np.ndarray, ref: np.ndarray, e: np.ndarray, settings: MetricSettings
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Rise, settling, overshoot per axis for the setpoint change inside the window."""
    ref_unw = ref.copy()
    ref_unw[:, YAW_AXIS] = np.unwrap(ref[:, YAW_AXIS])
    amplitude = ref_unw[-1] - ref_unw[0]
    batch = e.shape[1:-1]
    out = {k: np.full(batch + (4,), np.nan) for k in ("rise_time_s", "settling_time_s", "overshoot_pct")}
    step_time = np.full(4, np.nan)
    for axis in range(4):
        a = amplitude[axis]
        if abs(a) < settings.min_step[axis]:
            amplitude[axis] = 0.0
            continue
        moved = np.abs(ref_unw[:, axis] - ref_unw[0, axis]) > 1e-3 * abs(a)
        i0 = max(int(np.argmax(moved)) - 1, 0)
        step_time[axis] = t_s[i0]
        disp = ref_unw[i0:, axis] - ref_unw[0, axis]
        y = disp.reshape((-1,) + (1,) * len(batch)) + e[i0:, ..., axis]
        if y.shape[0] < 2:
            continue
        info = m.step_info(t_s[i0:], y, a, settling_threshold=settings.settling_threshold, rise_limits=settings.rise_limits)
        out["rise_time_s"][..., axis] = info.rise_time_s
        out["settling_time_s"][..., axis] = info.settling_time_s
        out["overshoot_pct"][..., axis] = info.overshoot_pct
    return out, amplitude, step_time


CHUNK_RUNS = 128


def evaluate(signals: RunSignals, settings: MetricSettings = MetricSettings()) -> Evaluation:
    """Every metric of ``signals`` over the window of ``settings``.

    A batch of runs (batch shape (N,)) is evaluated in chunks of CHUNK_RUNS runs, which
    keeps the float64 working copies small; the results are the same as in one piece.
    """
    position = np.asarray(signals.position)
    if position.ndim != 3 or position.shape[1] <= CHUNK_RUNS:
        return _evaluate(signals, settings)
    n = position.shape[1]
    failsafe = np.broadcast_to(np.asarray(signals.failsafe_events, dtype=float), (n,))
    parts = [
        _evaluate(
            RunSignals(
                signals.t_s,
                signals.reference,
                position[:, a : a + CHUNK_RUNS],
                np.asarray(signals.force)[:, a : a + CHUNK_RUNS],
                np.asarray(signals.commands)[:, a : a + CHUNK_RUNS],
                np.asarray(signals.saturated)[:, a : a + CHUNK_RUNS],
                failsafe[a : a + CHUNK_RUNS],
                None if signals.attitude is None else np.asarray(signals.attitude)[:, a : a + CHUNK_RUNS],
            ),
            settings,
        )
        for a in range(0, n, CHUNK_RUNS)
    ]
    first = parts[0]

    def join(name: str) -> dict[str, np.ndarray]:
        return {k: np.concatenate([getattr(p, name)[k] for p in parts]) for k in getattr(first, name)}

    return Evaluation(
        join("axes"), join("thrusters"), join("run"), first.step_amplitude, first.step_time_s, first.window, join("attitude")
    )


def _evaluate(signals: RunSignals, settings: MetricSettings) -> Evaluation:
    t_all = np.asarray(signals.t_s, dtype=float)
    mask = window_mask(t_all, settings)
    t_s = t_all[mask]
    ref = np.asarray(signals.reference, dtype=float)[mask]
    pos = np.asarray(signals.position, dtype=float)[mask]
    force = np.asarray(signals.force, dtype=float)[mask]
    cmd = np.asarray(signals.commands, dtype=float)[mask]
    sat = np.asarray(signals.saturated, dtype=bool)[mask]
    e = tracking_error(ref, pos)
    finite_e = np.where(np.isfinite(e), e, 0.0)

    axes: dict[str, np.ndarray] = {
        "iae": m.iae(t_s, finite_e),
        "ise": m.ise(t_s, finite_e),
        "itae": m.itae(t_s, finite_e),
        "steady_state_error": m.steady_state_error(t_s, e, settings.steady_window_s),
        "effort": m.control_effort(t_s, np.nan_to_num(force)),
        "force_tv_per_s": m.total_variation_rate(t_s, np.nan_to_num(force)),
        "max_abs_error": np.abs(e).max(axis=0),
        "limit_cycle_p2p": m.peak_to_peak(t_s, finite_e, settings.steady_window_s),
    }
    step, amplitude, step_time = _step_metrics(t_s, ref, e, settings)
    axes.update(step)
    axes = {k: axes[k] for k in AXIS_METRICS}

    cmd_f = np.nan_to_num(cmd)
    thrusters = {
        "command_tv_per_s": m.total_variation_rate(t_s, cmd_f),
        "command_tv_free_per_s": m.total_variation_rate(t_s, m.dead_zone(cmd_f, settings.deadband_command)),
        "neutral_crossings_per_s": m.neutral_crossing_rate(t_s, cmd_f),
        "command_hf_share": m.high_frequency_share(t_s, cmd_f, settings.chatter_cutoff_hz),
        "saturation_s": m.time_true(t_s, sat),
    }
    any_sat = m.time_true(t_s, sat.any(axis=-1))
    nonfinite = ~np.isfinite(pos).all(axis=(0, -1))
    beyond = (axes["steady_state_error"] > np.asarray(settings.divergence_limit)).any(axis=-1)
    run = {
        "saturation_s": any_sat,
        "saturation_fraction": any_sat / (t_s[-1] - t_s[0]),
        "failsafe_events": np.broadcast_to(np.asarray(signals.failsafe_events, dtype=float), any_sat.shape),
        "diverged": (nonfinite | beyond).astype(float),
        "chatter_tv_per_s": thrusters["command_tv_per_s"].mean(axis=-1),
        "chatter_hf_share": thrusters["command_hf_share"].mean(axis=-1),
        "chatter_deadband_tv_per_s": (thrusters["command_tv_per_s"] - thrusters["command_tv_free_per_s"]).mean(axis=-1),
        "chatter_free_tv_per_s": thrusters["command_tv_free_per_s"].mean(axis=-1),
        "neutral_crossings_max_per_s": thrusters["neutral_crossings_per_s"].max(axis=-1),
        "limit_cycle": (axes["limit_cycle_p2p"] > np.asarray(settings.limit_cycle_limit)).any(axis=-1).astype(float),
    }
    attitude: dict[str, np.ndarray] = {}
    if signals.attitude is not None:
        att = np.nan_to_num(np.asarray(signals.attitude, dtype=float)[mask])
        attitude = {
            "max_abs": np.abs(att).max(axis=0),
            "rms": np.sqrt(np.mean(att * att, axis=0)),
            "limit_cycle_p2p": m.peak_to_peak(t_s, att, settings.steady_window_s),
        }
    return Evaluation(axes, thrusters, run, amplitude, step_time, (float(t_s[0]), float(t_s[-1])), attitude)
