"""--render: the page and every comparison's tables go into --docs, from the kept run."""

from __future__ import annotations

import pickle
from pathlib import Path

import pytest

import station.review.results as results_mod
from station.review.batch import BatchSettings
from station.review.results import Results, ResultsConfig, compare_folders


def _kept(docs: Path) -> Results:
    # compare_folders and --render look at the containers, not at the comparisons: strings stand in
    return Results(
        config=ResultsConfig(docs=docs),
        batch=BatchSettings(),
        tuning={},
        specs=[],
        comparisons={"paper_yaw": {"nominal": "n", "monte_carlo": "mc"}},  # type: ignore[dict-item]
        chattering="chatter",  # type: ignore[arg-type]
        crosscheck=None,
        wall_s={},
        off_design={"paper_yaw": "off"},  # type: ignore[dict-item]
        alternatives={"bluerov2": {"paper_northbound at 0.3 m/s": "alt"}},  # type: ignore[dict-item]
        fixed_k={"paper_yaw": "fixed"},  # type: ignore[dict-item]
    )


def test_every_comparison_has_one_folder_including_the_other_vehicles(tmp_path: Path) -> None:
    table = dict((r, f.relative_to(tmp_path / "docs" / "figures").as_posix()) for r, f in compare_folders(_kept(tmp_path / "docs")))
    assert table == {
        "n": "paper_yaw/nominal",
        "mc": "paper_yaw/monte_carlo",
        "chatter": "chattering",
        "off": "off_design/paper_yaw",
        "alt": "vehicles/bluerov2/paper_northbound_at_0.3_ms",
        "fixed": "fixed_k/paper_yaw",
    }


def test_render_writes_into_docs_not_into_the_kept_runs_checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    kept = tmp_path / "kept.pkl"
    with kept.open("wb") as fh:
        pickle.dump(_kept(tmp_path / "elsewhere" / "docs"), fh)
    written: list[Path] = []
    monkeypatch.setattr(results_mod, "write_compare", lambda result, folder, with_figures=True: written.append(folder))
    pages: list[Path] = []
    monkeypatch.setattr(results_mod, "write_page", lambda results: pages.append(results.config.docs) or results.config.docs)
    assert results_mod.main(["--render", str(kept), "--docs", str(tmp_path / "here")]) == 0
    assert pages == [tmp_path / "here"]
    assert len(written) == 6 and all((tmp_path / "here" / "figures") in folder.parents for folder in written)
    assert not (tmp_path / "elsewhere").exists()


def test_help_says_a_rendered_pickle_must_be_trusted(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        results_mod.main(["--help"])
    assert "pickle.load" in " ".join(capsys.readouterr().out.split())
