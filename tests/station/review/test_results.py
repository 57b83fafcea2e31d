"""The results page is produced by its one command, with every section and real verdicts."""

from __future__ import annotations

import json
import pickle
from dataclasses import replace
from pathlib import Path

import pytest

from station.config.controller import load_controller
from station.review.results import ResultsConfig, load_tuning, run_all
from station.review.results import main as results_main
from station.review.results_page import describe, write_page
from station.review.tuning import TuningSettings


def test_results_page_end_to_end(tmp_path: Path) -> None:
    cfg = ResultsConfig(
        docs=tmp_path / "docs",
        tuned_dir=tmp_path / "tuned",
        runs=3,
        duration_s=5.5,
        crosscheck=True,
        tune=True,
        fixed_k_runs=2,
        observer_runs=2,
        observer_bandwidths=(1.0,),
        alternatives=("bluerov2_heavy_wu2018",),
        tuning=TuningSettings(random_per_gain=1, refine_per_gain=0, max_widenings=0, vehicles=1),
    )
    lines: list[str] = []
    results = run_all(cfg, log=lines.append)
    page = write_page(results).read_text()
    for heading in (
        "## In short",
        "## The paper's claims",
        "## Setup",
        "## Tuning",
        "## Verdicts",
        "### Every axis",
        "## Issue 11's targets",
        "## Off-design vehicle",
        "## The other vehicle files",
        "## The fuzzy adapter against a fixed k",
        "## Dead band",
        "## Integral surface against a disturbance observer",
        "## Per mission",
        "## Chattering",
        "## Batch against the station loop",
        "## Limitations",
    ):
        assert heading in page, heading
    assert "python -m station.review.results" in page.splitlines()[2]
    words = describe(results)
    assert set(words) == {"paper_northbound", "paper_yaw", "depth_step"}
    flat = {w for m in words.values() for s in m.values() for o in s.values() for w in o.values()}
    assert flat <= {"better", "equal", "worse", "n/a"} and flat & {"better", "equal", "worse"}
    for kind in ("fsmc", "smc", "pid"):
        assert load_controller(tmp_path / "tuned" / f"{kind}.toml").kind == kind
    tuning = json.loads((tmp_path / "docs" / "figures" / "tuning.json").read_text())
    assert tuning["budget_per_axis"] == {"fsmc": 9, "smc": 6, "pid": 4}  # 1 + 1 per tuned gain
    assert "Reduced budget" in page and "3 vehicles" in page
    assert {r["controller"] for r in results.deadband} == {"fsmc", "smc", "pid"}
    assert set(results.observer["controllers"]) == {"fsmc", "smc"}
    assert json.loads((tmp_path / "docs" / "figures" / "observer.json").read_text())["controllers"].keys() == {"fsmc", "smc"}
    assert "measured choice" in page
    assert set(results.off_design) == set(results.fixed_k) == {"paper_northbound", "paper_yaw", "depth_step"}
    fixed_table = (tmp_path / "docs" / "figures" / "fixed_k" / "paper_yaw" / "compare.md").read_text()
    assert "fixed-k" in fixed_table
    for mission in ("paper_northbound", "paper_yaw", "depth_step"):
        for scenario in ("nominal", "monte_carlo"):
            folder = tmp_path / "docs" / "figures" / mission / scenario
            assert (folder / "compare.json").exists() and (folder / "envelopes.png").exists()
            assert f"figures/{mission}/{scenario}/envelopes.png" in page
    assert (tmp_path / "docs" / "figures" / "crosscheck" / "summary.json").exists()
    assert any("crosscheck" in line for line in lines)
    # the generator's time by section, and each part's vehicle count
    assert {"nominal", "monte_carlo", "off_design", "vehicles", "fixed_k", "deadband", "observer"} <= set(results.wall_s)
    assert "Where this run's time went" in page and "### Diverged and limit-cycling runs" in page
    # the controller's own steady state (estimate against reference) beside the true one
    for pair in results.comparisons.values():
        for o in pair["monte_carlo"].outcomes:
            assert o.estimate_steady_state is not None and o.estimate_steady_state.shape == (3, 4)
    summary = json.loads((tmp_path / "docs" / "figures" / "depth_step" / "monte_carlo" / "compare.json").read_text())
    assert "estimate_steady_state_error" in summary["controllers"]["fsmc"]["axes"]["surge"]
    assert "of the estimate (controller's own)" in page
    md = (tmp_path / "docs" / "figures" / "depth_step" / "monte_carlo" / "compare.md").read_text()
    assert "3 vehicles of the ensemble (damping x0.5..1.5" in md  # not the unused +-perturb
    # kept and re-rendered without flying: the same page; at 1,000 vehicles no reduced-budget line
    kept = tmp_path / "kept.pkl"
    kept.write_bytes(pickle.dumps(results))
    assert results_main(["--render", str(kept), "--docs", str(tmp_path / "docs")]) == 0  # --render writes into --docs
    assert (tmp_path / "docs" / "results.md").read_text() == page
    assert (tmp_path / "docs" / "figures" / "depth_step" / "monte_carlo" / "compare.md").read_text() == md
    full = write_page(replace(results, config=replace(cfg, runs=1000, docs=tmp_path / "full"))).read_text()
    assert "Reduced budget" not in full and "**1,000 vehicles**" in full and "not the 1,000" not in full
    # without --tune the record is read back
    assert load_tuning(replace(cfg, tune=False)) == tuning
    with pytest.raises(FileNotFoundError, match="--tune"):
        load_tuning(replace(cfg, docs=tmp_path / "elsewhere"))
