"""Bad input and interruptions, as a user meets them: real subprocesses of the installed entry
point, real files in tmp_path. Each case checks the exit code, that the message names what
was wrong (option, file, path), that no traceback is printed and that nothing is left behind."""

from __future__ import annotations

import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")
BINARY = bytes(range(256)) * 4 + b"\x89PNG\x00\xff\xfe"  # not UTF-8, not TOML, not MCAP


def rov(*args: str, timeout: float = 120, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def files_in(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def refused(out: subprocess.CompletedProcess[str], code: int = 2) -> str:
    """The run ended with ``code``, no traceback; returns stderr."""
    assert out.returncode == code, (out.returncode, out.stdout, out.stderr)
    assert "Traceback" not in out.stderr and "Traceback" not in out.stdout, out.stderr
    return out.stderr


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def binary_file(tmp_path: Path) -> Path:
    path = tmp_path / "photo.toml"
    path.write_bytes(BINARY)
    return path


# -- configuration files -------------------------------------------------------------------
@pytest.mark.parametrize("command", [
    ["check-config", "{f}"],
    ["sim", "--config", "{f}", "--no-progress", "--out", "{d}/x.mcap"],
    ["sim", "--vehicle", "{f}", "--no-progress", "--out", "{d}/x.mcap"],
    ["run", "--config", "{f}", "--no-console", "--duration", "1", "--out", "{d}/x.mcap"],
    ["compare", "--mission", "{f}", "--out", "{d}/cmp"],
])
def test_a_binary_file_as_a_config_is_a_named_error(tmp_path, binary_file, command):
    args = [a.format(f=binary_file, d=tmp_path) for a in command]
    err = refused(rov(*args))
    assert str(binary_file) in err and "binary file" in err
    assert files_in(tmp_path) == {binary_file.name}


@pytest.mark.parametrize("text", ["", "# a station file still to be written\n\n# nothing here yet\n"])
def test_an_empty_station_file_is_refused_not_run_as_the_simulator(tmp_path, text):
    station = tmp_path / "station.toml"
    station.write_text(text)
    err = refused(rov("check-config", str(station)))
    assert f"{station}: driver = <missing>" in err and "[driver]" in err
    err = refused(rov("run", "--config", str(station), "--no-console", "--duration", "1",
                      "--out", str(tmp_path / "x.mcap")))
    assert "driver" in err
    assert files_in(tmp_path) == {"station.toml"}


def test_check_config_takes_shipped_names_like_the_other_commands():
    out = rov("check-config", "sim", "bluerov2_heavy", "fsmc", "depth_step")
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("ok: ") == 4
    assert "station: driver sim" in out.stdout and "vehicle bluerov2_heavy" in out.stdout
    err = refused(rov("check-config", "no_such_name"))
    assert "no_such_name" in err and "shipped" in err and "bluerov2_heavy" in err


def test_values_typed_on_the_command_line_are_not_blamed_on_the_station_file(tmp_path):
    err = refused(rov("sim", "--rate", "5000", "--out", str(tmp_path / "x.mcap")))
    assert "sim.toml" not in err
    assert "command line: --rate 5000" in err and "rate_hz" in err
    err = refused(rov("sim", "--vehicle", "nope.toml", "--out", str(tmp_path / "x.mcap"), cwd=tmp_path))
    assert "sim.toml" not in err and "--vehicle" in err and str(tmp_path / "nope.toml") in err
    assert files_in(tmp_path) == set()


# -- options ---------------------------------------------------------------------------------
@pytest.mark.parametrize("command,option", [
    (["sim", "--seed", "-1", "--no-progress"], "--seed"),
    (["sim", "--duration", "-1", "--no-progress"], "--duration"),
    (["compare", "--mission", "depth_step", "--duration", "-1"], "--duration"),
    (["compare", "--mission", "depth_step", "--duration", "0"], "--duration"),
    (["compare", "--mission", "depth_step", "--seed", "-1"], "--seed"),
    (["sim-vehicle", "mavlink", "--vehicle", "bluerov2_heavy", "--duration", "-1"], "--duration"),
    (["sim-vehicle", "can", "--vehicle", "bluerov2_heavy", "--duration", "-1"], "--duration"),
    (["sim-vehicle", "can", "--vehicle", "bluerov2_heavy", "--seed", "-1"], "--seed"),
    (["sim-vehicle", "mavlink", "--vehicle", "bluerov2_heavy", "--sim-scale", "damping=-1"], "--sim-scale"),
    (["sim-vehicle", "can", "--vehicle", "bluerov2_heavy", "--sim-scale", "drag=0.5"], "--sim-scale"),
])
def test_bad_option_values_exit_2_naming_the_option_and_leave_nothing(tmp_path, command, option):
    out_args = ["--out", str(tmp_path / ("x.mcap" if command[0] == "sim" else "cmp"))] if command[0] != "sim-vehicle" else []
    err = refused(rov(*command, *out_args, cwd=tmp_path))
    assert option in err
    assert files_in(tmp_path) == set()  # not even an empty MCAP


def test_out_a_folder_names_the_path(tmp_path):
    folder = tmp_path / "logs"
    folder.mkdir()
    err = refused(rov("sim", "--duration", "1", "--no-progress", "--out", str(folder)))
    assert f"--out {folder}: is a folder" in err
    assert files_in(tmp_path) == {"logs"}


def test_a_log_folder_that_cannot_be_made_is_refused_before_the_run(tmp_path):
    blocker = tmp_path / "runs"
    blocker.write_text("a file where the log folder should be")
    err = refused(rov("sim", "--duration", "1", "--no-progress", "--out", str(blocker / "x.mcap")))
    assert f"--out {blocker / 'x.mcap'}: {blocker} is not a folder" in err
    assert files_in(tmp_path) == {"runs"}


def test_sim_vehicle_can_with_a_binary_dbc(tmp_path):
    dbc = tmp_path / "rov.dbc"
    dbc.write_bytes(BINARY)
    err = refused(rov("sim-vehicle", "can", "--vehicle", "bluerov2_heavy", "--serve", "127.0.0.1:0",
                      "--dbc", str(dbc), "--duration", "1"))
    assert f"--dbc {dbc}" in err and "not a DBC file" in err
    assert "not properly shut down" not in err


def test_sim_vehicle_can_on_a_busy_port_names_the_address():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        err = refused(rov("sim-vehicle", "can", "--vehicle", "bluerov2_heavy", "--serve", f"127.0.0.1:{port}",
                          "--duration", "1"), code=1)
    assert f"127.0.0.1:{port} is already in use" in err and "Errno 98" not in err
    assert "not properly shut down" not in err


def test_help_shows_no_bool_metavars():
    for command in (["sim"], ["run"], ["sim-vehicle", "can"]):  # the root app and the sim-vehicle group
        out = rov(*command, "--help")
        assert out.returncode == 0, out.stderr
        assert "<bool>" not in out.stdout, command
        assert "--help" in out.stdout


# -- logs: report, recover -------------------------------------------------------------------
@pytest.fixture(scope="module")
def sim_log(tmp_path_factory) -> Path:
    log = tmp_path_factory.mktemp("logs") / "short.mcap"
    out = rov("sim", "--mission", "paper_yaw", "--duration", "4", "--out", str(log), "--no-progress")
    assert out.returncode == 0, out.stderr
    return log


def test_report_of_a_folder_or_into_an_existing_file(tmp_path, sim_log):
    err = refused(rov("report", str(tmp_path)))
    assert f"{tmp_path}: is a folder" in err
    existing = tmp_path / "notes.txt"
    existing.write_text("keep me")
    err = refused(rov("report", str(sim_log), "--out", str(existing)))
    assert f"--out {existing}: is a file" in err
    assert existing.read_text() == "keep me"
    assert files_in(tmp_path) == {"notes.txt"}


def test_report_of_a_killed_log_says_how_to_recover_it(tmp_path, sim_log):
    cut = tmp_path / "killed.mcap"
    data = sim_log.read_bytes()
    cut.write_bytes(data[: len(data) // 2])  # what SIGKILL leaves: no summary, no footer
    err = refused(rov("report", str(cut), "--out", str(tmp_path / "rep")))
    assert f"rov-station recover {cut}" in err
    assert "station.logging.reader" not in err
    assert files_in(tmp_path) == {"killed.mcap"}


@pytest.mark.parametrize("content", ["binary", "header_only"])
def test_recover_of_an_unrecoverable_file_fails_and_writes_nothing(tmp_path, sim_log, content):
    src = tmp_path / "broken.mcap"
    src.write_bytes(BINARY if content == "binary" else sim_log.read_bytes()[:60])  # magic + header, no message
    dst = tmp_path / "fixed.mcap"
    err = refused(rov("recover", str(src), str(dst)))
    assert str(src) in err
    assert not dst.exists()
    assert files_in(tmp_path) == {"broken.mcap"}


def test_report_of_a_run_log_names_no_empty_mission(tmp_path):
    log = tmp_path / "run.mcap"
    out = rov("run", "--config", "sim", "--arm", "--duration", "2", "--no-console", "--out", str(log))
    assert out.returncode == 0, out.stderr
    report = rov("report", str(log), "--out", str(tmp_path / "rep"))
    assert report.returncode == 0, report.stderr
    text = (tmp_path / "rep" / "summary.md").read_text()
    assert "mission ," not in text and "mission none (operator commands)" in text


# -- links that cannot be reached ------------------------------------------------------------
def test_run_that_cannot_connect_leaves_no_log(tmp_path):
    station = tmp_path / "station.toml"
    station.write_text(f'[driver]\nname = "socketcan"\ninterface = "socketcand"\nchannel = "rov0"\n'
                       f'host = "127.0.0.1"\nport = {free_port()}\n')
    err = refused(rov("run", "--config", str(station), "--no-console", "--duration", "1",
                      "--out", str(tmp_path / "run.mcap")), code=1)
    assert "could not start" in err and "no socketcand server at 127.0.0.1:" in err
    assert files_in(tmp_path) == {"station.toml"}


def test_a_missing_can_interface_is_said_plainly(tmp_path):
    station = tmp_path / "station.toml"
    station.write_text('[driver]\nname = "socketcan"\ninterface = "socketcan"\nchannel = "nocan7"\n')
    err = refused(rov("run", "--config", str(station), "--no-console", "--duration", "1",
                      "--out", str(tmp_path / "run.mcap")), code=1)
    assert "'nocan7'" in err
    assert "no SocketCAN support" in err or "no CAN interface 'nocan7'" in err, err
    assert not re.search(r"\[Errno \d+\]", err)
    assert files_in(tmp_path) == {"station.toml"}


# -- interrupted runs ------------------------------------------------------------------------
def wait_for_size(path: Path, size: int, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and (not path.exists() or path.stat().st_size < size):
        time.sleep(0.05)
    assert path.exists() and path.stat().st_size >= size, "the run never got under way"


def test_ctrl_c_on_sim_shows_where_it_stopped_and_exits_130(tmp_path):
    log = tmp_path / "rt.mcap"
    proc = subprocess.Popen([EXE, "sim", "--realtime", "--mission", "paper_yaw", "--duration", "60",
                             "--out", str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "COLUMNS": "100"})
    wait_for_size(log, 20_000)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr
    stopped = re.search(r"stopped by SIGINT at (\d+\.\d) s of 60 s", stdout)
    assert stopped, stdout
    bar = stdout.splitlines()[0]
    assert bar.startswith("paper_yaw") and f"{stopped.group(1)} s" in bar  # the bar ends where the run did
    assert float(stopped.group(1)) < 30.0


def test_sigterm_on_sim_exits_143(tmp_path):
    log = tmp_path / "rt.mcap"
    proc = subprocess.Popen([EXE, "sim", "--realtime", "--mission", "paper_yaw", "--duration", "60",
                             "--out", str(log), "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    wait_for_size(log, 20_000)
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 143, stderr
    assert "stopped by SIGTERM" in stdout


