"""Per-axis linear least squares on the decoupled equation of motion.

Per axis, in the body frame, with Fossen-signed coefficients (the simulator's 4-DOF model,
``sim/decoupled.py``):

    M dv_r/dt = tau + L v_r + Q v_r |v_r| + b

with M = m - X_udot (surge; I_z - N_rdot in yaw), L the linear and Q the quadratic
damping, b = W - B in heave, b = -(z_g W - z_b B) cos(theta) sin(phi) in roll and
-(z_g W - z_b B) sin(theta) in pitch (the restoring moment; "net" is z_g W - z_b B there),
0 elsewhere, tau the thruster force from the logged
commands (:mod:`station.identify.thrust`) and v_r the velocity through the water (surge
and sway: DVL velocity minus the current, see below). The measured acceleration is the
dependent variable (its noise is the largest), so the regression is

    dv/dt = theta_0 tau + theta_1 v + theta_2 v|v| + theta_3,
    M = 1/theta_0, L = theta_1/theta_0, Q = theta_2/theta_0, b = theta_3/theta_0,

linear in theta. The thrust and the regressors are smoothed by the same Savitzky-Golay
filter as the velocity, so both sides of the equation see the same filter.

Confidence intervals: the residual covariance s^2 (X^T X)^-1, inflated by the residuals'
integrated autocorrelation time (smoothed, oversampled residuals are not independent), then
carried to (M, L, Q, b) by the delta method; 95 % two-sided. A damping term whose interval
contains zero, or whose sign is not Fossen's, is not identified: it is held at the value of
the prior vehicle file and the axis is refitted without it. An axis is excited enough when
its velocity reached ``min_speed`` and M is known within ``max_rel_ci`` (relative half-width).

Current (surge and sway): a constant NED current (c_N, c_E) appears in the body frame as
c_x = cos(psi) c_N + sin(psi) c_E, c_y = -sin(psi) c_N + cos(psi) c_E; for a given current
the problem is linear, so the current is the minimiser of the two axes' summed normalised
residuals (variable projection, Nelder-Mead over two numbers).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize
from scipy.signal import savgol_filter

from station.identify.prepare import AXES, DOF, ROTATION, GridSettings, Prepared
from station.identify.signals import runs
from station.identify.thrust import wrench

Z95 = 1.959963984540054
TERMS = ("inertia", "linear", "quadratic", "net")


@dataclass(frozen=True)
class FitSettings:
    grid: GridSettings = GridSettings()
    min_speed: Mapping[str, float] = field(
        default_factory=lambda: {"surge": 0.05, "sway": 0.05, "heave": 0.04, "yaw": 0.08, "roll": 0.05, "pitch": 0.05}
    )
    max_rel_ci: float = 0.2
    max_feedback_r2: float = 0.3  # roll/pitch: most of the commanded moment may not be feedback
    min_points: int = 100
    estimate_current: bool = True
    max_current_m_s: float = 1.0
    tc_grid_s: tuple[float, ...] = tuple(float(x) for x in np.geomspace(0.03, 1.0, 19))


@dataclass(frozen=True)
class Estimate:
    value: float
    half_ci: float  # 95 % half-width; nan when held (not fitted)
    fitted: bool

    @property
    def low(self) -> float:
        return self.value - self.half_ci

    @property
    def high(self) -> float:
        return self.value + self.half_ci


@dataclass(frozen=True)
class AxisFit:
    """One axis: estimates of inertia (M), linear and quadratic damping, net force (heave),
    whether the axis was excited enough (and why not), and the data behind it."""

    axis: str
    excited: bool
    reason: str
    terms: dict[str, Estimate]
    points: int
    effective_points: float
    rms_residual: float
    peak_speed: float
    t_s: list[np.ndarray] = field(default_factory=list)  # per log: grid times used
    measured: list[np.ndarray] = field(default_factory=list)  # acceleration
    predicted: list[np.ndarray] = field(default_factory=list)

    def value(self, term: str) -> float:
        return self.terms[term].value


@dataclass(frozen=True)
class AxisPrior:
    """What the prior vehicle file says about an axis: rigid-body inertia (kg or kg m^2),
    added-mass, linear and quadratic damping derivatives, net force W - B (N)."""

    rigid: float
    added: float
    linear: float
    quadratic: float
    net: float = 0.0


def integrated_autocorrelation(residuals: Sequence[np.ndarray], max_lag: int = 400) -> float:
    """1 + 2 sum of the residual autocorrelation up to its first drop below 0.05 (>= 1)."""
    total = 0.0
    for lag in range(1, max_lag):
        num = 0.0
        den = 0.0
        for r in residuals:
            r = r - r.mean() if len(r) else r
            den += float(r @ r)
            if len(r) > lag:
                num += float(r[:-lag] @ r[lag:])
        rho = num / den if den > 0 else 0.0
        if rho < 0.05:
            break
        total += rho
    return max(1.0, 1.0 + 2.0 * total)


def body_current(heading: np.ndarray, current_ne: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    cn, ce = current_ne
    c, s = np.cos(heading), np.sin(heading)
    return c * cn + s * ce, -s * cn + c * ce


@dataclass
class _Stack:
    """One axis's rows over every log (only the good points)."""

    a: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    r: np.ndarray
    heading: np.ndarray
    u_ground: np.ndarray  # surge and sway velocity over ground (0 where unknown), for the couplings
    v_ground: np.ndarray
    restoring: np.ndarray  # roll: -cos(theta) sin(phi); pitch: -sin(theta); else 0
    pieces: list[tuple[int, np.ndarray]]  # (log index, grid indices)


