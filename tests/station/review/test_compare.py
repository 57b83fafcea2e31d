"""compare: one row per controller, reproducible with the same seed, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import station.cli.review  # noqa: F401 - registers compare
from station.cli.app import app
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.review.batch import BatchSettings
from station.review.compare import CompareSettings, compare, estimate_steady_state, resolve_controllers, write_compare
from station.review.evaluate import AXIS_METRICS, RUN_METRICS, MetricSettings

BATCH = BatchSettings(plant="4dof", physics_dt_s=0.01)
RUNNER = CliRunner()


def _run(seed: int, out: Path, controllers: str = "fsmc,smc,pid") -> dict:  # type: ignore[type-arg]
    result = compare(
        resolve_controllers(controllers),
        load_mission("paper_northbound"),
        load_vehicle("bluerov2_heavy").to_params(),
        CompareSettings(runs=3, perturb=0.3, current_m_s=0.1, seed=seed, duration_s=7.0, batch=BATCH),
    )
    paths = write_compare(result, out)
    assert {p.name for p in paths} == {
        "compare.json",
        "compare.md",
        "envelopes.png",
        "fig4_north_error.png",
        "fig5_yaw.png",
        "gain_k.png",
    }
    doc = json.loads((out / "compare.json").read_text())
    for summary in doc["controllers"].values():
        summary.pop("wall_s")
    return doc


def test_one_row_per_controller_and_reproducible(tmp_path: Path) -> None:
    first = _run(7, tmp_path / "a")
    again = _run(7, tmp_path / "b")
    other = _run(8, tmp_path / "c")
    assert list(first["controllers"]) == ["fsmc", "smc", "pid"]
    assert first == again
    assert first["controllers"] != other["controllers"]
    surge = first["controllers"]["fsmc"]["axes"]["surge"]
    assert set(surge) == {*AXIS_METRICS, "estimate_steady_state_error"}
    assert set(surge["iae"]) == {"mean", "median", "p95"}
    assert surge["iae"]["mean"] > 0
    assert set(first["controllers"]["pid"]["run"]) == {*RUN_METRICS, "final_estimate_error_m"}
    assert first["controllers"]["smc"]["counts"]["runs"] == 3
    assert 1.0 < first["scenario"]["step_amplitude"]["surge"] < 5.0  # the shaped reference, 2 s into the step
    md = (tmp_path / "a" / "compare.md").read_text()
    for table in md.split("\n## ")[1:]:
        rows = [line for line in table.splitlines() if line.startswith("| ") and not line.startswith("| controller")]
        assert [r.split("|")[1].strip() for r in rows] == ["fsmc", "smc", "pid"], table.splitlines()[0]


def test_controllers_see_the_same_vehicles(tmp_path: Path) -> None:
    doc = _run(3, tmp_path, "fsmc,fsmc")
    a, b = doc["controllers"].values()
    assert list(doc["controllers"]) == ["fsmc", "fsmc-2"]
    assert a["axes"] == b["axes"] and a["run"] == b["run"]


def test_nominal_compare_has_no_spread(tmp_path: Path) -> None:
    result = compare(
        resolve_controllers(["smc"]),
        load_mission("paper_yaw"),
        load_vehicle("bluerov2_heavy").to_params(),
        CompareSettings(runs=1, duration_s=8.0, batch=BATCH),
    )
    write_compare(result, tmp_path)
    iae = json.loads((tmp_path / "compare.json").read_text())["controllers"]["smc"]["axes"]["yaw"]["iae"]
    assert iae["mean"] == iae["median"] == iae["p95"] > 0


def test_compare_command(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    result = RUNNER.invoke(
        app,
        [
            "compare",
            "--controllers",
            "fsmc,pid",
            "--mission",
            "depth_step",
            "--runs",
            "2",
            "--duration",
            "4",
            "--plant",
            "4dof",
            "--seed",
            "1",
            "--out",
            str(out),
            "--no-progress",
        ],
    )
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "compare.json").read_text())
    assert list(doc["controllers"]) == ["fsmc", "pid"]
    assert doc["scenario"]["runs"] == 2 and doc["scenario"]["plant"] == "4dof"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--mission", "no_such_mission"], "no_such_mission"),
        (["--mission", "paper_yaw", "--controllers", "fsmc,nope"], "nope"),
        (["--mission", "paper_yaw", "--runs", "0"], "runs = 0"),
        (["--mission", "paper_yaw", "--perturb", "1.5"], "perturb"),
        (["--mission", "paper_yaw", "--plant", "3dof"], "--plant"),
    ],
)
def test_compare_bad_input(args: list[str], needle: str) -> None:
    result = RUNNER.invoke(app, ["compare", *args, "--no-progress"])
    assert result.exit_code == 2
    assert needle in result.output


def test_sim_vehicle_flies_another_plant_with_the_station_model(tmp_path: Path) -> None:
    heavy = load_vehicle("bluerov2_heavy").to_params()
    wu = load_vehicle("bluerov2_heavy_wu2018").to_params()
    specs = resolve_controllers("smc")
    settings = CompareSettings(runs=1, seed=2, duration_s=6.0, batch=BATCH)
    mission = load_mission("paper_northbound")
    same = compare(specs, mission, heavy, settings)
    other = compare(specs, mission, heavy, settings, sim_vehicle=wu)
    assert other.vehicle_name == "bluerov2_heavy" and other.sim_vehicle_name == "bluerov2_heavy_wu2018"
    a = same.outcomes[0].evaluation.axes["iae"][..., 0]
    b = other.outcomes[0].evaluation.axes["iae"][..., 0]
    assert not np.allclose(a, b)
    write_compare(other, tmp_path)
    doc = json.loads((tmp_path / "compare.json").read_text())
    assert doc["scenario"]["sim_vehicle"] == "bluerov2_heavy_wu2018"
    assert "simulator flies bluerov2_heavy_wu2018" in (tmp_path / "compare.md").read_text()


def test_compare_command_sim_vehicle_and_scale(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = ["compare", "--controllers", "smc", "--mission", "depth_step", "--duration", "3", "--plant", "4dof"]
    result = RUNNER.invoke(
        app, [*args, "--sim-vehicle", "bluerov2_heavy_wu2018", "--sim-scale", "damping=0.6", "--out", str(out), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "compare.json").read_text())
    assert doc["scenario"]["sim_vehicle"] == "bluerov2_heavy_wu2018 (scaled)"
    bad = RUNNER.invoke(app, [*args, "--sim-vehicle", "bluerov2", "--no-progress"])
    assert bad.exit_code == 2 and "thrusters" in bad.output


def test_estimate_steady_state_is_the_error_of_what_the_controller_saw() -> None:
    t = np.linspace(0.0, 10.0, 501)
    reference = np.zeros((t.size, 4))
    reference[:, 3] = np.pi - 0.001
    estimate = np.zeros((t.size, 2, 4))
    estimate[:, 0, 0] = 0.03  # 3 cm north, all the time
    estimate[:, 1, 3] = np.where(t >= 5.0, -np.pi + 0.001, 0.0)  # 0.002 rad across the wrap; only the last 5 s count
    own = estimate_steady_state(t, reference, estimate, MetricSettings())
    assert own.shape == (2, 4)
    np.testing.assert_allclose(own[0], [0.03, 0.0, 0.0, np.pi - 0.001], atol=1e-9)
    np.testing.assert_allclose(own[1, 3], 0.002, atol=1e-3)


def test_depth_step_drift_before_bottom_lock_is_the_estimates_not_the_controllers() -> None:
    """From the surface the DVL has no lock: the current carries the vehicle while the estimate
    holds still; the controller then holds its estimate, so the true offset is the estimator's."""
    result = compare(
        resolve_controllers("fsmc"),
        load_mission("depth_step"),
        load_vehicle("bluerov2_heavy").to_params(),
        CompareSettings(runs=1, current_m_s=0.2, seed=1, batch=BATCH),
    )
    o = result.outcomes[0]
    true_sway = float(np.atleast_2d(o.evaluation.axes["steady_state_error"])[0, 1])
    assert o.estimate_steady_state is not None
    own_sway = float(o.estimate_steady_state[0, 1])
    assert true_sway > 0.2  # the current flows east for seconds before the DVL locks
    assert own_sway < 0.02
    assert abs(float(o.final_estimate_error_m[0]) - true_sway) < 0.03


