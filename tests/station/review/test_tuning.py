"""The tuning procedure: same budget for every controller, never worse than the shipped
gains on its own cost, repeatable, and its files load back."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from station.config.controller import controller_from_data, load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.review.batch import BatchSettings, nominal_case, run_batch
from station.review.ensemble import EnsembleSpread, corner_cases, ensemble_cases
from station.review.evaluate import evaluate
from station.review.tuning import (
    BAD_RUN_COST_S,
    TUNED_GAINS,
    CandidateGroup,
    TuningSettings,
    _apply,
    controller_toml,
    fly_candidates,
    robust_cost,
    run_cost,
    tune_controller,
    tune_ensemble,
    write_tuned,
)

BATCH = BatchSettings(plant="4dof", physics_dt_s=0.01)
# the search itself, cheaply: random vehicles only (the corners: test_corner_vehicles_are_in_the_scored_set)
SMALL = TuningSettings(random_per_gain=1, refine_per_gain=1, max_widenings=1, vehicles=2, seed=3, corners=False)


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
    # every axis watched: the largest p2p / bound of the four
    limits = np.array([0.05, 0.05, 0.05, math.radians(2.0)])
    worst = (ev.axes["limit_cycle_p2p"][0] / limits).max()
    assert run_cost(ev, 3, 0.5, 1.0, cycle_axes=(0, 1, 2, 3))[0] == pytest.approx(expected + worst)
    ev.axes["limit_cycle_p2p"][0, 1] = 1.5  # a 1.5 m sway cycle while the yaw step is judged
    assert run_cost(ev, 3, 0.5, 1.0)[0] == pytest.approx(with_lc[0])  # the stepped axis alone does not see it
    assert run_cost(ev, 3, 0.5, 1.0, cycle_axes=(0, 1, 2, 3))[0] == pytest.approx(expected + 1.5 / 0.05)
    # a run that tipped over (roll or pitch beyond the limit) is a bad run
    assert ev.attitude and run_cost(ev, 3, 0.5, tip_limit_rad=math.radians(60.0))[0] == pytest.approx(expected)
    ev.attitude["max_abs"][0, 1] = math.radians(70.0)
    assert run_cost(ev, 3, 0.5, tip_limit_rad=math.radians(60.0))[0] == BAD_RUN_COST_S
    assert run_cost(ev, 3, 0.5)[0] == pytest.approx(expected)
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
    # the starting cost is the mean plus the worst cost of flying the starting gains on the ensemble
    cases = ensemble_cases(vehicle, 2, SMALL.spread, seed=SMALL.seed)
    assert all(c.params != vehicle for c in cases) and cases[0].noise_seed != cases[1].noise_seed
    direct = run_batch(short_missions["yaw"], shipped, cases, BATCH, nominal=vehicle)
    per = run_cost(evaluate(direct.signals()), 3, SMALL.chatter_weight_s2, SMALL.limit_cycle_weight_s)
    assert first.axes["yaw"].shipped_cost == pytest.approx(per.mean() + SMALL.worst_weight * per.max(), rel=1e-9)
    assert first.axes["yaw"].vehicles == 2 and first.axes["yaw"].corners == ()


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


# The FSMC surge/sway gains shipped before the corners were scored (tuned on the mean over 8
# random vehicles): they limit-cycled on the ensemble's low-surge-damping vehicles.
MEAN_TUNED_SURGE = {"c": 2.667, "eps": 0.0511, "phi": 0.1819, "ki": 0.8293, "k_min": 1.624, "k_max": 1.726,
                    "slope_e": 1.12, "slope_de": 5.508, "force_limit": 90.0}


def test_corner_vehicles_are_in_the_scored_set(vehicle, short_missions, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from station.review import tuning
    from station.review.ensemble import corners

    found = corners(TuningSettings().spread, ("surge", "sway"))
    labels = [k.label for k in found]
    # the brief's worst case and each tuned axis at its low-damping end, both mass ends
    assert "all damping x0.5, mass x1.3, 0.25 m/s towards east" in labels
    for dof in ("surge", "sway"):
        for mass in ("0.7", "1.3"):
            assert f"{dof} damping x0.5, mass x{mass}, no current" in labels
    surge_low = next(k for k in found if k.label == "surge damping x0.5, mass x1.3, 0.25 m/s towards south")
    assert surge_low.damping == (0.5, 1.0, 1.0, 1.0, 1.0, 1.0) and surge_low.current_ned_m_s == (-0.25, 0.0, 0.0)

    flown: list[list] = []
    real_fly = tuning._fly

    def spy(data, axes, factor_sets, mission, cases, *args, **kwargs):  # type: ignore[no-untyped-def]
        flown.append(list(cases))
        return real_fly(data, axes, factor_sets, mission, cases, *args, **kwargs)

    monkeypatch.setattr(tuning, "_fly", spy)
    tiny = TuningSettings(random_per_gain=1, refine_per_gain=0, max_widenings=0, vehicles=2, seed=1, horizontal_force_limit_n=70.0)
    result = tune_controller(load_controller("pid"), vehicle, BATCH, tiny, missions={"surge": short_missions["surge"]})
    axis = result.axes["surge"]
    assert axis.corners == tuple(labels) and axis.vehicles == 2 + len(labels)
    expected = corner_cases(vehicle, found, seed=tiny.seed)
    assert [c.params for c in flown[0][2:]] == [c.params for c in expected]
    assert [c.current_ned_m_s for c in flown[0][2:]] == [c.current_ned_m_s for c in expected]
    low = next(c for c in flown[0][2:] if c.current_ned_m_s == (-0.25, 0.0, 0.0))
    assert low.params.linear_damping[0] == pytest.approx(0.5 * vehicle.linear_damping[0])
    assert low.params.mass_kg == pytest.approx(0.7 * vehicle.mass_kg)
    assert axis.worst_vehicle in ("random 0", "random 1", *labels)
    assert axis.tuned_cost == pytest.approx(axis.mean_cost + tiny.worst_weight * axis.worst_cost)
    # the procedure's surge and sway force limit, the same for every controller; heave as filed
    assert result.config.surge.output_limit == result.config.sway.output_limit == tiny.horizontal_force_limit_n == 70.0
    assert result.config.heave.output_limit == load_controller("pid").heave.output_limit
    # without corners only the random vehicles fly
    flown.clear()
    start = load_controller("pid").model_copy(update={"surge": load_controller("pid").surge.model_copy(update={"output_limit": 80.0})})
    plain = tune_controller(start, vehicle, BATCH, replace(tiny, corners=False, horizontal_force_limit_n=None),
                            missions={"surge": short_missions["surge"]})
    assert len(flown[0]) == 2 and plain.axes["surge"].corners == ()
    assert plain.config.surge.output_limit == 80.0  # no limit set: the starting file's
    assert TuningSettings().horizontal_force_limit_n is None  # a vehicle's limit: the results page sets the Heavy's
    from station.review.results_model import ResultsConfig

    assert ResultsConfig().tuning.horizontal_force_limit_n == 70.0


def test_robust_cost_takes_the_worst_vehicle() -> None:
    # candidate 0 is a little better on every vehicle but one, where it cycles (30 s of cost)
    per = np.array([[1.0] * 17 + [30.0], [3.0] * 17 + [3.5]])  # 18 vehicles, as the surge search flies
    assert per.mean(axis=1)[0] < per.mean(axis=1)[1]  # the mean alone keeps the cycling candidate
    cost = robust_cost(per, 1.0)
    assert cost == pytest.approx([per[0].mean() + 30.0, per[1].mean() + 3.5])
    assert cost[1] < cost[0]
    assert robust_cost(per, 0.0) == pytest.approx(per.mean(axis=1))


def test_a_candidate_cycling_on_a_corner_loses_to_one_that_holds(vehicle) -> None:  # type: ignore[no-untyped-def]
    """Flown: the mean-tuned FSMC surge gains cycle on the low-surge-damping corner; the same
    gains with k_max x2 hold it; with the corner scored the second wins."""
    from station.review.ensemble import corners

    batch = BatchSettings.from_station("sim")
    mission = load_mission("paper_northbound")
    settings = TuningSettings()
    corner = next(k for k in corners(settings.spread, ("surge", "sway")) if k.label == "surge damping x0.5, mass x0.7, no current")
    cases = tuple(ensemble_cases(vehicle, 2, settings.spread, seed=settings.seed) + corner_cases(vehicle, [corner]))
    data = load_controller("fsmc").model_dump(mode="json")
    for axis in ("surge", "sway"):
        data[axis].update(MEAN_TUNED_SURGE)
    cycling = controller_from_data(data, "<mean-tuned>")
    held = controller_from_data(_apply(data, ("surge", "sway"), {"k_max": 2.0}), "<k_max x2>")
    per = fly_candidates(CandidateGroup((cycling, held), mission, cases, batch, 0, settings, vehicle))
    lc_cost = settings.limit_cycle_weight_s * 1.0 / 0.05  # a metre of surge cycle, at the least
    assert per[0, -1] > lc_cost  # the mean-tuned gains cycle on the corner
    assert per[1, -1] < 0.5 * lc_cost  # k_max x2 holds it
    cost = robust_cost(per, settings.worst_weight)
    assert cost[1] < cost[0]
