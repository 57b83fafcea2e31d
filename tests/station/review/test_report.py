"""rov-station report on a short sim log: every file, every metric, clear errors."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import station.cli.review  # noqa: F401 - registers report and compare
import station.cli.sim  # noqa: F401 - registers sim, which writes the log
from station.cli.app import app
from station.cli.review import parse_window
from station.review.evaluate import AXIS_METRICS, RUN_METRICS, THRUSTER_METRICS

RUNNER = CliRunner()
PLOTS = ("tracking.png", "errors.png", "sliding.png", "thrusters.png", "loop.png")


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("runs") / "yaw.mcap"
    result = RUNNER.invoke(app, ["sim", "--mission", "paper_yaw", "--duration", "9", "--out", str(path), "--no-progress"])
    assert result.exit_code == 0, result.output
    return path


def test_report_writes_every_file_and_metric(sim_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    result = RUNNER.invoke(app, ["report", str(sim_log), "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("summary.json", "summary.md", *PLOTS):
        assert (out / name).stat().st_size > 0, name
    doc = json.loads((out / "summary.json").read_text())
    assert set(doc["axes"]) == {"surge", "sway", "heave", "yaw"}
    for axis, values in doc["axes"].items():
        assert set(values) == set(AXIS_METRICS), axis
        for key in ("iae", "ise", "itae", "effort", "steady_state_error", "max_abs_error"):
            assert values[key] is not None and math.isfinite(values[key]), (axis, key)
    assert len(doc["thrusters"]) == 8
    assert all(set(v) == set(THRUSTER_METRICS) for v in doc["thrusters"].values())
    assert set(doc["run_metrics"]) == set(RUN_METRICS)
    # the yaw step of the mission (0 -> 90 deg) is found and measured
    assert doc["steps"]["yaw"]["amplitude"] == pytest.approx(math.pi / 2, abs=0.01)
    yaw = doc["axes"]["yaw"]
    assert 0.0 < yaw["rise_time_s"] < 4.0
    assert yaw["overshoot_pct"] >= 0.0
    assert doc["steps"]["surge"]["amplitude"] == 0.0
    assert doc["axes"]["surge"]["rise_time_s"] is None
    assert doc["run_metrics"]["failsafe_events"] == 0.0
    assert doc["window_s"][0] > 0.0  # starts when the station armed, not at the first tick
    assert [e["state"] for e in doc["safety_events"]][0] == "DISARMED"
    md = (out / "summary.md").read_text()
    for key in (*AXIS_METRICS, *THRUSTER_METRICS, *RUN_METRICS):
        assert key in md


def test_report_window_and_default_folder(sim_log: Path) -> None:
    result = RUNNER.invoke(app, ["report", str(sim_log), "--window", "6:8"])
    assert result.exit_code == 0, result.output
    doc = json.loads((sim_log.with_name("yaw-report") / "summary.json").read_text())
    assert doc["window_s"] == pytest.approx([6.0, 8.0], abs=0.021)
    assert doc["steps"]["yaw"]["amplitude"] < math.pi / 2  # only the tail of the turn


def test_report_bad_inputs_are_named(tmp_path: Path) -> None:
    missing = tmp_path / "none.mcap"
    result = RUNNER.invoke(app, ["report", str(missing)])
    assert result.exit_code == 2 and "none.mcap" in result.output
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"not an mcap file at all")
    result = RUNNER.invoke(app, ["report", str(garbage)])
    assert result.exit_code == 2 and "garbage.mcap" in result.output


def test_report_on_a_log_without_control_topics(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("x", "jsonschema", b'{"type":"object"}')
        channel = writer.register_channel("/loop", "json", schema)
        writer.add_message(channel, log_time=1, data=b'{"tick": 0}', publish_time=1)
        writer.finish()
    result = RUNNER.invoke(app, ["report", str(path)])
    assert result.exit_code == 2
    assert "/control/reference" in result.output and "other.mcap" in result.output


@pytest.mark.parametrize(("text", "expected"), [("5:60", (5.0, 60.0)), ("5:", (5.0, None)), (":7.5", (None, 7.5)), (":", (None, None))])
def test_parse_window(text: str, expected: tuple[float | None, float | None]) -> None:
    assert parse_window(text) == expected


@pytest.mark.parametrize("text", ["5", "a:b", "9:3"])
def test_parse_window_rejects(text: str) -> None:
    with pytest.raises(ValueError, match="--window"):
        parse_window(text)


def test_yaw_error_plot_values_are_wrapped(sim_log: Path) -> None:
    from station.logging.reader import read_run
    from station.review.evaluate import tracking_error
    from station.review.report import log_signals

    sig = log_signals(read_run(sim_log))
    e = tracking_error(sig.reference, sig.position)
    finite = e[np.isfinite(e[:, 3]), 3]
    assert finite.size > 100 and np.all(np.abs(finite) <= math.pi)
