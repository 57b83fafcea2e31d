"""The command line as a user types it: real subprocesses of the installed entry point."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from station.logging.reader import read_run
from station.paths import config_dir

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")


def rov(*args, timeout=120, **kw):
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout, **kw)


def test_version():
    out = rov("--version")
    assert out.returncode == 0
    assert out.stdout.startswith("rov-station ")


def test_each_command_imports_only_the_modules_that_register_it():
    import importlib

    from station.cli import app as cli

    for name in cli.COMMAND_MODULES:
        importlib.import_module(name)
    registered: dict[str, set[str]] = {c.name: {c.callback.__module__} for c in cli.app.registered_commands}
    for group in cli.app.registered_groups:
        registered[group.name] = {c.callback.__module__ for c in group.typer_instance.registered_commands}
    assert {k: set(v) for k, v in cli.COMMANDS.items()} == registered
    assert {m for mods in cli.COMMANDS.values() for m in mods} == set(cli.COMMAND_MODULES)
    probe = ("import sys; from station.cli import app; app._register(sys.argv[1:]); "
             "print(sorted(m for m in sys.modules if m.startswith('station.cli.')))")
    out = subprocess.run([sys.executable, "-c", probe, "check-config", "x.toml"], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "['station.cli.app', 'station.cli.check_config', 'station.cli.common']", out.stderr
    out = subprocess.run([sys.executable, "-c", probe, "--help"], capture_output=True, text=True, timeout=60)
    assert all(m in out.stdout for m in cli.COMMAND_MODULES), out.stdout


def test_sim_writes_a_log_and_prints_a_summary(tmp_path):
    # a path longer than a pipe's 80 columns, with brackets: printed whole on one line, as it is
    log = tmp_path / ("a-folder-name-long-enough-" * 3) / "[run]" / "first.mcap"
    log.parent.mkdir(parents=True)
    out = rov("sim", "--mission", "paper_yaw", "--duration", "20", "--out", str(log), "--no-progress",
              env={**os.environ, "COLUMNS": "80"})
    assert out.returncode == 0, out.stderr
    for word in ("surge", "sway", "heave", "yaw", "RMS", "overruns", "dropped"):
        assert word in out.stdout, word
    assert f"log: {log}  (" in out.stdout, out.stdout
    run = read_run(log)
    assert len(run.messages["/loop"]) == 1000


def test_sim_flies_another_vehicle_in_a_current(tmp_path):
    log = tmp_path / "wu.mcap"
    out = rov(
        "sim", "--mission", "paper_yaw", "--duration", "4", "--out", str(log), "--no-progress",
        "--sim-vehicle", "bluerov2_heavy_wu2018", "--sim-scale", "damping=0.6", "--current", "0.2@90",
    )
    assert out.returncode == 0, out.stderr
    run = read_run(log)
    assert run.metadata["run"]["sim_vehicle"] == "bluerov2_heavy_wu2018 (scaled)"
    assert run.metadata["run"]["vehicle"] == "bluerov2_heavy"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--current", "0.2@north"], "--current"),
        (["--sim-scale", "drag=2"], "--sim-scale"),
        (["--sim-vehicle", "bluerov2"], "thrusters"),
        (["--sim-vehicle", "no_such_vehicle"], "no_such_vehicle"),
        (["--floor-depth", "-1"], "--floor-depth"),
    ],
)
def test_sim_bad_plant_options_exit_2(tmp_path, args, needle):
    out = rov("sim", "--duration", "1", "--out", str(tmp_path / "x.mcap"), "--no-progress", *args)
    assert out.returncode == 2, out.stdout
    assert needle in out.stderr


def test_sim_bad_value_exits_2_naming_the_key(tmp_path):
    out = rov("sim", "--rate", "5000", "--out", str(tmp_path / "x.mcap"))
    assert out.returncode == 2
    assert "rate_hz" in out.stderr and "5000" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_sim_bad_file_exits_2_naming_file_and_key(tmp_path):
    bad = tmp_path / "bad_mission.toml"
    bad.write_text('name = "x"\nduration_s = 10\n[[steps]]\nt_s = 1\ndepth_m = -3\n')
    out = rov("sim", "--mission", str(bad), "--out", str(tmp_path / "x.mcap"))
    assert out.returncode == 2
    assert str(bad) in out.stderr and "steps[0].depth_m" in out.stderr and "-3" in out.stderr


def test_sim_missing_file_exits_2(tmp_path):
    out = rov("sim", "--vehicle", str(tmp_path / "nope.toml"))
    assert out.returncode == 2
    assert "nope.toml" in out.stderr and "does not exist" in out.stderr


def test_check_config_accepts_every_shipped_file():
    files = sorted(str(p) for p in config_dir().rglob("*.toml") if "foxglove" not in p.parts)
    out = rov("check-config", *files)
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("ok: ") == len(files)


def test_check_config_rejects_a_broken_file(tmp_path):
    folder = tmp_path / "controllers"
    folder.mkdir()
    bad = folder / "fsmc_bad.toml"
    text = (config_dir() / "controllers" / "fsmc.toml").read_text()
    bad.write_text(text + "\nunexpected_key = 1\n")
    out = rov("check-config", str(bad))
    assert out.returncode == 2
    assert str(bad) in out.stderr and "unexpected_key" in out.stderr


def test_sigint_during_a_realtime_run_leaves_a_complete_log_ending_neutral(tmp_path):
    log = tmp_path / "rt.mcap"
    proc = subprocess.Popen([EXE, "sim", "--realtime", "--mission", "paper_yaw", "--duration", "60",
                             "--out", str(log), "--no-progress"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # wait until the run is under way: the log has flushed at least one chunk of ticks
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and (not log.exists() or log.stat().st_size < 20_000):
        time.sleep(0.1)
    assert log.exists(), "the run never started writing its log"
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130, stderr  # 128 + SIGINT, as a shell reports it; the log is complete all the same
    run = read_run(log)  # a complete file: summary and footer present
    thrusters = run.messages["/thrusters"]
    assert thrusters, "no thruster messages"
    last = thrusters[-1][1]
    assert all(t["command"] == 0.0 and t["pwm_us"] == 1500 for t in last["thrusters"])
    assert any("(shutdown)" in m["message"] for _, m in run.messages["/events"])
    assert len(run.messages["/loop"]) < 3000  # it really was interrupted


def test_recover_rescues_a_log_cut_short(tmp_path):
    log = tmp_path / "full.mcap"
    assert rov("sim", "--mission", "paper_yaw", "--duration", "10", "--out", str(log), "--no-progress").returncode == 0
    data = log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])  # what a SIGKILL leaves: no summary, no footer
    fixed = tmp_path / "fixed.mcap"
    out = rov("recover", str(cut), str(fixed))
    assert out.returncode == 0, out.stderr
    run = read_run(fixed)
    assert 0 < len(run.messages["/loop"]) < 500
    bad = rov("recover", str(tmp_path / "missing.mcap"), str(tmp_path / "o.mcap"))
    assert bad.returncode == 2


def test_run_realtime_with_the_configured_driver_and_sigterm(tmp_path):
    log = tmp_path / "run.mcap"
    proc = subprocess.Popen([EXE, "run", "--config", "sim", "--arm", "--mission", "paper_yaw",
                             "--duration", "60", "--out", str(log), "--no-console"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    while not any("-> MISSION" in line for line in seen) and len(seen) < 20:
        seen.append(proc.stderr.readline())  # printed by the first armed tick: the loop is running
    assert any("safety: ARMED -> MISSION" in line for line in seen), seen
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 143, stderr  # 128 + SIGTERM
    assert "stopped by SIGTERM:" in stderr
    run = read_run(log)
    assert run.metadata["run"]["clock"] == "realtime"
    states = [m["state"] for _, m in run.messages["/safety"]]
    assert "MISSION" in states and states[-1] in ("MISSION", "DISARMED")
    last = run.messages["/thrusters"][-1][1]
    assert all(t["pwm_us"] == 1500 for t in last["thrusters"])


def test_run_operator_console_over_stdin(tmp_path):
    log = tmp_path / "console.mcap"
    script = "arm\ndepth 1.2 heading 45\nbogus\nnorth 1e9\n"
    out = subprocess.run([EXE, "run", "--config", "sim", "--duration", "3", "--out", str(log)],
                         input=script, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    lines = out.stderr.splitlines()
    assert "console: acked: arm: vehicle armed (ARMED)" in lines, out.stderr
    assert "console: accepted: setpoint: depth 1.20 m, heading 45.0 deg" in lines, out.stderr
    assert any(line.startswith("refused: bogus: 'bogus': unknown command") for line in lines), out.stderr
    assert "refused: north 1e9: north 1e+09 m: expected within +-1000 m of the origin" in lines, out.stderr
    assert "safety: DISARMED -> ARMED (console)" in lines, out.stderr
    assert not any(line.startswith("ok:") for line in lines)
    run = read_run(log)
    _, heading_ref = run.series("/control/reference", "heading_deg_d")
    assert heading_ref[-1] > 5.0  # the shaped heading reference is on its way to 45 degrees


def test_bench_prints_the_loop_table_and_rejects_an_unknown_section():
    out = rov("bench", "--quick", "--only", "loop", timeout=300)
    assert out.returncode == 0, out.stderr
    for name in ("tick compute p99", "bare sleep lateness p99 @ 50 Hz", "loop lateness p99 @ 500 Hz",
                 "sim real-time factor"):
        assert name in out.stdout, name
    assert "failed" not in out.stdout
    bad = rov("bench", "--only", "gpu")
    assert bad.returncode == 2 and "gpu" in bad.stderr
