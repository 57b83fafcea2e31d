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
from station.review.batch import BatchSettings, nominal_case, run_batch
from station.review.ensemble import EnsembleSpread, ensemble_cases
from station.review.evaluate import evaluate
from station.review.tuning import (
    BAD_RUN_COST_S,
    TUNED_GAINS,
    TuningSettings,
    _apply,
    controller_toml,
    run_cost,
    tune_controller,
    tune_ensemble,
    write_tuned,
)

BATCH = BatchSettings(plant="4dof", physics_dt_s=0.01)
SMALL = TuningSettings(random_per_gain=1, refine_per_gain=1, max_widenings=1, vehicles=2, seed=3)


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
    expected = ev.axes["iae"][0, 3] / abs(ev.step_amplitude[3]) + 0.5 * ev.run["chatter_free_tv_per_s"][0]
    assert cost[0] == pytest.approx(expected)
    with_lc = run_cost(ev, 3, 0.5, 1.0)
    assert with_lc[0] == pytest.approx(expected + ev.axes["limit_cycle_p2p"][0, 3] / math.radians(2.0))
    ev.run["diverged"][1] = 1.0
    assert run_cost(ev, 3, 0.5)[1] == BAD_RUN_COST_S
    with pytest.raises(ValueError, match="no step"):
        run_cost(ev, 0, 0.5)


def test_tuning_never_worse_than_shipped_and_repeatable(vehicle, short_missions) -> None:  # type: ignore[no-untyped-def]
    shipped = load_controller("smc")
    first = tune_controller(shipped, vehicle, BATCH, SMALL, missions=short_missions)
    again = tune_controller(shipped, vehicle, BATCH, SMALL, missions=short_missions)
    assert first.config == again.config
    assert set(first.axes) == {"surge", "yaw"}
    n_gains = len(TUNED_GAINS["smc"])
    for tuning in first.axes.values():
        # the same budget per tuned gain, plus one refine round per widening
        assert tuning.evaluations == SMALL.budget("smc") + tuning.widenings * SMALL.refine_per_gain * n_gains
        assert tuning.tuned_cost <= tuning.shipped_cost
        assert set(tuning.factors) == set(TUNED_GAINS["smc"])
        for key, factor in tuning.factors.items():
            lo, hi = tuning.box[key]
            assert lo * (1 - 1e-9) <= factor <= hi * (1 + 1e-9)
        widened = [k for k, (lo, hi) in tuning.box.items() if (lo, hi) != pytest.approx((1 / SMALL.range_factor, SMALL.range_factor))]
        assert bool(widened) == (tuning.widenings > 0)
    # sway follows surge's factors; heave (no mission given) keeps its shipped gains
    for key in TUNED_GAINS["smc"]:
        if getattr(shipped.surge, key) is None:
            continue
        ratio_surge = getattr(first.config.surge, key) / getattr(shipped.surge, key)
        ratio_sway = getattr(first.config.sway, key) / getattr(shipped.sway, key)
        assert ratio_sway == pytest.approx(ratio_surge)
    assert first.config.heave == shipped.heave
    # the starting cost is the mean cost of flying the starting gains on the ensemble
    cases = ensemble_cases(vehicle, 2, SMALL.spread, seed=SMALL.seed)
    assert all(c.params != vehicle for c in cases) and cases[0].noise_seed != cases[1].noise_seed
    direct = run_batch(short_missions["yaw"], shipped, cases, BATCH, nominal=vehicle)
    cost = run_cost(evaluate(direct.signals()), 3, SMALL.chatter_weight_s2, SMALL.limit_cycle_weight_s).mean()
    assert first.axes["yaw"].shipped_cost == pytest.approx(cost, rel=1e-9)


def test_tune_ensemble_takes_any_vehicle_and_spread(short_missions) -> None:  # type: ignore[no-untyped-def]
    wu = load_vehicle("bluerov2_heavy_wu2018").to_params()
    narrow = EnsembleSpread(damping=0.1, mass=0.1, added_mass=0.1, current_m_s=0.05)
    tiny = TuningSettings(random_per_gain=1, refine_per_gain=0, max_widenings=0, vehicles=2, seed=1)
    result = tune_ensemble(load_controller("pid"), wu, narrow, tiny, batch=BATCH, missions={"yaw": short_missions["yaw"]})
    assert result.axes["yaw"].evaluations == tiny.budget("pid")
    assert result.axes["yaw"].tuned_cost <= result.axes["yaw"].shipped_cost
    assert result.config.kind == "pid"


def test_write_tuned_names_the_procedure(vehicle, short_missions, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    result = tune_controller(load_controller("pid"), vehicle, BATCH, SMALL, missions={"yaw": short_missions["yaw"]})
    path = write_tuned(result, tmp_path / "tuned" / "pid.toml", SMALL, "python -m station.review.results")
    text = path.read_text()
    assert "python -m station.review.results" in text and "seed 3" in text and "yaw on paper_yaw" in text
    loaded = load_controller(path)
    assert loaded == result.config
    assert np.isclose(loaded.yaw.kp / load_controller("pid").yaw.kp, result.axes["yaw"].factors["kp"], rtol=1e-3)  # 4 digits


def test_the_search_on_an_executor_gives_the_same_gains(vehicle, short_missions) -> None:  # type: ignore[no-untyped-def]
    """Candidates flown in groups as tasks (station.sweep) cost exactly what one batch costs."""
    from station.sweep.engine import InProcessExecutor

    class TwoWorkers(InProcessExecutor):
        calls = 0

        @property
        def workers(self) -> int:
            return 2

        def map(self, fn, payloads):  # type: ignore[no-untyped-def, override]
            TwoWorkers.calls += len(payloads)
            return super().map(fn, payloads)

    missions = {"yaw": short_missions["yaw"]}
    alone = tune_controller(load_controller("smc"), vehicle, BATCH, SMALL, missions=missions)
    spread = tune_controller(load_controller("smc"), vehicle, BATCH, SMALL, missions=missions, executor=TwoWorkers())
    assert TwoWorkers.calls >= 4  # every round cut into groups
    assert spread.config == alone.config
    assert spread.axes["yaw"].tuned_cost == alone.axes["yaw"].tuned_cost
    assert spread.axes["yaw"].shipped_cost == alone.axes["yaw"].shipped_cost


def test_tuning_ensemble_has_measurement_latency(vehicle) -> None:  # type: ignore[no-untyped-def]
    from station.review.ensemble import TUNING_SPREAD, EnsembleSpread, ensemble_cases

    assert TuningSettings().spread.latency_s == TUNING_SPREAD.latency_s == 0.15
    late = ensemble_cases(vehicle, 20, TUNING_SPREAD, seed=2)
    plain = ensemble_cases(vehicle, 20, EnsembleSpread(), seed=2)
    assert all(0.0 <= c.latency_s <= 0.15 for c in late) and max(c.latency_s for c in late) > 0.1
    assert all(c.latency_s == 0.0 for c in plain)
    # latency is drawn from its own stream: the vehicles, currents and noise are the same
    assert [(c.params, c.current_ned_m_s, c.noise_seed) for c in late] == [(c.params, c.current_ned_m_s, c.noise_seed) for c in plain]
    assert "latency 0..0.15 s" in TUNING_SPREAD.describe()