def test_estimate_steady_state_checks_its_window_as_the_metrics_do() -> None:
    """The same checked window as evaluate (a window holding under two samples is an error
    that says so, not an empty slice)."""
    t = np.arange(0.0, 10.0, 0.02)
    ref = np.zeros((t.size, 4))
    est = np.zeros((t.size, 3, 4))
    with pytest.raises(ValueError, match="window 20..30 s holds 0 samples"):
        estimate_steady_state(t, ref, est, MetricSettings(start_s=20.0, end_s=30.0))


def test_a_monte_carlo_keeps_its_drawn_vehicles_and_each_runs_swings() -> None:
    """CompareResult.drawn is the flown cases' numbers (station.review.compare.drawn_vehicles),
    so a page shows those; ControllerOutcome.limit_cycle_swings one count per run and axis."""
    from station.review.compare import drawn_vehicles
    from station.review.ensemble import EnsembleSpread, ensemble_cases

    vehicle = load_vehicle("bluerov2_heavy").to_params()
    settings = CompareSettings(runs=3, seed=2, duration_s=3.0, spread=EnsembleSpread(), batch=BatchSettings(plant="4dof"))
    result = compare(resolve_controllers(["smc"]), load_mission("paper_yaw"), vehicle, settings)
    cases = ensemble_cases(vehicle, 3, EnsembleSpread(), seed=2)
    assert result.drawn is not None and np.array_equal(result.drawn, drawn_vehicles(vehicle, cases))
    q0 = np.asarray(vehicle.quadratic_damping)
    assert result.drawn[1, 1] == pytest.approx(cases[1].params.quadratic_damping[1] / q0[1])
    assert result.drawn[2, 4] == pytest.approx(cases[2].params.mass_kg / vehicle.mass_kg)
    assert tuple(result.drawn[0, 5:]) == cases[0].current_ned_m_s[:2]
    assert result.outcomes[0].limit_cycle_swings is not None and result.outcomes[0].limit_cycle_swings.shape == (3, 4)
