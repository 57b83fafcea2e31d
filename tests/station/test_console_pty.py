"""The terminal console in a pseudo-terminal, as an operator meets it: every refusal prints
its reason, the space bar is an emergency stop, and the status panel is drawn."""

import shutil
import sys
from pathlib import Path

import pytest

from station.logging.reader import read_run

pexpect = pytest.importorskip("pexpect", reason="pexpect (the [test] extra) drives the pseudo-terminal")
EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals are POSIX")


def test_keys_refusals_and_the_space_bar_stop(tmp_path):
    log = tmp_path / "pty.mcap"
    child = pexpect.spawn(EXE, ["run", "--config", "sim", "--duration", "60", "--out", str(log)],
                          encoding="utf-8", timeout=20, dimensions=(40, 200))
    try:
        child.expect("space E-STOP")  # the panel's key line: the panel is up
        child.expect("state")
        for key, reason in [
            ("h", "refused: hold: cannot hold in state DISARMED: arm first"),
            ("r", r"refused: reset: no emergency stop to reset \(state DISARMED\)"),
            ("c", r"refused: clear: not in failsafe \(state DISARMED\)"),
            ("a", r"acked: arm: vehicle armed \(ARMED\)"),
            (":north=1e9\r", r"refused: north=1e9: north 1e\+09 m: expected within \+-1000 m of the origin"),
            (":depth=0.5\r", "accepted: setpoint: depth 0.50 m"),
            (":fly\r", "refused: fly: 'fly': unknown command"),
            (" ", r"accepted: estop: ESTOP latched"),
            ("a", r"refused: arm: cannot arm: emergency stop is latched \(reset it first\)"),
            ("d", "accepted: disarm: emergency stop latched"),
        ]:
            child.send(key)
            child.expect(reason)
        child.expect("ESTOP")  # the panel's state row
        child.send("q")
        child.expect("stopped: ")
        child.expect(pexpect.EOF)
    finally:
        child.close(force=True)
    assert child.exitstatus == 0
    run = read_run(log)
    safety = run.messages["/safety"]
    estop_at = next(t for t, m in safety if m["state"] == "ESTOP")
    after = [m for t, m in run.messages["/thrusters"] if t > estop_at]
    assert after and all(th["pwm_us"] == 1500 for m in after for th in m["thrusters"])
    events = [m["message"] for _, m in run.messages["/events"]]
    assert any(e.startswith("console: accepted: estop") for e in events)


def test_link_lost_every_cause_is_printed_and_clear_and_arm_are_refused_with_the_reason(tmp_path):
    faults = tmp_path / "link.toml"
    faults.write_text('[faults]\n[[faults.fault]]\nkind = "link_down"\nstart_s = 3.0\nduration_s = 120.0\n')
    child = pexpect.spawn(EXE, ["run", "--config", "sim", "--duration", "60", "--out", str(tmp_path / "link.mcap"),
                                "--faults", str(faults)],
                          encoding="utf-8", timeout=20, dimensions=(40, 200))
    try:
        child.expect("space E-STOP")
        child.send("a")
        child.expect(r"acked: arm: vehicle armed")
        # the link goes down 3 s into the run: the first cause, then each new one, as it comes
        child.expect(r"safety: ARMED -> FAILSAFE \((depth|heading)_stale")
        child.expect(r"fault: new cause: (depth|heading)_stale")
        child.expect(r"fault: driver fault: link_lost")
        child.send("c")
        child.expect(r"refused: clear: cause remains: .*link_lost")
        child.send("a")
        child.expect(r"refused: arm: cannot arm: in failsafe \(.*\); clear it first")
        child.send(" ")
        child.expect(r"accepted: estop: ESTOP latched")
        child.send("q")
        child.expect("stopped: ")
        child.expect(pexpect.EOF)
    finally:
        child.close(force=True)
    assert child.exitstatus == 0
