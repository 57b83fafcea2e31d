"""summary.md and the figures of a study: per point, the distribution of each kept metric."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from station.sweep.study import StudyConfig

DEFAULT_SUMMARY = (
    "surge.iae",
    "sway.iae",
    "heave.iae",
    "yaw.iae",
    "heave.steady_state_error",
    "run.saturation_fraction",
    "run.chatter_tv_per_s",
    "run.diverged",
)
PARAMETER_COLUMNS = ("point", "controller", "mission")


def summary_metrics(study: StudyConfig, table: pa.Table) -> list[str]:
    names = list(study.metrics) if study.metrics is not None else [m for m in DEFAULT_SUMMARY if m in table.column_names]
    return [m for m in names if m in table.column_names]


def _point_labels(table: pa.Table) -> dict[int, str]:
    cols = [
        c
        for c in table.column_names
        if c.startswith("gain.") or c in ("damping_scale", "mass_scale", "added_mass_scale", "current_m_s", "perturb")
    ]
    points = table.column("point").to_numpy()
    labels: dict[int, str] = {}
    data = {c: table.column(c).to_pylist() for c in ("controller", "mission", *cols)}
    for row, p in enumerate(points.tolist()):
        if p in labels:
            continue
        varying = [f"{c}={data[c][row]:g}" for c in cols if len(set(data[c])) > 1 and data[c][row] is not None]
        labels[p] = " ".join([str(data["controller"][row]), str(data["mission"][row]), *varying])
    return labels


def _stats(values: np.ndarray) -> str:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return "-"
    return f"{finite.mean():.3g} / {np.median(finite):.3g} / {np.percentile(finite, 95):.3g}"


def write_summary(study: StudyConfig, table: pa.Table, path: Path) -> Path:
    """One table: a row per point, a column per kept metric (mean / median / p95 over runs)."""
    metrics = summary_metrics(study, table)
    points = table.column("point").to_numpy()
    labels = _point_labels(table)
    lines = [
        f"# Study {study.name}",
        "",
        study.description or "",
        "",
        f"{len(labels)} points x {study.vehicles_per_point} vehicles = {table.num_rows} vehicle-runs; seed {study.seed};"
        f" station model {study.vehicle}, simulated vehicle {study.sim_vehicle or study.vehicle}."
        " Cells: mean / median / p95 over the point's vehicles. Every row is in results.parquet.",
        "",
        "| point | " + " | ".join(metrics) + " |",
        "|---|" + "---|" * len(metrics),
    ]
    columns = {m: table.column(m).to_numpy(zero_copy_only=False).astype(float) for m in metrics}
    for p, label in sorted(labels.items()):
        mask = points == p
        lines.append(f"| {p}: {label} | " + " | ".join(_stats(columns[m][mask]) for m in metrics) + " |")
    path.write_text("\n".join(lines) + "\n")
    return path


def write_figures(study: StudyConfig, table: pa.Table, out: Path, *, limit: int = 6) -> list[Path]:
    """A box plot per kept metric (up to ``limit``), one box per point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = table.column("point").to_numpy()
    labels = _point_labels(table)
    order = sorted(labels)
    paths = []
    for metric in summary_metrics(study, table)[:limit]:
        values = table.column(metric).to_numpy(zero_copy_only=False).astype(float)
        data = [values[(points == p) & np.isfinite(values)] for p in order]
        fig, ax = plt.subplots(figsize=(max(6.0, 0.5 * len(order) + 3), 4.0))
        ax.boxplot([d if d.size else np.array([np.nan]) for d in data], showfliers=True)
        ax.set_xticks(range(1, len(order) + 1), [str(p) for p in order])
        ax.set_xlabel("point (summary.md names them)")
        ax.set_ylabel(metric)
        ax.set_title(f"{study.name}: {metric}")
        fig.tight_layout()
        path = out / f"{metric.replace('.', '_')}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        paths.append(path)
    return paths
