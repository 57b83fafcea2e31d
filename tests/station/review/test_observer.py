"""The integral-against-observer study (station.review.observer) on short missions."""

from __future__ import annotations

import numpy as np

from station.config.controller import load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.review.batch import BatchSettings
from station.review.compare import ControllerSpec
from station.review.ensemble import EnsembleSpread
from station.review.observer import ObserverSettings, choice, observer_study, with_observer
from station.review.tuning import TuningSettings


def test_with_observer_turns_the_integral_off_and_the_observer_on() -> None:
    cfg = with_observer(load_controller("smc"), 1.5)
    for axis in ("surge", "sway", "heave", "yaw"):
        table = getattr(cfg, axis)
        assert table.ki == 0.0 and table.dob_bandwidth_rad_s == 1.5
        assert table.integral_limit == getattr(load_controller("smc"), axis).integral_limit


def test_observer_study_numbers_and_choice() -> None:
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    missions = {n: load_mission(n).model_copy(update={"duration_s": 6.0}) for n in ("paper_northbound", "paper_yaw", "depth_step")}
    specs = [ControllerSpec(k, load_controller(k), k) for k in ("fsmc", "smc", "pid")]
    doc = observer_study(
        specs,
        missions,
        vehicle,
        BatchSettings(plant="4dof", physics_dt_s=0.02),
        TuningSettings(vehicles=1),
        EnsembleSpread(),
        ObserverSettings(runs=2, bandwidths=(0.5, 2.0)),
    )
    assert set(doc["controllers"]) == {"fsmc", "smc"}  # PID has its own integral
    for entry in doc["controllers"].values():
        assert entry["bandwidth_rad_s"] in (0.5, 2.0) and set(entry["bandwidth_costs"]) == {"0.5", "2"}
        north = entry["missions"]["paper_northbound"]
        for variant in ("integral", "observer"):
            assert len(north[variant]["iae"]) == 2 and np.all(np.isfinite(north[variant]["iae"]))
            assert len(north[variant]["current_steady_state"]) == 4
    chosen = choice(doc)
    for c in chosen.values():
        assert c["choice"] in ("integral", "observer")
        assert set(c["words"]) == {"iae", "chatter_free_tv_per_s", "current", "soft"}
