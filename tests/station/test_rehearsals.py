"""The README's rehearsals as a user types them: a simulated vehicle in its own process on
127.0.0.1, then ``rov-station run --config ... --arm --mission depth_step``. The station must
arm on the first try (after the vehicle's status and streams are there, never before) and fly
the mission without a failsafe; a vehicle that never sends its status is refused with the
reason and exit code 1, thrust neutral throughout.

The station files are the shipped ones with only the port changed (the vehicles listen on
ephemeral ports so that parallel runs on one machine do not collide)."""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from station.logging.reader import read_run
from station.paths import shipped

pytestmark = pytest.mark.integration

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")
ENV = {**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "200"}


VEHICLE_MODULES = {"can": "station.cli.sim_vehicle_can", "mavlink": "station.cli.sim_vehicle"}


class Vehicle:
    """``rov-station sim-vehicle KIND ...`` in its own process (as ``python -m`` of its command
    module: the same command, quicker to start on a loaded machine); ``port`` parsed from its
    first line."""

    def __init__(self, kind: str, *args: str, pattern: str) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", VEHICLE_MODULES[kind], kind, *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        ready, _, _ = select.select([self.proc.stdout], [], [], 30.0)
        line = self.proc.stdout.readline() if ready else ""  # type: ignore[union-attr]
        found = re.search(pattern, line)
        if not found:
            self.stop()
            raise AssertionError(f"sim-vehicle did not start: {line!r} {self.proc.communicate(timeout=5)[1]}")
        self.port = int(found.group(1))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.communicate(timeout=5)


def station_file(tmp_path: Path, name: str, old: str, new: str, extra: str = "") -> Path:
    text = shipped("station", name).read_text()
    assert old in text, f"{name}: {old!r} not found"
    path = tmp_path / f"{name}.toml"
    path.write_text(text.replace(old, new) + extra)
    return path


def run_station(config: Path, out: Path, duration_s: float) -> subprocess.CompletedProcess[str]:
    return subprocess.run([EXE, "run", "--config", str(config), "--arm", "--mission", "depth_step", "--no-console",
                           "--duration", str(duration_s), "--out", str(out)],
                          capture_output=True, text=True, timeout=120, env=ENV)


def check_flew(out: Path, proc: subprocess.CompletedProcess[str]) -> dict:
    assert proc.returncode == 0, proc.stderr
    assert "acked: arm" in proc.stderr and "-> MISSION" in proc.stderr, proc.stderr
    assert "FAILSAFE" not in proc.stderr, proc.stderr
    run = read_run(out)
    states = [m["state"] for _, m in run.messages["/safety"]]
    assert "FAILSAFE" not in states and "MISSION" in states
    _, depth = run.series("/vehicle/state", "depth_m")
    depth = depth[np.isfinite(depth)]
    assert depth.max() - depth[0] > 0.3  # it dived (depth_step: 2 m from t = 2 s at 0.25 m/s)
    return {"run": run, "t0": run.messages["/loop"][0][0] / 1e9}


def armed_at(run, t0: float) -> float:
    events = [(t / 1e9, m["message"]) for t, m in run.messages["/events"]]
    return next(t for t, text in events if "-> ARMED" in text) - t0


@pytest.fixture
def can_vehicle():
    started: list[Vehicle] = []

    def start(*args: str) -> Vehicle:
        v = Vehicle("can", "--vehicle", "bluerov2_heavy", "--serve", "127.0.0.1:0", *args,
                    pattern=r"socketcand 127\.0\.0\.1:(\d+)")
        started.append(v)
        return v

    yield start
    for v in started:
        v.stop()


def test_can_rehearsal_arms_on_the_first_try_and_flies(can_vehicle, tmp_path):
    vehicle = can_vehicle()
    config = station_file(tmp_path, "can_sim", "port = 29536", f"port = {vehicle.port}")
    out = tmp_path / "can.mcap"
    check_flew(out, run_station(config, out, 6.0))


def test_can_vehicle_whose_status_comes_late_arms_once_it_does(can_vehicle, tmp_path):
    # sensors at once, VEHICLE_STATUS 4 s after the station is first heard: later than the
    # station's first pre-arm check even on a loaded machine (with 2 s, a run that took over 2 s
    # from its connect to its first tick at load 12 found the status there already)
    vehicle = can_vehicle("--status-delay", "4.0")
    config = station_file(tmp_path, "can_sim", "port = 29536", f"port = {vehicle.port}")
    out = tmp_path / "can.mcap"
    proc = run_station(config, out, 9.0)
    assert re.search(r"arm waiting for the pre-arm check .*no VEHICLE_STATUS from the vehicle yet", proc.stderr), \
        proc.stderr
    flew = check_flew(out, proc)
    assert armed_at(flew["run"], flew["t0"]) > 0.5  # the vehicle process started before the station


def test_can_vehicle_that_never_sends_its_status_is_refused_with_the_reason(can_vehicle, tmp_path):
    vehicle = can_vehicle("--status-delay", "600")
    config = station_file(tmp_path, "can_sim", "port = 29536", f"port = {vehicle.port}")
    text = config.read_text().replace("[safety]\n", "[safety]\narm_wait_s = 2.0\n")
    config.write_text(text)
    out = tmp_path / "can.mcap"
    proc = run_station(config, out, 20.0)
    assert proc.returncode == 1, proc.stderr
    assert re.search(r"--arm: refused: arm: pre-arm check after 2.0 s: .*no VEHICLE_STATUS from the vehicle yet",
                     proc.stderr), proc.stderr
    run = read_run(out)
    assert {m["state"] for _, m in run.messages["/safety"]} == {"DISARMED"}
    assert all(th["command"] == 0.0 for _, m in run.messages["/thrusters"] for th in m["thrusters"])
    errors = [m["message"] for _, m in run.messages["/events"] if m["level"] >= 4]
    assert any(e.startswith("refused arm: pre-arm check after 2.0 s:") and "VEHICLE_STATUS" in e for e in errors)
    ticks = len(run.messages["/loop"])
    assert ticks < 50 * 6  # the scripted run ended at the refusal, not after its 20 s


def test_mavlink_rehearsal_arms_on_the_first_try_and_flies(tmp_path):
    vehicle = Vehicle("mavlink", "--vehicle", "bluerov2_heavy", "--passthrough", "--listen", "udpin:127.0.0.1:0",
                      pattern=r"on udpin:127\.0\.0\.1:(\d+)")
    try:
        config = station_file(tmp_path, "mavlink_sim", 'connection = "udpout:127.0.0.1:14551"',
                              f'connection = "udpout:127.0.0.1:{vehicle.port}"')
        out = tmp_path / "mav.mcap"
        check_flew(out, run_station(config, out, 7.0))
    finally:
        vehicle.stop()
