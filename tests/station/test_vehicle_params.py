"""``rov-station vehicle-params``: the comparison printed against the simulated ArduSub in its own
process, over UDP; nothing is armed."""

from __future__ import annotations

import re
import select
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from station.cli.app import _register, app
from station.paths import shipped

pytestmark = pytest.mark.integration
_register()


@pytest.fixture
def ardusub() -> Iterator[Callable[..., int]]:
    """ardusub(*args) -> the port of ``sim-vehicle mavlink --passthrough --listen udpin:127.0.0.1:0 ...``."""
    procs: list[subprocess.Popen[str]] = []

    def start(*args: str) -> int:
        proc = subprocess.Popen(
            [sys.executable, "-m", "station.cli.sim_vehicle", "mavlink", "--vehicle", "bluerov2_heavy", "--passthrough",
             "--listen", "udpin:127.0.0.1:0", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(proc)
        ready, _, _ = select.select([proc.stdout], [], [], 30.0)
        line = proc.stdout.readline() if ready else ""  # type: ignore[union-attr]
        found = re.search(r"on udpin:127\.0\.0\.1:(\d+)", line)
        assert found, f"sim-vehicle did not start: {line!r}"
        return int(found.group(1))

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def station_file(tmp_path: Path, port: int, vehicle: str | None = None, **driver: str) -> Path:
    text = shipped("station", "mavlink_sim").read_text().replace("udpout:127.0.0.1:14551", f"udpout:127.0.0.1:{port}")
    if vehicle is not None:
        text = re.sub(r'^vehicle = "[^"]+"', f'vehicle = "{vehicle}"', text, flags=re.M)
    for key, value in driver.items():
        text = text.replace('name = "mavlink"\n', f'name = "mavlink"\n{key} = {value}\n')
    path = tmp_path / "station.toml"
    path.write_text(text)
    return path


def invoke(*args: str):
    return CliRunner().invoke(app, ["vehicle-params", *args])


def test_the_shipped_passthrough_file_agrees_with_stock_ardusub(ardusub, tmp_path: Path) -> None:
    result = invoke("--config", str(station_file(tmp_path, ardusub())))
    assert result.exit_code == 0, result.output + result.stderr
    assert "FRAME_CONFIG = 2" in result.output and "MOT_8_DIRECTION = 1" in result.output
    assert "SERVO8_FUNCTION = 58" in result.output
    assert result.output.count(": as the file says") == 8
    assert "the vehicle file agrees with the vehicle" in result.output


def test_the_published_geometry_gets_the_six_corrected_lines(ardusub, tmp_path: Path) -> None:
    port = ardusub()
    result = invoke("--config", str(station_file(tmp_path, port, vehicle="bluerov2_heavy")))
    assert result.exit_code == 1, result.output
    assert "T1 on RC1 -> SERVO1: the file says a pulse above 1500 us pushes it forward and to port" in result.output
    corrected = result.output.split("corrected [[thrusters]] lines for ", 1)[1].splitlines()
    assert corrected[0].endswith("bluerov2_heavy.toml:")
    assert [line.strip() for line in corrected[1:7]] == [f"T{n}: reversed = true" for n in (1, 2, 3, 4, 5, 8)]
    assert "the station would refuse to arm" in result.output


def test_a_vehicle_with_turned_motor_directions_agrees_with_the_published_geometry(ardusub, tmp_path: Path) -> None:
    port = ardusub("--mot-directions", "-1,-1,-1,-1,-1,1,1,-1")
    result = invoke("--config", str(station_file(tmp_path, port, vehicle="bluerov2_heavy")))
    assert result.exit_code == 0, result.output
    assert "MOT_1_DIRECTION = -1" in result.output


def test_bad_input_and_no_vehicle(tmp_path: Path) -> None:
    missing = invoke("--config", str(tmp_path / "nope.toml"))
    assert missing.exit_code == 2
    sim = invoke("--config", "sim")
    assert sim.exit_code == 2 and "expected driver.name = 'mavlink'" in sim.output + sim.stderr
    silent = invoke("--config", str(station_file(tmp_path, 9, connect_timeout_s="0.3")))
    assert silent.exit_code == 1 and "could not connect: no HEARTBEAT" in silent.output + silent.stderr