def smoothed_wrench(prep: Prepared, vehicle: object, tc_s: float, settings: GridSettings, axis: str,
                    tau: np.ndarray | None = None) -> np.ndarray:
    """The thruster force of ``axis`` on the grid, smoothed like the velocity (``tau``: the
    wrench (T, 6) already computed for this time constant, if at hand)."""
    if tau is None:
        tau = wrench(prep.log.commands, vehicle, tc_s, prep.t_s)  # type: ignore[arg-type]
    column = tau[:, DOF[axis]]
    out = np.array(column, copy=True)
    window = settings.window(axis)
    for run in runs(~prep.stale):
        if run.stop - run.start >= window:
            out[run] = savgol_filter(column[run], window, settings.order, mode="interp")
    return out


def stack_axis(
    preps: Sequence[Prepared], taus: Sequence[np.ndarray], axis: str
) -> _Stack:
    parts: dict[str, list[np.ndarray]] = {k: [] for k in ("a", "v", "tau", "r", "heading", "u", "vg", "g")}
    pieces = []
    for i, (prep, tau) in enumerate(zip(preps, taus)):
        sig = prep.axes.get(axis)
        if sig is None:
            continue
        yaw = prep.axes.get("yaw")
        r = yaw.velocity if yaw is not None else np.zeros_like(prep.t_s)
        good = sig.good & np.isfinite(tau) & np.isfinite(sig.velocity) & np.isfinite(sig.acceleration)
        if axis in ("surge", "sway"):
            good &= np.isfinite(prep.heading) & np.isfinite(r)
        idx = np.flatnonzero(good)
        pieces.append((i, idx))
        parts["a"].append(sig.acceleration[idx])
        parts["v"].append(sig.velocity[idx])
        parts["tau"].append(tau[idx])
        parts["r"].append(np.nan_to_num(r[idx]))
        parts["heading"].append(np.nan_to_num(prep.heading[idx]))
        for key, name in (("u", "surge"), ("vg", "sway")):
            other = prep.axes.get(name)
            parts[key].append(np.zeros(len(idx)) if other is None else np.nan_to_num(other.velocity[idx]))
        phi, theta = np.nan_to_num(prep.roll[idx]), np.nan_to_num(prep.pitch[idx])
        parts["g"].append(-np.cos(theta) * np.sin(phi) if axis == "roll" else
                          -np.sin(theta) if axis == "pitch" else np.zeros(len(idx)))
    cat = {k: np.concatenate(v) if v else np.zeros(0) for k, v in parts.items()}
    return _Stack(cat["a"], cat["v"], cat["tau"], cat["r"], cat["heading"], cat["u"], cat["vg"], cat["g"], pieces)


