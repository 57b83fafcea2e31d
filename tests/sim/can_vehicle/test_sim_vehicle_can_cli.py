"""``sim-vehicle can`` as a user types it: bad input is refused with exit code 2 and a
one-line reason; a served vehicle is reachable over socketcand and stops cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import can
import pytest
from typer.testing import CliRunner

import station.cli.sim_vehicle_can  # noqa: F401  (registers the command)
from station.cli import app as app_module
from station.cli.sim_vehicle import sim_vehicle_app


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--serve", "localhost"], "--serve localhost: expected HOST:PORT (e.g. 127.0.0.1:29536) or off"),
        (["--serve", "127.0.0.1:99999"], "--serve 127.0.0.1:99999: expected HOST:PORT"),
        (["--bus", "vcan0"], "--bus vcan0: expected virtual or INTERFACE:CHANNEL"),
        (["--serve", "off"], "--serve off with --bus virtual: nothing could reach the vehicle"),
        (["--esc", "pwm"], "--esc pwm: expected dbc or dronecan"),
        (["--command-timeout", "0"], "--command-timeout 0.0: expected a positive number of seconds"),
        (["--dbc", "/nonexistent.dbc"], "--dbc /nonexistent.dbc: expected a DBC file"),
    ],
)
def test_bad_options_are_refused_with_exit_code_2(args, message):
    result = CliRunner().invoke(sim_vehicle_app, ["can", "--vehicle", "bluerov2_heavy", *args])
    assert result.exit_code == 2, result.output
    assert f"rov-station: error: {message}" in result.output


def test_a_bad_vehicle_file_names_the_file(tmp_path):
    bad = tmp_path / "v.toml"
    bad.write_text('name = "x"\nmass_kg = -1\n')
    result = CliRunner().invoke(sim_vehicle_app, ["can", "--vehicle", str(bad), "--serve", "127.0.0.1:0"])
    assert result.exit_code == 2
    assert f"rov-station: error: {bad}:" in result.output


@pytest.mark.integration
def test_served_vehicle_talks_over_socketcand_and_stops_on_sigterm():
    cmd = [sys.executable, "-m", "station.cli.sim_vehicle_can", "can", "--vehicle", "bluerov2_heavy",
           "--serve", "127.0.0.1:0", "--start-depth", "1.5"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        line = proc.stdout.readline()
        assert "bluerov2_heavy (8 thrusters, ESC input dbc) on socketcand 127.0.0.1:" in line, line
        port = int(line.split("socketcand 127.0.0.1:")[1].split()[0])
        bus = can.Bus(interface="socketcand", channel="rov0", host="127.0.0.1", port=port)
        try:
            bus.send(can.Message(arbitration_id=0x110, is_extended_id=False, data=b"\x00"))  # a heartbeat
            depth = None
            for _ in range(100):
                msg = bus.recv(0.5)
                if msg is not None and msg.arbitration_id == 0x200:
                    depth = int.from_bytes(bytes(msg.data[:3]), "little", signed=True) * 0.001
                    break
            assert depth == pytest.approx(1.5, abs=0.05)
        finally:
            bus.shutdown()
        os.kill(proc.pid, signal.SIGUSR1)
        assert "muted = True" in proc.stdout.readline()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "sim-vehicle can: stopped after" in out and "rx_heartbeat 1" in out


def test_registered_as_rov_station_sim_vehicle_can():
    assert "station.cli.sim_vehicle_can" in app_module.COMMAND_MODULES
    app_module._register()
    result = CliRunner().invoke(app_module.app, ["sim-vehicle", "can", "--help"])
    assert result.exit_code == 0 and "--serve" in result.output
