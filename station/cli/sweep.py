"""``rov-station sweep STUDY.toml --out DIR``: a study on Dask (local by default), resumable."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from station.cli.app import app
from station.cli.common import EXIT_FAILURE, bad_input, config_error, stderr_is_tty
from station.config.base import ConfigError

CLUSTER_HELP = "Dask scheduler address (tcp://HOST:8786); default: an in-process LocalCluster on 127.0.0.1."
WORKERS_HELP = "Worker processes of the LocalCluster (default: the CPU count); 0 runs in this process without Dask."


@app.command("sweep")
def sweep_command(
    study: Annotated[Path, typer.Argument(help="Study file (TOML; see configs/studies/).")],
    out: Annotated[Path, typer.Option(help="Output folder: results.parquet, summary.md, figures, tasks/.")],
    cluster: Annotated[str | None, typer.Option(help=CLUSTER_HELP)] = None,
    workers: Annotated[int | None, typer.Option(help=WORKERS_HELP)] = None,
    progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
) -> None:
    """Run a study (controllers x gains x vehicles x currents x missions) as vectorised batches of
    vehicles on Dask; rerunning skips finished tasks."""
    from station.sweep.engine import check_workers, open_executor
    from station.sweep.runner import run_study
    from station.sweep.study import load_study
    from station.sweep.tasks import build_tasks

    try:
        check_workers(workers)
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    if out.exists() and not out.is_dir():
        raise bad_input(f"--out {out}: exists and is not a folder")
    try:
        config = load_study(study)
        tasks = build_tasks(config)
    except ConfigError as exc:
        raise config_error(exc) from None
    except (ValueError, OSError) as exc:
        raise bad_input(f"{study}: {exc}") from None

    console = Console(stderr=True)
    try:
        with open_executor(cluster, workers) as executor:
            console.print(f"sweep {config.name}: {len(tasks)} tasks on {executor.description}")
            if executor.dashboard:
                console.print(f"Dask dashboard: {executor.dashboard}")
            with Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[runs]}"),
                TimeElapsedColumn(),
                TimeRemainingColumn(),
                console=console,
                disable=not (progress and stderr_is_tty()),
            ) as bar:
                handle = bar.add_task("tasks", total=len(tasks), runs="")

                def tick(done: int, total: int, runs_done: int, runs_total: int) -> None:
                    elapsed = bar.tasks[0].elapsed or 0.0
                    rate = f", {runs_done / elapsed:,.1f} runs/s" if elapsed > 0 and runs_done else ""
                    bar.update(handle, completed=done, total=total, runs=f"{runs_done}/{runs_total} vehicle-runs{rate}")

                outcome = run_study(config, out, executor, study_file=study, progress=tick, tasks=tasks)
    except RuntimeError as exc:
        typer.echo(f"rov-station: error: {exc}", err=True)
        raise typer.Exit(EXIT_FAILURE) from None
    except OSError as exc:
        raise bad_input(f"--cluster {cluster}: {exc}" if cluster else str(exc)) from None
    typer.echo(str(outcome.results))
    typer.echo(str(outcome.summary))
    typer.echo(
        f"{outcome.vehicle_runs} vehicle-runs; {outcome.tasks_run} tasks run, {outcome.tasks_skipped} already done",
        err=True,
    )
