"""PNG figures of runs and comparisons (matplotlib, Agg; no pyplot global state).

Every function writes one file and returns its path. Time in seconds; positions in the
earth frame, headings shown in degrees, everything else in SI units.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from station.control.types import AXES

POSITION_LABELS = ("north (m)", "east (m)", "depth (m)", "heading (deg)")
ERROR_LABELS = ("north error (m)", "east error (m)", "depth error (m)", "heading error (deg)")
FORCE_LABELS = ("F surge (N)", "F sway (N)", "F heave (N)", "N yaw (N m)")
COLOURS = {"fsmc": "tab:blue", "smc": "tab:orange", "pid": "tab:green"}
DPI = 110


def _figure(rows: int, cols: int = 1, height: float = 2.0) -> tuple[Figure, np.ndarray]:
    """A figure with a fixed layout (constrained layout triples the drawing time)."""
    total = 0.6 + height * rows
    fig = Figure(figsize=(8.0, total), dpi=DPI)
    FigureCanvasAgg(fig)
    fig.subplots_adjust(
        left=0.11 if cols == 1 else 0.09,
        right=0.98,
        bottom=0.45 / total,
        top=1.0 - 0.45 / total,
        hspace=0.12,
        wspace=0.3,
    )
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    return fig, axes


def _save(fig: Figure, path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, metadata={"Software": None})
    return path


def _shown(axis: int, values: np.ndarray) -> np.ndarray:
    """Headings and heading errors in degrees for display; others unchanged."""
    return np.degrees(values) if axis == 3 else values


def _colour(name: str, index: int) -> str:
    return COLOURS.get(name, f"C{index}")


def _unwrap(angle: np.ndarray) -> np.ndarray:
    """np.unwrap over the finite samples only: one NaN (a signal not yet received) would
    otherwise turn the whole unwrapped series into NaN."""
    out = np.array(angle, dtype=float)
    finite = np.isfinite(out)
    out[finite] = np.unwrap(out[finite])
    return out


def tracking(path: Path | str, t_s: np.ndarray, reference: np.ndarray, position: np.ndarray, title: str = "") -> Path:
    """Setpoint vs actual per axis. reference, position: (T, 4) earth frame."""
    fig, axes = _figure(4)
    for i in range(4):
        ax = axes[i, 0]
        ref, pos = reference[:, i], position[:, i]
        if i == 3:
            ref, pos = _unwrap(ref), _unwrap(pos)
        ax.plot(t_s, _shown(i, ref), "k--", lw=1.0, label="setpoint")
        ax.plot(t_s, _shown(i, pos), lw=1.2, label="actual")
        ax.set_ylabel(POSITION_LABELS[i])
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or "setpoint vs actual")
    return _save(fig, path)


def errors(path: Path | str, t_s: np.ndarray, error: np.ndarray, title: str = "") -> Path:
    """Tracking error per axis, (T, 4), measured minus desired."""
    fig, axes = _figure(4)
    for i in range(4):
        axes[i, 0].plot(t_s, _shown(i, error[:, i]), lw=1.0)
        axes[i, 0].axhline(0.0, color="k", lw=0.5)
        axes[i, 0].set_ylabel(ERROR_LABELS[i])
        axes[i, 0].grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or "tracking error")
    return _save(fig, path)


def sliding(path: Path | str, t_s: np.ndarray, s: np.ndarray, k: np.ndarray, title: str = "") -> Path:
    """Sliding variable s and reaching gain k per axis, (T, 4) each."""
    fig, axes = _figure(4, 2)
    for i, name in enumerate(AXES):
        axes[i, 0].plot(t_s, s[:, i], lw=1.0)
        axes[i, 0].set_ylabel(f"s {name}")
        axes[i, 1].plot(t_s, k[:, i], lw=1.0, color="tab:red")
        axes[i, 1].set_ylabel(f"k {name} (1/s)")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    fig.suptitle(title or "sliding variable s and reaching gain k")
    return _save(fig, path)


def thrusters(path: Path | str, t_s: np.ndarray, commands: np.ndarray, names: Sequence[str], title: str = "") -> Path:
    """Normalised thruster commands (T, n) in [-1, 1]."""
    fig, axes = _figure(2, height=2.6)
    n = commands.shape[1]
    half = (n + 1) // 2
    for row, idx in enumerate((range(half), range(half, n))):
        for j in idx:
            axes[row, 0].plot(t_s, commands[:, j], lw=0.8, label=names[j] if j < len(names) else str(j))
        axes[row, 0].set_ylabel("command (-1..1)")
        axes[row, 0].set_ylim(-1.05, 1.05)
        axes[row, 0].grid(alpha=0.3)
        axes[row, 0].legend(loc="upper right", fontsize=7, ncol=4)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or "thruster commands")
    return _save(fig, path)


def loop_timing(path: Path | str, t_s: np.ndarray, compute_s: np.ndarray, lateness_s: np.ndarray, title: str = "") -> Path:
    """Tick compute time and lateness, shown in microseconds."""
    fig, axes = _figure(2)
    axes[0, 0].plot(t_s, compute_s * 1e6, lw=0.6)
    axes[0, 0].set_ylabel("compute (us)")
    axes[1, 0].plot(t_s, lateness_s * 1e6, lw=0.6, color="tab:purple")
    axes[1, 0].set_ylabel("lateness (us)")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or "loop timing")
    return _save(fig, path)


def envelopes(
    path: Path | str,
    t_s: np.ndarray,
    bands: Mapping[str, np.ndarray],
    title: str = "",
    axes_shown: Sequence[int] = (0, 1, 2, 3),
) -> Path:
    """Error envelopes per controller: bands[name] is (3, T, 4) = (p5, median, p95)."""
    fig, axes = _figure(len(axes_shown))
    for row, i in enumerate(axes_shown):
        ax = axes[row, 0]
        for j, (name, band) in enumerate(bands.items()):
            colour = _colour(name, j)
            ax.fill_between(t_s, _shown(i, band[0, :, i]), _shown(i, band[2, :, i]), color=colour, alpha=0.2)
            ax.plot(t_s, _shown(i, band[1, :, i]), color=colour, lw=1.2, label=name)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(ERROR_LABELS[i])
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or "error envelopes: median and 5-95 % band")
    return _save(fig, path)


def axis_comparison(
    path: Path | str,
    t_s: np.ndarray,
    series: Mapping[str, np.ndarray],
    axis: int,
    title: str,
    reference: np.ndarray | None = None,
    error: bool = True,
) -> Path:
    """One axis for several controllers: series[name] is (T,) error (or position)."""
    fig, axes = _figure(1, height=3.4)
    ax = axes[0, 0]
    if reference is not None:
        ref = _unwrap(reference) if axis == 3 else reference
        ax.plot(t_s, _shown(axis, ref), "k--", lw=1.0, label="setpoint")
    for j, (name, values) in enumerate(series.items()):
        shown = _unwrap(values) if (axis == 3 and not error) else values
        ax.plot(t_s, _shown(axis, shown), color=_colour(name, j), lw=1.3, label=name)
    if error:
        ax.axhline(0.0, color="k", lw=0.5)
    ax.set_ylabel(ERROR_LABELS[axis] if error else POSITION_LABELS[axis])
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def gains(path: Path | str, t_s: np.ndarray, k: Mapping[str, np.ndarray], title: str = "") -> Path:
    """Reaching-law gain k per axis (T, 4) for each controller that has one."""
    fig, axes = _figure(4)
    for i, name in enumerate(AXES):
        for j, (ctrl, values) in enumerate(k.items()):
            axes[i, 0].plot(t_s, values[:, i], color=_colour(ctrl, j), lw=1.1, label=ctrl)
        axes[i, 0].set_ylabel(f"k {name} (1/s)")
        axes[i, 0].grid(alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(title or "reaching-law gain k")
    return _save(fig, path)
