"""A driver read (or write) that fails every tick: the first failure in full, then a count once a
second, then the recovery with how many and for how long (station/repeated.py, docs/safety.md);
not one event per tick. Through the real loop in lockstep with the fault wrapper, and through
the command line with a faults file."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from station.config.station import load_station
from station.logging.reader import read_run
from station.repeated import RepeatedFailure
from station.runtime import build_station
from station.safety import SafetyState

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")


def test_first_failure_then_a_count_a_second_then_the_recovery():
    r = RepeatedFailure("driver read", interval_s=1.0)
    events = []
    for k in range(125):  # 2.5 s at 50 Hz
        events += r.failed(k * 0.02, f"driver_error: read: boom {k}")
    assert r.failing
    events += r.succeeded(2.5)
    assert not r.failing and r.total == 125
    assert events[0] == ("error", "driver_error: read: boom 0")
    assert events[1] == ("error", "driver read still failing: 50 more in 1.0 s (last: driver_error: read: boom 50)")
    assert events[2][1].startswith("driver read still failing: 50 more in 1.0 s")
    assert events[3] == ("info", "driver read recovered after 125 failures over 2.50 s")
    assert len(events) == 4
    assert r.succeeded(2.52) == []  # nothing to say while it works


FAULTS = {"seed": 1, "fault": [{"kind": "read_error", "start_s": 3.0, "duration_s": 2.5, "probability": 1.0}]}


def test_in_the_loop_a_read_failing_every_tick_is_logged_once_counted_and_its_recovery(tmp_path):
    resolved = load_station("sim", mission="paper_yaw", faults=FAULTS)
    log = tmp_path / "run.mcap"
    st = build_station(resolved, lockstep=True, log_path=log, driver_overrides={"start_depth_m": 1.0})
    states = []
    try:
        st.loop.run(1.0)
        st.loop.arm()
        st.loop.start_mission(resolved.mission)
        st.loop.run(6.0, on_tick=lambda r: states.append(r.safety_state))
    finally:
        st.close()
    assert SafetyState.FAILSAFE in states
    texts = [m["message"] for _, m in read_run(log).messages["/events"]]
    first = [t for t in texts if t.startswith("driver_error: read: ")]
    counts = [t for t in texts if t.startswith("driver read still failing: ")]
    recovered = [t for t in texts if t.startswith("driver read recovered after ")]
    assert len(first) == 1 and "injected read fault" in first[0]
    assert len(counts) == 2 and all(" more in 1.0 s (last: driver_error: read: " in t for t in counts), counts
    assert recovered == ["driver read recovered after 125 failures over 2.50 s"], recovered
    assert any("FAILSAFE (driver_error: read:" in t for t in texts)


@pytest.mark.parametrize("kind,what", [("read_error", "read"), ("write_error", "write")])
def test_on_the_command_line_a_failing_driver_is_a_few_lines_in_the_log_not_one_per_tick(tmp_path, kind, what):
    faults = tmp_path / "f.toml"
    faults.write_text(f'[faults]\nseed = 1\n[[faults.fault]]\nkind = "{kind}"\nstart_s = 4.0\nduration_s = 3.0\n')
    log = tmp_path / "run.mcap"
    out = subprocess.run([EXE, "sim", "--mission", "paper_yaw", "--duration", "10", "--faults", str(faults),
                          "--out", str(log), "--no-progress"], capture_output=True, text=True, timeout=180)
    assert out.returncode == 0, out.stderr
    texts = [m["message"] for _, m in read_run(log).messages["/events"]]
    about = [t for t in texts if t.startswith(f"driver_error: {what}: ") or t.startswith(f"driver {what} ")]
    assert 3 <= len(about) <= 5, about  # the first, two or three counts, the recovery (150 failed ticks)
    assert about[-1].startswith(f"driver {what} recovered after ")
