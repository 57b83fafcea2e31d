"""The results page is produced by its one command, with every section and real verdicts."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from station.config.controller import load_controller
from station.review.results import ResultsConfig, load_tuning, run_all
from station.review.results_page import describe, write_page
from station.review.tuning import TuningSettings


def test_results_page_end_to_end(tmp_path: Path) -> None:
    cfg = ResultsConfig(
        docs=tmp_path / "docs",
        tuned_dir=tmp_path / "tuned",
        runs=3,
        duration_s=7.0,
        crosscheck=True,
        tuning=TuningSettings(random_candidates=1, refine_candidates=1, range_factor=10.0),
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
    assert tuning["budget_per_axis"] == 3
    for mission in ("paper_northbound", "paper_yaw", "depth_step"):
        for scenario in ("nominal", "monte_carlo"):
            folder = tmp_path / "docs" / "figures" / mission / scenario
            assert (folder / "compare.json").exists() and (folder / "envelopes.png").exists()
            assert f"figures/{mission}/{scenario}/envelopes.png" in page
    assert (tmp_path / "docs" / "figures" / "crosscheck" / "summary.json").exists()
    assert any("crosscheck" in line for line in lines)
    # --skip-tuning reads back the same record
    assert load_tuning(replace(cfg, tune=False)) == tuning
    with pytest.raises(FileNotFoundError, match="without --skip-tuning"):
        load_tuning(replace(cfg, docs=tmp_path / "elsewhere"))
