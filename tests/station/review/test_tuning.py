"""The tuning procedure: same budget for every controller, never worse than the shipped
gains on its own cost, repeatable, and its files load back."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from station.config.controller import load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.review.batch import BatchSettings, monte_carlo_cases, nominal_case, run_batch
from station.review.evaluate import evaluate
from station.review.tuning import (
    TUNED_GAINS,
    TuningSettings,
    _apply,
    controller_toml,
    run_cost,
    tune_controller,
    write_tuned,
)

BATCH = BatchSettings(plant="4dof", physics_dt_s=0.01)
SMALL = TuningSettings(random_candidates=2, refine_candidates=1, vehicles=2, seed=3)


@pytest.fixture(scope="module")
def vehicle():  # type: ignore[no-untyped-def]
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.fixture(scope="module")
def short_missions():  # type: ignore[no-untyped-def]
    north = load_mission("paper_northbound").model_copy(update={"duration_s": 9.0})
    yaw = load_mission("paper_yaw").model_copy(update={"duration_s": 9.0})
    return {"surge": north, "yaw": yaw}


@pytest.mark.parametrize("kind", sorted(TUNED_GAINS))
def test_controller_file_round_trip(kind: str, tmp_path: Path) -> None:
    config = load_controller(kind)
    path = tmp_path / f"{kind}.toml"
    path.write_text(controller_toml(config, "a header\nover two lines"))
    assert path.read_text().startswith("# a header\n# over two lines\n")
    assert load_controller(path) == config


def test_apply_scales_only_the_named_gains_and_orders_k_range() -> None:
    data = load_controller("fsmc").model_dump(mode="json")
    scaled = _apply(data, ("yaw",), {"c": 2.0, "k_min": 100.0})
    assert scaled["yaw"]["c"] == pytest.approx(2 * data["yaw"]["c"])
    assert scaled["surge"] == data["surge"]
    assert scaled["yaw"]["force_limit"] == data["yaw"]["force_limit"]
    assert scaled["yaw"]["k_min"] <= scaled["yaw"]["k_max"]
    assert scaled["yaw"]["k_max"] == pytest.approx(100 * data["yaw"]["k_min"])
    assert data["yaw"]["c"] == load_controller("fsmc").yaw.c  # the input is not modified


def test_run_cost_formula_and_failures(vehicle) -> None:  # type: ignore[no-untyped-def]
    mission = load_mission("paper_yaw").model_copy(update={"duration_s": 8.0})
    result = run_batch(mission, load_controller("smc"), [nominal_case(vehicle)] * 2, BATCH)
    ev = evaluate(result.signals())
    cost = run_cost(ev, 3, 0.5)
    expected = ev.axes["iae"][0, 3] / abs(ev.step_amplitude[3]) + 0.5 * ev.run["chatter_tv_per_s"][0]
    assert cost[0] == pytest.approx(expected)
    ev.run["diverged"][1] = 1.0
    assert math.isinf(run_cost(ev, 3, 0.5)[1])
    with pytest.raises(ValueError, match="no step"):
        run_cost(ev, 0, 0.5)


def test_tuning_never_worse_than_shipped_and_repeatable(vehicle, short_missions) -> None:  # type: ignore[no-untyped-def]
    shipped = load_controller("smc")
    first = tune_controller(shipped, vehicle, BATCH, SMALL, missions=short_missions)
    again = tune_controller(shipped, vehicle, BATCH, SMALL, missions=short_missions)
    assert first.config == again.config
    assert set(first.axes) == {"surge", "yaw"}
    for tuning in first.axes.values():
        assert tuning.evaluations == SMALL.budget
        assert tuning.tuned_cost <= tuning.shipped_cost
        assert set(tuning.factors) == set(TUNED_GAINS["smc"])
        assert all(1 / SMALL.range_factor <= f <= SMALL.range_factor for f in tuning.factors.values())
    # sway follows surge's factors; heave (no mission given) keeps its shipped gains
    for key in TUNED_GAINS["smc"]:
        ratio_surge = getattr(first.config.surge, key) / getattr(shipped.surge, key)
        ratio_sway = getattr(first.config.sway, key) / getattr(shipped.sway, key)
        assert ratio_sway == pytest.approx(ratio_surge)
    assert first.config.heave == shipped.heave
    # the shipped cost is the mean cost of flying the shipped gains on the tuning realisations
    cases = monte_carlo_cases(vehicle, 2, perturb=0.0, current_m_s=SMALL.current_m_s, seed=SMALL.seed)
    assert all(c.params == vehicle for c in cases) and cases[0].noise_seed != cases[1].noise_seed
    direct = run_batch(short_missions["yaw"], shipped, cases, BATCH)
    cost = run_cost(evaluate(direct.signals()), 3, SMALL.chatter_weight_s2).mean()
    assert first.axes["yaw"].shipped_cost == pytest.approx(cost, rel=1e-9)


def test_write_tuned_names_the_procedure(vehicle, short_missions, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    result = tune_controller(load_controller("pid"), vehicle, BATCH, SMALL, missions={"yaw": short_missions["yaw"]})
    path = write_tuned(result, tmp_path / "tuned" / "pid.toml", SMALL, "python -m station.review.results")
    text = path.read_text()
    assert "python -m station.review.results" in text and "seed 3" in text and "yaw on paper_yaw" in text
    loaded = load_controller(path)
    assert loaded == result.config
    assert np.isclose(loaded.yaw.kp / load_controller("pid").yaw.kp, result.axes["yaw"].factors["kp"])
