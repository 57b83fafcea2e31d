"""``identify.md``: what was fitted, how well, and the plots behind it (matplotlib, Agg).

Per axis one figure: the measured body velocity against the replay with the identified
file and with the prior file (top), and the equation-error residual of the fit, measured
minus predicted acceleration (bottom).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from station.identify.pipeline import Result
from station.identify.prepare import AXES, ROTATION, VELOCITY_NAMES
from station.identify.vehicle_file import KEYS, RIGID

TERM_UNITS = {"inertia": "kg | kg m^2", "linear": "N s/m | N m s/rad", "quadratic": "N s^2/m^2 | N m s^2/rad^2",
              "net": "N"}


def _plot_axis(result: Result, axis: str, path: Path) -> Path:
    fig = Figure(figsize=(8.0, 5.0), dpi=100)
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True)
    t0 = result.preps[0].t_s[0]
    for i, prep in enumerate(result.preps):
        sig = prep.axes.get(axis)
        if sig is None:
            continue
        t = prep.t_s - t0
        measured = np.where(sig.good, sig.velocity, np.nan)
        top.plot(t, measured, color="black", lw=1.0, label="measured" if i == 0 else None)
        top.plot(t, result.replay_identified[i].velocity[axis], color="tab:blue", lw=0.9,
                 label="replay, identified file" if i == 0 else None)
        top.plot(t, result.replay_prior[i].velocity[axis], color="tab:orange", lw=0.9, alpha=0.8,
                 label="replay, prior file" if i == 0 else None)
    fit = result.ident.axes.get(axis)
    if fit is not None:
        for t, a, p in zip(fit.t_s, fit.measured, fit.predicted):
            bottom.plot(t - t0, a - p, ".", ms=1.5, color="tab:red")
    top.set_ylabel(VELOCITY_NAMES[axis])
    top.legend(loc="upper right", fontsize=7)
    bottom.set_ylabel("accel. residual (m/s^2 | rad/s^2)")
    bottom.set_xlabel("time (s) from the first log's start")
    top.set_title(f"{axis}: measured and replayed velocity; fit residual")
    fig.subplots_adjust(left=0.12, right=0.98, top=0.93, bottom=0.1, hspace=0.1)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, metadata={"Software": None})
    return path


def _fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.4g}"


def write_report(result: Result, directory: Path, *, written: Path | None, command: str) -> Path:
    """Write ``directory/identify.md`` and its figures; returns the page's path."""
    directory.mkdir(parents=True, exist_ok=True)
    ident = result.ident
    lines = [
        "# Identification report",
        "",
        f"Command: `{command}`",
        "",
        "Logs: " + ", ".join(f"`{s}`" for s in ident.sources),
        "",
        f"Prior vehicle file: `{result.prior.name}`. Identified file: "
        + (f"`{written}`" if written is not None else "**not written**") + ".",
        "",
        f"**Verdict**: {result.verdict()}.",
        "",
        "## Per axis",
        "",
        "| axis | excited | term | key | identified | 95 % CI | prior |",
        "|---|---|---|---|---|---|---|",
    ]
    prior_data = result.prior.model_dump()
    for axis in (*AXES, *ROTATION):
        fit = ident.axes.get(axis)
        if fit is None:
            missing = next((p.missing[axis] for p in result.preps if axis in p.missing), "no data")
            lines.append(f"| {axis} | no: {missing} | | | | | |")
            continue
        if not fit.excited:
            lines.append(f"| {axis} | no: {fit.reason} | | | | | |")
            continue
        added_key, lin_key, quad_key = KEYS[axis]
        index = RIGID[axis]
        rigid = result.prior.mass_kg if index < 0 else result.prior.inertia_kg_m2[index]
        m = fit.terms["inertia"]
        lines.append(f"| {axis} | yes ({fit.points} points, {fit.effective_points:.0f} effective) | added mass | "
                     f"{added_key} | {_fmt(rigid - m.value)} | +-{_fmt(m.half_ci)} | "
                     f"{_fmt(prior_data['added_mass'][added_key])} |")
        for term, table, key in (("linear", "linear_damping", lin_key), ("quadratic", "quadratic_damping", quad_key)):
            e = fit.terms[term]
            shown = f"{_fmt(e.value)}" if e.fitted else "held at prior (not significant)"
            lines.append(f"| | | {term} damping | {key} | {shown} | "
                         f"{'+-' + _fmt(e.half_ci) if e.fitted else '-'} | {_fmt(prior_data[table][key])} |")
        if axis == "heave":
            e = fit.terms["net"]
            lines.append(f"| | | weight - buoyancy (N) | buoyancy_n | W-B = {_fmt(e.value)} "
                         f"({'heavy' if e.value > 0 else 'buoyant'}) | +-{_fmt(e.half_ci)} | "
                         f"W-B = {_fmt(result.prior.weight_n - result.prior.buoyancy_n)} |")
        if axis in ROTATION:
            e = fit.terms["net"]
            p = result.prior
            lines.append(f"| | | restoring z_g W - z_b B (N m) | r_b_m[2] | {_fmt(e.value)} | "
                         f"{'+-' + _fmt(e.half_ci) if e.fitted else '-'} | "
                         f"{_fmt(p.r_g_m[2] * p.weight_n - p.r_b_m[2] * p.buoyancy_n)} |")
    tc = ident.time_constant
    cn, ce = ident.current_ne_m_s
    lines += [
        "",
        "Roll and pitch: fitted where the log moved them and reported here, never written to the file: "
        "the replay does not fly them (4-DOF, held level), so nothing validates them; in closed loop the "
        "leveller's feedback makes their restoring moment unidentifiable.",
        "",
        f"Thruster time constant: {tc.value_s:.3g} s"
        + (f" (95 % CI {tc.low_s:.3g}..{tc.high_s:.3g} s)" if tc.identified else f" kept from the prior ({tc.reason})"),
        "",
        f"Current (estimated, NED): north {cn:+.3f} m/s, east {ce:+.3f} m/s.",
        "",
        "## Replay (normalised RMS error of the body velocity, 5 s horizons)",
        "",
        "| axis | identified | prior |",
        "|---|---|---|",
    ]
    for axis in AXES:
        lines.append(f"| {axis} | {_fmt(result.nrmse_identified[axis])} | {_fmt(result.nrmse_prior[axis])} |")
    lines += ["", "## Figures", ""]
    for axis in AXES:
        if axis in ident.axes:
            path = _plot_axis(result, axis, directory / "identify" / f"{axis}.png")
            lines.append(f"![{axis}](identify/{path.name})")
            lines.append("")
    page = directory / "identify.md"
    page.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return page
