"""`rov-station identify` as a user runs it."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from station.config.vehicle import load_vehicle
from station.identify.record import record_sim_log
from station.identify.vehicle_file import intervals

from .conftest import hidden_vehicle

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")


def rov(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=300)


def test_identify_writes_a_complete_vehicle_file_and_report(hidden_logs, tmp_path):
    out = tmp_path / "G.toml"
    res = rov("identify", str(hidden_logs[0.1]), "--vehicle", "bluerov2_heavy", "--out", str(out))
    assert res.returncode == 0, res.stderr
    g = load_vehicle(out)  # a valid, complete vehicle file
    prior = load_vehicle("bluerov2_heavy")
    assert g.buoyancy_n > g.weight_n  # the hidden vehicle is buoyant; the prior heavy
    assert g.thrust_curve == prior.thrust_curve and g.inertia_kg_m2 == prior.inertia_kg_m2
    assert g.r_b_m == prior.r_b_m and g.added_mass.K_pdot == prior.added_mass.K_pdot  # roll/pitch: report only
    spread = intervals(out)
    assert {"added_mass.X_udot", "quadratic_damping.Z_ww", "buoyancy_n"} <= set(spread)
    assert all(v > 0 for v in spread.values())
    text = out.read_text()
    assert "hidden_0.1.mcap" in text and "95 % CI" in text
    page = (tmp_path / "identify.md").read_text()
    assert "## Replay" in page and "better" in page
    assert "roll | no: not identifiable in closed loop" in page and "leveller" in page
    for axis in ("surge", "sway", "heave", "yaw"):
        assert (tmp_path / "identify" / f"{axis}.png").stat().st_size > 10_000


def test_identify_refuses_when_nothing_was_excited(tmp_path):
    log = record_sim_log(tmp_path / "still.mcap", true_vehicle=hidden_vehicle(), mission="depth_step",
                         controller="pid", duration_s=4.0)
    out = tmp_path / "G.toml"
    res = rov("identify", str(log), "--vehicle", "bluerov2_heavy", "--out", str(out))
    assert res.returncode == 1
    assert "not written" in res.stderr and "excited" in res.stderr
    assert not out.exists()
    assert (tmp_path / "identify.md").exists()


def test_identify_bad_input_exits_2(tmp_path):
    res = rov("identify", str(tmp_path / "nope.mcap"), "--vehicle", "bluerov2_heavy", "--out", str(tmp_path / "G.toml"))
    assert res.returncode == 2
    assert "nope.mcap" in res.stderr and "does not exist" in res.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    res = rov("identify", str(junk), "--vehicle", "bluerov2_heavy", "--out", str(tmp_path / "G.toml"))
    assert res.returncode == 2 and "junk.mcap" in res.stderr


def test_identify_validation_and_tune_on_a_local_cluster(hidden_logs, identified, tmp_path):
    """--workers: identify's replays and tune's candidates as tasks on a LocalCluster. One worker
    process is the smallest cluster whose tasks cross a process boundary (pickled there and back):
    what could differ from the in-process run; the tasks' spread over several workers is the
    sweep tests' (tests/sweep)."""
    out = tmp_path / "G.toml"
    res = rov("identify", str(hidden_logs[0.0]), "--vehicle", "bluerov2_heavy", "--out", str(out), "--workers", "1")
    assert res.returncode == 0, res.stderr
    assert "LocalCluster, 1 worker process on" in res.stdout
    here = identified  # the same log identified in one process
    assert out.read_text().split("\n", 1)[1] == here.read_text().split("\n", 1)[1]  # all but the dated header line
    tuned = tmp_path / "C.toml"
    args = ["tune", "--vehicle", str(out), "--out", str(tuned), "--controller", "smc", "--axes", "heave",
            "--members", "2", "--random", "2", "--refine", "0"]
    res = rov(*args, "--workers", "1")
    assert "LocalCluster, 1 worker process on" in res.stdout, res.stderr
    assert tuned.is_file()
    bad = rov(*args, "--workers", "-1")
    assert bad.returncode == 2 and "--workers -1" in bad.stderr
