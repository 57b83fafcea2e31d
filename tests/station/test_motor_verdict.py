"""The motor test judges each thruster by the vehicle's response: the pure verdict on made-up
samples, and the whole command against the simulated ArduSub with a wrong and a right file."""

from __future__ import annotations

import math
import re
import select
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from typer.testing import CliRunner

from station.cli.app import _register, app
from station.motor_verdict import AS_FILE, OPPOSITE, UNCLEAR, Sample, judge
from station.paths import shipped

_register()
YAW_TO_PORT = [0.7, -0.7, 0.0, 0.0, 0.0, -0.19]  # B[:, i] of a front-starboard horizontal (T1)


def samples(t0: float, t1: float, heading=lambda t: 0.0, yaw_rate=lambda t: 0.0, depth=lambda t: 1.0,
            roll=lambda t: 0.0, dt: float = 0.02) -> list[Sample]:
    n = int(round((t1 - t0) / dt))
    ts = [t0 + k * dt for k in range(n)]
    return [Sample(t, depth(t), roll(t), 0.0, heading(t), yaw_rate(t), math.nan, math.nan) for t in ts]


def test_verdict_from_the_sign_of_the_response() -> None:
    base = samples(0.0, 0.5)
    turning_port = samples(0.5, 2.0, heading=lambda t: -0.2 * (t - 0.5))
    turning_starboard = samples(0.5, 2.0, heading=lambda t: 0.2 * (t - 0.5))
    assert judge(YAW_TO_PORT, base, turning_port).verdict == AS_FILE
    wrong = judge(YAW_TO_PORT, base, turning_starboard)
    assert wrong.verdict == OPPOSITE and "yaw +16.7 deg to starboard, the file says to port" in wrong.text
    still = judge(YAW_TO_PORT, base, samples(0.5, 2.0, heading=lambda t: math.radians(0.5)))
    assert still.verdict == UNCLEAR and "no clear response" in still.text


def test_a_vehicle_still_turning_from_before_is_not_counted() -> None:
    # turning to starboard at 0.2 rad/s all along: the spin changed nothing
    rate = lambda t: 0.2  # noqa: E731
    base = samples(0.0, 0.5, heading=lambda t: 0.2 * t, yaw_rate=rate)
    spin = samples(0.5, 2.0, heading=lambda t: 0.2 * t, yaw_rate=rate)
    assert judge(YAW_TO_PORT, base, spin).verdict == UNCLEAR
    # heading wraps through +-pi while turning to port: still one way
    wrapping = samples(0.5, 2.0, heading=lambda t: math.remainder(math.pi - 0.05 - 0.3 * (t - 0.5), 2 * math.pi))
    assert judge(YAW_TO_PORT, samples(0.0, 0.5, heading=lambda t: math.pi - 0.05), wrapping).verdict == AS_FILE


def test_votes_both_ways_are_unclear() -> None:
    vertical = [0.0, 0.0, 1.0, 0.218, -0.12, 0.0]  # pushes down, rolls starboard down, pitches nose down
    base = samples(0.0, 0.5)
    down_rolling_port = samples(0.5, 2.0, depth=lambda t: 1.0 + 0.05 * (t - 0.5), roll=lambda t: -0.1 * (t - 0.5))
    mixed = judge(vertical, base, down_rolling_port)
    assert mixed.verdict == UNCLEAR and "heave +0.073 m down, the file says down" in mixed.text


@pytest.fixture
def ardusub_at_depth() -> Iterator[int]:
    """The simulated ArduSub in passthrough, 1 m down (its frame, MOT_n_DIRECTION +1)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "station.cli.sim_vehicle", "mavlink", "--vehicle", "bluerov2_heavy", "--passthrough",
         "--start-depth", "1.0", "--listen", "udpin:127.0.0.1:0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], 30.0)
        line = proc.stdout.readline() if ready else ""  # type: ignore[union-attr]
        found = re.search(r"on udpin:127\.0\.0\.1:(\d+)", line)
        assert found, f"sim-vehicle did not start: {line!r}"
        yield int(found.group(1))
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


def motor_test(tmp_path: Path, port: int, vehicle: str, *extra: str):
    text = shipped("station", "mavlink_sim").read_text().replace("udpout:127.0.0.1:14551", f"udpout:127.0.0.1:{port}")
    text = re.sub(r'^vehicle = "[^"]+"', f'vehicle = "{vehicle}"', text, flags=re.M)
    path = tmp_path / f"{vehicle}.toml"
    path.write_text(text)
    return CliRunner().invoke(app, ["motor-test", "--config", str(path), "--thruster", "T1", "--thruster", "T5",
                                    "--thruster", "T6", "--seconds", "1.0", "--pause", "0.5", "--settle", "2",
                                    "--yes", *extra])


@pytest.mark.integration
def test_motor_test_finds_the_wrong_flags_and_passes_the_right_ones(ardusub_at_depth: int, tmp_path: Path) -> None:
    wrong = motor_test(tmp_path, ardusub_at_depth, "bluerov2_heavy", "--suggest")
    assert wrong.exit_code == 1, wrong.output + wrong.stderr
    assert "verdicts: T1 opposite, T5 opposite, T6 as the file says" in wrong.output
    suggested = wrong.output.split("suggested [[thrusters]] lines for ", 1)[1].splitlines()
    assert suggested[0].endswith("bluerov2_heavy.toml:")
    assert [s.strip() for s in suggested[1:3]] == ["T1: reversed = true", "T5: reversed = true"]
    assert "warning: the station would refuse to arm: T1 on RC1" in wrong.stderr  # the parameters said so first
    assert "motor test done: neutral and disarmed" in wrong.output
    right = motor_test(tmp_path, ardusub_at_depth, "bluerov2_heavy_ardusub", "--suggest")
    assert right.exit_code == 0, right.output + right.stderr
    assert "verdicts: T1 as the file says, T5 as the file says, T6 as the file says" in right.output
    assert "suggested" not in right.output and "warning" not in right.stderr


def test_short_spins_are_not_judged() -> None:
    short = judge(YAW_TO_PORT, samples(0.0, 0.5), samples(0.5, 0.8, heading=lambda t: 0.5 * (t - 0.5)))
    assert short.verdict == UNCLEAR and "too short to judge" in short.text