def coupling_force(stack: _Stack, axis: str, current_ne: tuple[float, float], inertia: Mapping[str, float]) -> np.ndarray:
    """The rigid-body and added-mass Coriolis terms of the 6-DOF model that reach a
    decoupled axis (sim/rigid_body_rhs.py, r_g = 0, p = q = 0): surge + M_sway r v_r,
    sway - M_surge r u_r, yaw (M_surge - M_sway) u_r v_r (the Munk moment); heave none."""
    cx, cy = body_current(stack.heading, current_ne)
    ur, vr = stack.u_ground - cx, stack.v_ground - cy
    if axis == "surge":
        return inertia["sway"] * stack.r * vr
    if axis == "sway":
        return -inertia["surge"] * stack.r * ur
    if axis == "yaw":
        return (inertia["surge"] - inertia["sway"]) * ur * vr
    return np.zeros_like(stack.a)


def _relative(stack: _Stack, axis: str, current_ne: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(velocity through the water, its rate) of a surge or sway stack for a current."""
    if axis not in ("surge", "sway") or current_ne == (0.0, 0.0):
        return stack.v, stack.a
    cx, cy = body_current(stack.heading, current_ne)
    if axis == "surge":  # du/dt = du_r/dt + c_y r (sim/decoupled.py)
        return stack.v - cx, stack.a - cy * stack.r
    return stack.v - cy, stack.a + cx * stack.r


@dataclass
class _Linear:
    theta: np.ndarray
    cov: np.ndarray
    residual: np.ndarray
    rss: float
    tau_int: float


def _lsq(x: np.ndarray, y: np.ndarray, pieces_len: Sequence[int]) -> _Linear:
    theta, *_ = np.linalg.lstsq(x, y, rcond=None)
    res = y - x @ theta
    n, p = x.shape
    rss = float(res @ res)
    s2 = rss / max(n - p, 1)
    splits = np.cumsum(pieces_len)[:-1]
    tau_int = integrated_autocorrelation(np.split(res, splits))
    xtx_inv = np.linalg.pinv(x.T @ x)
    return _Linear(theta, s2 * tau_int * xtx_inv, res, rss, tau_int)


def _solve(
    stack: _Stack, axis: str, prior: AxisPrior, held: set[str], current_ne: tuple[float, float],
    pieces_len: Sequence[int], inertia: Mapping[str, float] | None,
) -> tuple[dict[str, Estimate], _Linear, np.ndarray]:
    """Fit with the terms in ``held`` at the prior's values. Returns the estimates, the
    linear fit and the prediction of the acceleration."""
    v, a = _relative(stack, axis, current_ne)
    extra = axis in ("heave", *ROTATION)  # heave: W - B (N); roll, pitch: z_g W - z_b B (N m)
    regressors = {"linear": v, "quadratic": v * np.abs(v),
                  "net": np.ones_like(v) if axis == "heave" else stack.restoring}
    prior_values = {"linear": prior.linear, "quadratic": prior.quadratic, "net": prior.net}
    free = [t for t in ("linear", "quadratic", "net") if t not in held and (t != "net" or extra)]
    z = stack.tau.copy()
    if inertia is not None:
        z = z + coupling_force(stack, axis, current_ne, inertia)
    for t in ("linear", "quadratic"):
        if t in held:
            z = z + prior_values[t] * regressors[t]
    if extra and "net" in held:
        z = z + prior.net * regressors["net"]
    x = np.column_stack([z] + [regressors[t] for t in free])
    fit = _lsq(x, a, pieces_len)
    th = fit.theta
    t0 = th[0]
    values = {"inertia": 1.0 / t0 if t0 != 0 else math.inf}
    jac = np.zeros((1 + len(free), len(th)))
    jac[0, 0] = -1.0 / t0**2
    for j, t in enumerate(free, start=1):
        values[t] = th[j] / t0
        jac[j, 0] = -th[j] / t0**2
        jac[j, j] = 1.0 / t0
    cov = jac @ fit.cov @ jac.T
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    est = {"inertia": Estimate(values["inertia"], Z95 * sd[0], True)}
    for j, t in enumerate(free, start=1):
        est[t] = Estimate(values[t], Z95 * sd[j], True)
    for t in ("linear", "quadratic", "net"):
        if t not in est and (t != "net" or extra):
            est[t] = Estimate(prior_values[t], math.nan, False)
    return est, fit, x @ th


def fit_axis(
    preps: Sequence[Prepared],
    taus: Sequence[np.ndarray],
    axis: str,
    prior: AxisPrior,
    settings: FitSettings,
    current_ne: tuple[float, float] = (0.0, 0.0),
    inertia: Mapping[str, float] | None = None,
) -> AxisFit:
    """Fit one axis over every log (``taus``: that axis's smoothed thruster force per log;
    ``inertia``: M of surge and sway for the coupling terms, None to leave them out)."""
    stack = stack_axis(preps, taus, axis)
    n = len(stack.a)
    peak = float(np.percentile(np.abs(stack.v), 95)) if n else 0.0
    empty = AxisFit(axis, False, "", {}, n, 0.0, math.nan, peak)
    missing = [p.missing[axis] for p in preps if axis in p.missing]
    if n < settings.min_points:
        why = missing[0] if missing and n == 0 else f"only {n} usable points (need {settings.min_points})"
        return _with_reason(empty, why)
    if peak < settings.min_speed[axis]:
        unit = "rad/s" if axis in ("yaw", *ROTATION) else "m/s"
        return _with_reason(empty, f"not excited enough: 95th percentile speed {peak:.3f} {unit} "
                                   f"< {settings.min_speed[axis]:g} {unit}")
    pieces_len = [len(idx) for _, idx in stack.pieces]
    if axis in ROTATION:
        # closed loop: the leveller commands a moment from roll/pitch and their rates, which
        # makes the commanded moment collinear with the restoring and damping regressors
        state = np.column_stack([stack.v, stack.restoring])
        coef, *_ = np.linalg.lstsq(state, stack.tau, rcond=None)
        rest = stack.tau - state @ coef
        r2 = 1.0 - float(np.var(rest)) / max(float(np.var(stack.tau)), 1e-18)
        if r2 > settings.max_feedback_r2:
            return _with_reason(empty, f"not identifiable in closed loop: {r2:.0%} of the commanded moment is "
                                       "the leveller's feedback of the angle and rate (the restoring moment needs "
                                       "an open-loop roll/pitch excitation, which missions cannot command)")
    held: set[str] = set()
    while True:
        est, lin, pred = _solve(stack, axis, prior, held, current_ne, pieces_len, inertia)
        weak = [
            (e.half_ci / max(abs(e.value), 1e-12), t)
            for t, e in est.items()
            if t in ("linear", "quadratic") and e.fitted and (e.value > 0.0 or e.half_ci >= abs(e.value))
        ]
        if not weak:
            break
        held.add(max(weak)[1])
    m = est["inertia"]
    v, a = _relative(stack, axis, current_ne)
    t_parts, meas, predicted = [], [], []
    start = 0
    for i, idx in stack.pieces:
        t_parts.append(preps[i].t_s[idx])
        meas.append(a[start : start + len(idx)])
        predicted.append(pred[start : start + len(idx)])
        start += len(idx)
    fit = AxisFit(
        axis, True, "", est, n, n / lin.tau_int, float(np.sqrt(lin.rss / n)), peak, t_parts, meas, predicted
    )
    rigid = prior.rigid
    if not (math.isfinite(m.value) and m.value > 0.0):
        return _with_reason(fit, f"inertia came out {m.value:.3g}: the thrust does not explain the motion")
    if m.half_ci > settings.max_rel_ci * m.value:
        return _with_reason(fit, f"not excited enough: inertia {m.value:.3g} +- {m.half_ci:.2g} "
                                 f"(more than {settings.max_rel_ci:.0%})")
    if m.value < rigid * 0.98:
        return _with_reason(fit, f"inertia {m.value:.3g} below the rigid body's {rigid:.3g}: "
                                 "negative added mass, the data do not fit the model")
    return fit


def _with_reason(fit: AxisFit, reason: str) -> AxisFit:
    return AxisFit(fit.axis, False, reason, fit.terms, fit.points, fit.effective_points, fit.rms_residual,
                   fit.peak_speed, fit.t_s, fit.measured, fit.predicted)


def normalised_cost(fits: Sequence[AxisFit]) -> float:
    """Sum over fitted axes of residual RMS / RMS of the measured acceleration (squared)."""
    total = 0.0
    for f in fits:
        if not f.measured:
            continue
        a = np.concatenate(f.measured)
        e = a - np.concatenate(f.predicted)
        total += float(e @ e) / max(float(a @ a), 1e-12)
    return total


def fit_current(
    preps: Sequence[Prepared], taus: Mapping[str, Sequence[np.ndarray]], priors: Mapping[str, AxisPrior],
    settings: FitSettings,
    inertia: Mapping[str, float] | None = None,
) -> tuple[float, float]:
    """The constant NED current (m/s) that best explains surge and sway together."""
    axes = [a for a in ("surge", "sway") if a in taus]

    def cost(c: np.ndarray) -> float:
        if float(np.hypot(*c)) > settings.max_current_m_s:
            return 1e9
        fits = [fit_axis(preps, taus[a], a, priors[a], settings, (float(c[0]), float(c[1])), inertia) for a in axes]
        return normalised_cost(fits)

    result = minimize(cost, np.zeros(2), method="Nelder-Mead",
                      options={"xatol": 1e-3, "fatol": 1e-7, "initial_simplex": [[0, 0], [0.05, 0], [0, 0.05]]})
    return float(result.x[0]), float(result.x[1])


@dataclass(frozen=True)
class TimeConstant:
    value_s: float
    low_s: float
    high_s: float
    identified: bool
    reason: str
    profile: tuple[tuple[float, float], ...]  # (tc, cost)


@dataclass(frozen=True)
class Identification:
    """Everything fitted from a set of logs."""

    axes: dict[str, AxisFit]
    time_constant: TimeConstant
    current_ne_m_s: tuple[float, float]
    sources: tuple[str, ...]


def identify_logs(
    preps: Sequence[Prepared], vehicle: object, priors: Mapping[str, AxisPrior], settings: FitSettings = FitSettings(),
    prior_tc_s: float = 0.15, thrusters: Sequence[object] | None = None,
) -> Identification:
    """Fit every axis, the thruster time constant (profile over ``settings.tc_grid_s``) and,
    when surge or sway is excited, the current. The coupling terms use the prior file's
    surge and sway inertia first, then the fitted ones. ``thrusters``: per log, the vehicle
    whose thruster chain turns that log's commands into thrust (default ``vehicle``)."""
    g = settings.grid
    present = [a for a in (*AXES, *ROTATION) if any(a in p.axes for p in preps)]
    horizontal = settings.estimate_current and any(a in present for a in ("surge", "sway"))

    def taus_for(tc: float, axes: Sequence[str]) -> dict[str, list[np.ndarray]]:
        chains = thrusters if thrusters is not None else [vehicle] * len(preps)
        full = [wrench(p.log.commands, v, tc, p.t_s) for p, v in zip(preps, chains)]  # type: ignore[arg-type]
        return {a: [smoothed_wrench(p, vehicle, tc, g, a, w) for p, w in zip(preps, full)] for a in axes}

    def fit_all(taus: Mapping[str, Sequence[np.ndarray]], current: tuple[float, float],
                inertia: Mapping[str, float]) -> dict[str, AxisFit]:
        return {a: fit_axis(preps, taus[a], a, priors[a], settings, current, inertia) for a in taus}

    def inertia_of(fits: Mapping[str, AxisFit]) -> dict[str, float]:
        out = {}
        for a in ("surge", "sway"):
            f = fits.get(a)
            out[a] = f.value("inertia") if f is not None and f.excited else priors[a].rigid - priors[a].added
        return out

    inertia = inertia_of({})
    current = (0.0, 0.0)
    taus = taus_for(prior_tc_s, present)
    if horizontal:
        current = fit_current(preps, taus, priors, settings, inertia)
    base = fit_all(taus, current, inertia)
    inertia = inertia_of(base)
    excited = [a for a, f in base.items() if f.excited]
    # time constant: profile of the excited axes' residuals, each in units of its best
    # noise level and counted in effective points (chi-square-like)
    runs_by_tc = [(tc, fit_all(taus_for(tc, excited), current, inertia)) for tc in settings.tc_grid_s]
    floor = {a: min(_rss(fits[a]) / max(fits[a].points, 1) for _, fits in runs_by_tc) for a in excited}
    profile = [
        (tc, sum(_rss(f) / max(floor[a], 1e-18) * f.effective_points / max(f.points, 1) for a, f in fits.items()), fits)
        for tc, fits in runs_by_tc
    ]
    tc_info = _time_constant(profile, prior_tc_s, excited)
    final_taus = taus_for(tc_info.value_s, present)
    if horizontal:
        current = fit_current(preps, final_taus, priors, settings, inertia)
    fits = fit_all(final_taus, current, inertia)
    inertia = inertia_of(fits)
    fits = fit_all(final_taus, current, inertia)
    return Identification(fits, tc_info, current, tuple(p.log.source for p in preps))


def _rss(fit: AxisFit) -> float:
    if not fit.measured:
        return 0.0
    e = np.concatenate(fit.measured) - np.concatenate(fit.predicted)
    return float(e @ e)


def _time_constant(
    profile: list[tuple[float, float, dict[str, AxisFit]]], prior_tc_s: float, excited: list[str]
) -> TimeConstant:
    pairs = tuple((tc, cost) for tc, cost, _ in profile)
    if not excited:
        return TimeConstant(prior_tc_s, math.nan, math.nan, False, "no axis excited", pairs)
    tcs = np.log(np.array([p[0] for p in pairs]))
    costs = np.array([p[1] for p in pairs])
    # a rise of 3.84 above the minimum bounds the 95 % profile interval; the profile is
    # interpolated on a fine grid of log(tc)
    fine = np.linspace(tcs[0], tcs[-1], 400)
    prof = np.interp(fine, tcs, costs)
    best = int(np.argmin(costs))
    value = float(np.exp(tcs[best]))
    if 0 < best < len(tcs) - 1:  # parabola through the three points around the minimum
        x, y = tcs[best - 1 : best + 2], costs[best - 1 : best + 2]
        coef = np.polyfit(x, y, 2)
        if coef[0] > 0:
            value = float(np.exp(np.clip(-coef[1] / (2 * coef[0]), x[0], x[2])))
    inside = np.flatnonzero(prof - prof.min() <= 3.84)
    low, high = float(np.exp(fine[inside[0]])), float(np.exp(fine[inside[-1]]))
    if inside[0] == 0 or inside[-1] == len(fine) - 1 or high / low > 3.0:
        return TimeConstant(prior_tc_s, low, high, False,
                            f"profile too flat: 95 % interval {low:.3g}..{high:.3g} s", pairs)
    return TimeConstant(value, low, high, True, "", pairs)
