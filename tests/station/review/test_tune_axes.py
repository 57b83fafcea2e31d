"""Re-tuning some axes only (``--tune-axes``): the others keep their gains and their record,
marked kept, and the page says which were re-tuned."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from station.config.controller import load_controller
from station.config.vehicle import load_vehicle
from station.paths import REPO_ROOT
from station.review.batch import BatchSettings
from station.review.results import _missions, tune_all
from station.review.results_model import ResultsConfig
from station.review.results_page import _tuning
from station.review.tuning import TuningSettings


def test_tune_axes_keeps_the_other_axes_and_their_record(tmp_path: Path) -> None:
    tuned_dir = tmp_path / "tuned"
    tuned_dir.mkdir()
    (tmp_path / "docs" / "figures").mkdir(parents=True)
    for kind in ("fsmc", "smc", "pid"):
        shutil.copy(REPO_ROOT / "configs" / "controllers" / f"{kind}.toml", tuned_dir / f"{kind}.toml")
    before = json.loads((REPO_ROOT / "docs" / "figures" / "tuning.json").read_text())
    for doc in before["controllers"].values():  # an earlier record, as the mean-cost tuning wrote it
        for entry in doc["axes"].values():
            for key in ("vehicles", "corners", "mean_cost", "worst_cost", "worst_vehicle", "kept", "settings"):
                entry.pop(key, None)
    before.pop("previous_settings", None)
    before.pop("tuned_axes", None)
    before["settings"] = {**before["settings"], "vehicles": 8}
    (tmp_path / "docs" / "figures" / "tuning.json").write_text(json.dumps(before))
    cfg = ResultsConfig(
        docs=tmp_path / "docs",
        tuned_dir=tuned_dir,
        duration_s=6.0,
        tune=True,
        tune_axes=("yaw",),
        tuning=TuningSettings(random_per_gain=1, refine_per_gain=0, max_widenings=0, vehicles=1, corners=False),
    )
    start = {kind: load_controller(tuned_dir / f"{kind}.toml") for kind in ("fsmc", "smc", "pid")}
    vehicle = load_vehicle("bluerov2_heavy").to_params()
    batch = BatchSettings(plant="4dof", physics_dt_s=0.01)
    doc = tune_all(cfg, vehicle, batch, _missions(cfg), lambda _: None)
    assert doc["tuned_axes"] == ["yaw"] and doc["previous_settings"]["vehicles"] == 8
    for kind in ("fsmc", "smc", "pid"):
        axes = doc["controllers"][kind]["axes"]
        assert list(axes) == ["surge", "heave", "yaw"]
        for axis in ("surge", "heave"):
            assert axes[axis]["kept"] is True and axes[axis]["settings"]["vehicles"] == 8
            assert axes[axis]["gains"] == before["controllers"][kind]["axes"][axis]["gains"]
        assert "kept" not in axes["yaw"] and axes["yaw"]["vehicles"] == 1
        written = load_controller(tuned_dir / f"{kind}.toml")
        assert written.surge == start[kind].surge and written.sway == start[kind].sway
        assert written.heave == start[kind].heave
        header = (tuned_dir / f"{kind}.toml").read_text()
        assert "heave on depth_step: kept from the earlier tuning" in header and "yaw on paper_yaw: cost" in header
    assert json.loads((tmp_path / "docs" / "figures" / "tuning.json").read_text()) == json.loads(json.dumps(doc))

    class Page:
        tuning = doc

    text = "\n".join(_tuning(Page()))  # type: ignore[arg-type]
    assert "**Only yaw re-tuned by this procedure**" in text and "surge, heave keep the gains" in text
    assert "| fsmc | heave | depth_step |" in text and "kept: 8 (0)" in text
