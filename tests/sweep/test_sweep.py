"""The sweep engine: the same study in this process and on Dask gives the same table; a worker
killed mid-study costs only its tasks; a rerun skips finished tasks; bad studies are named."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from station.sweep.engine import DaskExecutor, open_executor
from station.sweep.runner import run_study
from station.sweep.study import StudyConfig, load_study
from station.sweep.tasks import build_tasks, design_points

SMALL_STUDY = """
name = "small"
missions = ["depth_step"]
duration_s = 3.0
seed = 3
vehicles_per_point = 6
vehicles_per_task = 3
metrics = ["heave.iae", "heave.max_abs_error", "run.diverged", "run.chatter_tv_per_s"]

[factors]
damping_scale = [0.6, 1.0]
perturb = [0.3]
current_m_s = [0.1]

[[controllers]]
name = "fsmc"
[controllers.gains]
"heave.k_max" = [1.0, 3.0]

[[controllers]]
name = "smc"
"""


def _study(tmp_path: Path, text: str = SMALL_STUDY, name: str = "study.toml") -> tuple[StudyConfig, Path]:
    path = tmp_path / name
    path.write_text(text)
    return load_study(path), path


def _rows(path: Path) -> dict[str, list[object]]:
    return pq.read_table(path).to_pydict()


def test_design_grid_and_common_random_numbers(tmp_path: Path) -> None:
    study, _ = _study(tmp_path)
    points = design_points(study)
    # fsmc: 2 gains x 2 damping; smc: 2 damping
    assert [(p.controller, dict(p.gains).get("heave.k_max"), dict(p.factors)["damping_scale"]) for p in points] == [
        ("fsmc", 1.0, 0.6),
        ("fsmc", 1.0, 1.0),
        ("fsmc", 3.0, 0.6),
        ("fsmc", 3.0, 1.0),
        ("smc", None, 0.6),
        ("smc", None, 1.0),
    ]
    tasks = build_tasks(study)
    assert len(tasks) == 12 and len({t.key for t in tasks}) == 12
    # every controller flies the same vehicles at the same factors
    seeds = {
        (dict(t.point.factors)["damping_scale"], t.point.controller, dict(t.point.gains).get("heave.k_max")): t.ensemble_seed
        for t in tasks
    }
    assert seeds[(0.6, "fsmc", 1.0)] == seeds[(0.6, "fsmc", 3.0)] == seeds[(0.6, "smc", None)]
    assert seeds[(0.6, "smc", None)] != seeds[(1.0, "smc", None)]
    # gains reach the controller
    gains = {t.controller.heave.k_max for t in tasks if t.point.controller == "fsmc"}  # type: ignore[union-attr]
    assert gains == {1.0, 3.0}


def test_same_table_in_process_and_on_two_local_workers_and_whatever_the_cut(tmp_path: Path) -> None:
    study, path = _study(tmp_path)
    with open_executor(workers=0) as ex:
        serial = run_study(study, tmp_path / "serial", ex, study_file=path)
    with open_executor(workers=2) as ex:
        assert isinstance(ex, DaskExecutor) and ex.workers == 2
        dask_run = run_study(study, tmp_path / "dask", ex, study_file=path)
    a, b = _rows(serial.results), _rows(dask_run.results)
    assert serial.vehicle_runs == dask_run.vehicle_runs == 36
    assert a.keys() == b.keys()
    for col in a:
        assert a[col] == b[col] or np.allclose(np.asarray(a[col], float), np.asarray(b[col], float), equal_nan=True), col
    assert len(set(a["noise_seed"])) == 12  # 6 vehicles x 2 factor levels, shared by the controllers

    # cut into tasks of 2 instead of 3: the same vehicles, the same rows
    recut = study.model_copy(update={"vehicles_per_task": 2})
    with open_executor(workers=0) as ex:
        other = run_study(recut, tmp_path / "recut", ex)
    c = _rows(other.results)
    for col in ("heave.iae", "noise_seed", "vehicle", "point"):
        assert np.allclose(np.asarray(a[col], float), np.asarray(c[col], float), equal_nan=True), col
    summary = (tmp_path / "serial" / "summary.md").read_text()
    assert "| 0: fsmc depth_step" in summary and "heave.iae" in summary
    assert (tmp_path / "serial" / "study.toml").read_text() == SMALL_STUDY
    assert (tmp_path / "serial" / "heave_iae.png").stat().st_size > 1000


def test_rerun_skips_finished_tasks_and_redoes_only_the_missing(tmp_path: Path) -> None:
    study, _ = _study(tmp_path)
    out = tmp_path / "out"
    with open_executor(workers=0) as ex:
        first = run_study(study, out, ex)
        assert (first.tasks_run, first.tasks_skipped) == (12, 0)
        again = run_study(study, out, ex)
        assert (again.tasks_run, again.tasks_skipped) == (0, 12)
        victim = sorted((out / "tasks").glob("*.parquet"))[4]
        victim.unlink()
        third = run_study(study, out, ex)
        assert (third.tasks_run, third.tasks_skipped) == (1, 11)
    assert _rows(first.results) == _rows(third.results)


def test_a_worker_killed_mid_study_costs_only_its_tasks(tmp_path: Path) -> None:
    """A scheduler started apart (as on a lab machine), reached by address; one worker
    process is SIGKILLed after the first task lands; every row still arrives."""
    from distributed import LocalCluster

    text = SMALL_STUDY.replace("vehicles_per_point = 6", "vehicles_per_point = 8").replace(
        "vehicles_per_task = 3", "vehicles_per_task = 2"
    )
    study, _ = _study(tmp_path, text)
    killed: list[int] = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None) as cluster:
        with open_executor(cluster=cluster.scheduler_address) as ex:
            assert isinstance(ex, DaskExecutor)
            pids = list(ex.worker_pids().values())
            lock = threading.Lock()

            def progress(done: int, total: int, runs: int, runs_total: int) -> None:
                with lock:
                    if done >= 1 and not killed:
                        os.kill(pids[0], signal.SIGKILL)
                        killed.append(pids[0])

            outcome = run_study(study, tmp_path / "out", ex, progress=progress)
    assert killed, "the worker was never killed: the test proved nothing"
    assert outcome.vehicle_runs == 6 * 8 and outcome.tasks_total == 24
    rows = _rows(outcome.results)
    assert sorted(zip(rows["point"], rows["vehicle"])) == [(p, v) for p in range(6) for v in range(8)]
    assert all(np.isfinite(rows["heave.iae"]))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(Path(sys.executable).with_name("rov-station")), *args], capture_output=True, text=True, cwd=cwd, timeout=280
    )


def test_cli_runs_a_study_in_process_and_names_bad_input(tmp_path: Path) -> None:
    _, path = _study(
        tmp_path,
        SMALL_STUDY.replace("vehicles_per_point = 6", "vehicles_per_point = 2").replace(
            "vehicles_per_task = 3", "vehicles_per_task = 2"
        ),
    )
    done = _cli("sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "0", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert str(tmp_path / "o" / "results.parquet") in done.stdout
    assert "6 tasks run, 0 already done" in done.stderr
    again = _cli("sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "0", cwd=tmp_path)
    assert again.returncode == 0 and "0 tasks run, 6 already done" in again.stderr

    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL_STUDY.replace('"heave.k_max"', '"depth.k_max"'))
    result = _cli("sweep", str(bad), "--out", str(tmp_path / "b"), "--workers", "0", cwd=tmp_path)
    assert result.returncode == 2 and "bad.toml" in result.stderr and "depth.k_max" in result.stderr
    assert not (tmp_path / "b").exists()

    wrong_gain = tmp_path / "wrong_gain.toml"
    wrong_gain.write_text(SMALL_STUDY.replace('"heave.k_max"', '"heave.kp"'))
    result = _cli("sweep", str(wrong_gain), "--out", str(tmp_path / "w"), "--workers", "0", cwd=tmp_path)
    assert result.returncode == 2 and "has no gain 'kp'" in result.stderr

    result = _cli("sweep", str(path), "--out", str(tmp_path / "n"), "--workers", "-1", cwd=tmp_path)
    assert result.returncode == 2 and "--workers -1" in result.stderr


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("perturb = [0.3]", "perturb = [1.5]"), r"factors.perturb\[0\] = 1.5"),
        (('kind = "grid"', 'kind = "random"'), "design.samples"),
    ],
)
def test_study_validation_names_the_key(tmp_path: Path, change: tuple[str, str], message: str) -> None:
    from station.config.base import ConfigError

    text = SMALL_STUDY.replace("[factors]", '[design]\nkind = "grid"\n\n[factors]')
    path = tmp_path / "s.toml"
    path.write_text(text.replace(*change, 1))
    with pytest.raises(ConfigError, match=message):
        load_study(path)


def test_a_batch_cut_into_chunks_equals_the_single_batch() -> None:
    from station.config.controller import load_controller
    from station.config.mission import load_mission
    from station.config.vehicle import load_vehicle
    from station.paths import shipped
    from station.review.batch import BatchSettings, monte_carlo_cases, run_batch
    from station.sweep.batches import run_batch_on
    from station.sweep.engine import InProcessExecutor

    params = load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()
    cases = monte_carlo_cases(params, 5, perturb=0.3, current_m_s=0.2, seed=4)
    mission, controller, batch = load_mission("depth_step"), load_controller("fsmc"), BatchSettings()
    whole = run_batch(mission, controller, cases, batch, nominal=params, duration_s=4.0)
    parts = run_batch_on(InProcessExecutor(), mission, controller, cases, batch, nominal=params, duration_s=4.0, chunk=2)
    assert parts.position.shape == whole.position.shape == (whole.t_s.size, 5, 4)
    assert whole.attitude is not None and parts.attitude is not None  # every chunk's, not the first's alone
    for name in ("position", "estimate", "s", "k", "force", "commands", "saturated", "failsafe_events", "attitude"):
        np.testing.assert_array_equal(getattr(parts, name), getattr(whole, name), err_msg=name)
    with pytest.raises(ValueError, match="chunk = 0"):
        run_batch_on(InProcessExecutor(), mission, controller, cases, batch, nominal=params, chunk=0)


def test_compare_monte_carlo_on_a_local_worker_matches_in_process(tmp_path: Path) -> None:
    """One worker process: the batches cross a process boundary (what could differ); several
    workers sharing a study's tasks is test_same_table_in_process_and_on_two_local_workers_..."""
    import json

    args = ["compare", "--mission", "depth_step", "--controllers", "fsmc,smc", "--runs", "4", "--duration", "4", "--no-progress"]
    here = _cli(*args, "--out", str(tmp_path / "here"), cwd=tmp_path)
    assert here.returncode == 0, here.stderr
    there = _cli(*args, "--out", str(tmp_path / "dask"), "--workers", "1", cwd=tmp_path)
    assert there.returncode == 0, there.stderr
    assert "LocalCluster, 1 worker process on" in there.stderr

    def load(folder: str) -> dict[str, object]:
        doc = json.loads((tmp_path / folder / "compare.json").read_text())
        for summary in doc["controllers"].values():
            summary.pop("wall_s")
        return doc

    assert load("here") == load("dask")
    bad = _cli(*args, "--out", str(tmp_path / "bad"), "--workers", "-2", cwd=tmp_path)
    assert bad.returncode == 2 and "--workers -2" in bad.stderr


def test_results_generator_takes_the_engine_options(tmp_path: Path) -> None:
    """`python -m station.review.results --cluster/--workers` are parsed and checked (a full
    run takes minutes: the page's engine path is the compare/tuning one tested above)."""
    from station.review.results import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--workers", "-3", "--docs", str(tmp_path)])
    assert exit_info.value.code == 2
    assert not any(tmp_path.iterdir())


def test_the_same_caller_keys_in_two_calls_never_share_a_result() -> None:
    """Every controller's chunk 0 and every tuning round's group 0 reuse their keys: on Dask
    (one scheduler for the whole run) each call must still get its own results."""
    with open_executor(workers=1) as ex:
        first = dict(ex.map(abs, {"000000": -1, "000001": -2}))
        second = dict(ex.map(abs, {"000000": -7, "000001": -8}))
    assert first == {"000000": 1, "000001": 2} and second == {"000000": 7, "000001": 8}
