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
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from station.cli.app import _register, app
from station.motor_test import BASELINE_S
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
                                    "--thruster", "T6", "--seconds", "1.0", "--pause", "1.0", "--settle", "2",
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


VERTICAL = [0.0, 0.0, 1.0, 0.218, -0.12, 0.0]  # B[:, i] of a vertical: pushes down, rolls starboard down, nose down


def sinking_spin(seed: int, heave_m: float = 0.0, baseline_s: float = 1.0) -> tuple[list[Sample], list[Sample]]:
    """A vertical thruster's spin as the simulated ArduSub shows it (tests/station probe runs,
    2026-12-22): the vehicle sinking at 2 cm/s, its depth measured at 10 Hz with 4 mm of noise
    (to the millimetre) and read every 20 ms; the spin rolls and pitches it 10 deg the file's
    way and adds ``heave_m`` (m, down) of depth by its end. (baseline 0.5 s, spin 1 s)"""
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 0.1)
    measured = {k: phase + 0.1 * k for k in range(-12, 26)}
    depth = {k: round(1.55 + 0.02 * t + 4e-3 * rng.standard_normal(), 3) for k, t in measured.items()}

    def read(t_s: float) -> Sample:
        k = max(k for k, t in measured.items() if t <= t_s)  # the latest measurement at t_s
        t_m = measured[k]
        spun = min(max(t_m - baseline_s, 0.0), 1.0)
        return Sample(t_s, depth[k] + heave_m * spun, math.radians(10.0) * spun, -math.radians(10.0) * spun, 0.0, 0.0,
                      math.nan, math.nan, depth_time_s=t_m, attitude_time_s=t_m)

    n = round(baseline_s / 0.02)
    return [read(0.02 * k) for k in range(n)], [read(baseline_s + 0.02 * k) for k in range(51)]


def test_depth_noise_extrapolated_over_the_spin_rarely_votes() -> None:
    # The flake of "T5 unclear": the baseline's trend, fitted to its few noisy depths and
    # extrapolated over the spin, voted "up" against the roll and pitch. Over these 200 spins the
    # judge before this test voted so in 16 with the motor test's 0.5 s baseline. Now each depth
    # counts once, at its own time, a change within 3 sigma of its estimate is no vote, and the
    # motor test fits 1 s of baseline (station/motor_test.py BASELINE_S).
    def unclear(baseline_s: float) -> list[int]:
        return [seed for seed in range(200)
                if judge(VERTICAL, *sinking_spin(seed, baseline_s=baseline_s)).verdict != AS_FILE]

    assert len(unclear(0.5)) <= 5  # 4 at this commit
    assert len(unclear(BASELINE_S)) <= 2  # 2 at this commit (1 s of baseline)
    # a heave the size of a real one still votes, either way
    down = judge(VERTICAL, *sinking_spin(0, heave_m=0.1))
    assert down.verdict == AS_FILE and re.search(r"heave \+0\.0[5-9]\d* m down, the file says down", down.text), down.text
    up = judge(VERTICAL, *sinking_spin(0, heave_m=-0.1))
    assert up.verdict == UNCLEAR and re.search(r"heave -0\.0[5-9]\d* m up, the file says down", up.text), up.text


def test_a_heading_in_its_own_frame_is_judged_at_its_own_time() -> None:
    # CAN: the attitude's time is its oldest frame's; a heading frame arriving alone is new data
    base = [replace(s, attitude_time_s=0.0, heading_time_s=s.t_s) for s in samples(0.0, 0.5)]
    spin = [replace(s, attitude_time_s=0.0, heading_time_s=s.t_s) for s in samples(0.5, 2.0, heading=lambda t: -0.2 * (t - 0.5))]
    assert judge(YAW_TO_PORT, base, spin).verdict == AS_FILE
