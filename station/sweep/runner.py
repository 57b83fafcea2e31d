"""Run a study into a folder, resumably.

    DIR/study.toml          the study file as given
    DIR/versions.json       rov-station, numpy, Dask, pyarrow, Python versions
    DIR/tasks/KEY.parquet   one file per finished task (written as each one arrives)
    DIR/results.parquet     one row per vehicle-run, ordered by point and vehicle
    DIR/summary.md          per point: the mean / median / p95 of the kept metrics
    DIR/*.png               per metric, its distribution per point

A rerun of the same study skips every task whose file exists; a killed study loses only the
tasks in flight.
"""

from __future__ import annotations

import json
import platform
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import station
from station.sweep.engine import Executor
from station.sweep.study import StudyConfig
from station.sweep.tasks import Task, build_tasks, run_task

TaskProgress = Callable[[int, int, int, int], None]  # tasks done, tasks total, runs done, runs total


@dataclass(frozen=True, slots=True)
class StudyOutcome:
    results: Path
    summary: Path
    tasks_total: int
    tasks_run: int
    tasks_skipped: int
    vehicle_runs: int
    figures: tuple[Path, ...]


def _versions() -> dict[str, str]:
    out = {"rov-station": station.__version__, "python": platform.python_version(), "numpy": np.__version__, "pyarrow": pa.__version__}
    try:
        import dask
        import distributed

        out["dask"] = dask.__version__
        out["distributed"] = distributed.__version__
    except ImportError:
        out["dask"] = "not installed"
    return out


def _write_task(folder: Path, key: str, rows: dict[str, list[object]]) -> None:
    tmp = folder / f"{key}.parquet.part"
    pq.write_table(pa.table(rows), tmp)
    tmp.replace(folder / f"{key}.parquet")  # atomic: a killed study never leaves half a task


def run_study(
    study: StudyConfig,
    out: Path,
    executor: Executor,
    *,
    study_file: Path | None = None,
    progress: TaskProgress | None = None,
    tasks: list[Task] | None = None,
) -> StudyOutcome:
    """Run every unfinished task of ``study`` on ``executor`` and assemble the results."""
    out.mkdir(parents=True, exist_ok=True)
    parts = out / "tasks"
    parts.mkdir(exist_ok=True)
    if study_file is not None and study_file.resolve() != (out / "study.toml").resolve():
        shutil.copyfile(study_file, out / "study.toml")
    (out / "versions.json").write_text(json.dumps(_versions(), indent=2) + "\n")

    tasks = build_tasks(study) if tasks is None else tasks
    todo = {t.key: t for t in tasks if not (parts / f"{t.key}.parquet").exists()}
    runs_total = sum(t.count for t in tasks)
    done_tasks = len(tasks) - len(todo)
    done_runs = sum(t.count for t in tasks if t.key not in todo)
    if progress is not None:
        progress(done_tasks, len(tasks), done_runs, runs_total)
    for key, rows in executor.map(run_task, todo):
        _write_task(parts, key, rows)
        done_tasks += 1
        done_runs += todo[key].count
        if progress is not None:
            progress(done_tasks, len(tasks), done_runs, runs_total)

    table = pa.concat_tables([pq.read_table(parts / f"{t.key}.parquet") for t in tasks], promote_options="default")
    table = table.sort_by([("point", "ascending"), ("vehicle", "ascending")])
    results = out / "results.parquet"
    pq.write_table(table, results)
    from station.sweep.summary import write_figures, write_summary

    summary = write_summary(study, table, out / "summary.md")
    figures = write_figures(study, table, out)
    return StudyOutcome(results, summary, len(tasks), len(todo), len(tasks) - len(todo), table.num_rows, tuple(figures))
