"""``rov-station motor-test``: one thruster at a time, through the driver seam.

The sim driver is wrapped by a recording double registered under its own registry name
(``drivers.DRIVERS["sim"]`` patched for the test), so every command that reached the driver,
the driver's armed state and the simulator's thrust at each write can be checked; the MCAP the
command wrote is read back. One test runs against the simulated ArduSub vehicle in its own
process over UDP on 127.0.0.1 and reads the servo outputs the vehicle reports.
"""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import types
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import drivers
import station.cli.motor_test  # noqa: F401  (registers the motor-test command on the app)
import station.motor_test as motor_test
from drivers.mavlink.driver import MavlinkDriver
from drivers.messages import DriverError, Health, ThrusterCommands
from drivers.sim_driver import SimDriver
from station.cli.app import app
from station.config.station import load_station
from station.config.vehicle import load_vehicle
from station.logging.reader import read_run
from station.logging.schemas import validate
from station.paths import shipped
from station.thruster_map import ThrusterMap

FAST = ("--seconds", "0.2", "--pause", "0.1", "--settle", "0")
HEAVY = load_vehicle(shipped("vehicles", "bluerov2_heavy")).to_params()
NAMES = [t.name for t in HEAVY.thrusters]
HEAVY_ARDUSUB = load_vehicle(shipped("vehicles", "bluerov2_heavy_ardusub")).to_params()  # mavlink_sim's vehicle


class RecordingSim(SimDriver):
    """The sim driver, recording every call; optional faults injected by the test."""

    instances: list[RecordingSim] = []
    unhealthy_after_spins: int | None = None  # unhealthy once this many writes spun a thruster
    fail_arm = False
    fail_write_at: int | None = None  # this write (1-based) raises once
    sigterm_at_write: int | None = None

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.calls: list[tuple] = []
        type(self).instances.append(self)

    def write(self, commands: ThrusterCommands) -> None:
        n = sum(1 for c in self.calls if c[0].startswith("write")) + 1
        if n == self.fail_write_at:
            self.calls.append(("write-failed",))
            raise DriverError("injected write failure")
        super().write(commands)
        assert self.sim is not None
        self.calls.append(("write", commands, self.armed, self.sim.thrust_n.copy()))
        if n == self.sigterm_at_write:
            os.kill(os.getpid(), signal.SIGTERM)

    def arm(self) -> None:
        self.calls.append(("arm",))
        if self.fail_arm:
            raise DriverError("injected: vehicle refused to arm")
        super().arm()

    def disarm(self) -> None:
        self.calls.append(("disarm",))
        super().disarm()

    def close(self) -> None:
        self.calls.append(("close",))
        super().close()

    def health(self, now_s: float) -> Health:
        spins = sum(1 for c in self.calls if c[0] == "write" and not c[1].is_neutral)
        if self.unhealthy_after_spins is not None and spins >= self.unhealthy_after_spins:
            return Health(ok=False, faults=("link_lost",), detail="injected by the test")
        return super().health(now_s)

    def writes(self) -> list[tuple[ThrusterCommands, bool, np.ndarray]]:
        return [(c[1], c[2], c[3]) for c in self.calls if c[0] == "write"]


def _register(monkeypatch: pytest.MonkeyPatch, name: str, cls: type) -> None:
    """Register ``cls`` as driver ``name`` for this test (the registry imports "module:Class")."""
    module = types.ModuleType("motor_test_doubles")
    module.Double = cls  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "motor_test_doubles", module)
    monkeypatch.setitem(drivers.DRIVERS, name, "motor_test_doubles:Double")


@pytest.fixture
def recording(monkeypatch: pytest.MonkeyPatch) -> type[RecordingSim]:
    cls = type("RecordingSimForTest", (RecordingSim,), {"instances": []})
    _register(monkeypatch, "sim", cls)
    return cls


def invoke(*args: str, input: str | None = None):
    return CliRunner().invoke(app, ["motor-test", *args], input=input)


def nonzero(commands: ThrusterCommands) -> list[int]:
    return [i for i, c in enumerate(commands.normalised) if c != 0.0]


def expected_command(index: int, fraction: float = 0.1, vehicle=HEAVY) -> float:
    f = np.zeros(vehicle.n_thrusters)
    f[index] = fraction * vehicle.thrust_curve.max_forward_n
    return float(ThrusterMap(vehicle.thrust_curve, [t.reversed for t in vehicle.thrusters]).normalised(f)[index])


def check_ended_safely(driver: RecordingSim) -> None:
    """Neutral, disarm, neutral are the last commands; the driver ends disarmed and closed."""
    kinds = [c[0] for c in driver.calls]
    assert kinds[-4:] == ["write", "disarm", "write", "close"], kinds[-6:]
    last = driver.writes()[-1][0]
    assert last.is_neutral and last.pwm_us == (1500,) * 8
    assert driver.writes()[-2][0].is_neutral
    assert not driver.armed


# -- the whole test against the simulator ------------------------------------------------------


def test_each_thruster_alone_in_turn_with_thrust_in_the_simulator(recording, tmp_path: Path) -> None:
    out = tmp_path / "motor.mcap"
    result = invoke("--config", "sim", *FAST, "--out", str(out), "--yes")
    assert result.exit_code == 0, result.output
    (driver,) = recording.instances
    writes = driver.writes()

    # the spun thrusters, in order, each alone, armed, with the station's own inverse curve
    spun = [nonzero(c) for c, _, _ in writes if nonzero(c)]
    assert all(len(s) == 1 for s in spun)
    order = [s[0] for i, s in enumerate(spun) if i == 0 or s != spun[i - 1]]
    assert order == list(range(8))
    for commands, armed, _ in writes:
        if nonzero(commands):
            (i,) = nonzero(commands)
            assert armed
            assert commands.normalised[i] == pytest.approx(expected_command(i))
            assert commands.pwm_us[i] == round(1500 + 400 * expected_command(i))
            assert all(p == 1500 for j, p in enumerate(commands.pwm_us) if j != i)

    # the simulated vehicle got thrust on that thruster: the simulator's thrust as the first
    # neutral write after the spin found it (the physics follows the wall clock, so that is
    # after >= 0.2 s of spin whatever the scheduling; first-order lag of 0.15 s)
    target = 0.1 * HEAVY.thrust_curve.max_forward_n
    for i in range(8):
        spin = [k for k, (c, _, _) in enumerate(writes) if nonzero(c) == [i]]
        # re-sent during the spin (an ArduSub RC override lapses otherwise): every 20 ms, ~10
        # times in 0.2 s, but how many fit is the scheduler's (a worker that stalled ~0.1 s
        # sent 2 in one full run), so only "more than once" is judged here
        assert len(spin) >= 2
        after = writes[spin[-1] + 1]
        assert after[0].is_neutral
        thrust = after[2]
        assert 0.5 * target < thrust[i] <= target
        assert thrust[i] > 2 * np.delete(np.abs(thrust), i).max()  # the others were neutral (spinning down)

    check_ended_safely(driver)
    for name in NAMES:
        assert re.search(rf"^{name}: done after 0\.\d\d s at 5\.\d N .*simulated thrust \d\.\d N on {name}",
                         result.output, re.M), name
    assert "motor test done: neutral and disarmed" in result.output

    # the log says the same: one thruster at a time, neutral last
    run = read_run(out)
    for _, msg in run.on("/thrusters"):
        validate("/thrusters", msg)  # the station's own /thrusters schema
    logged = [msg["thrusters"] for _, msg in run.on("/thrusters")]
    assert len(logged) == len(writes)
    lit = [[j for j, t in enumerate(row) if t["command"] != 0.0] for row in logged]
    assert [s[0] for i, s in enumerate(lit) if s and (i == 0 or s != lit[i - 1])] == list(range(8))
    assert all(t["command"] == 0.0 and t["pwm_us"] == 1500 for t in logged[-1])
    events = [msg["message"] for _, msg in run.on("/events")]
    assert events[0] == "armed" and events[-1] == "neutral and disarmed"
    assert run.metadata["motor_test"]["thrusters"] == ",".join(NAMES)


def test_selected_thrusters_in_the_order_given_and_reversed_flag_honoured(
        recording, tmp_path: Path) -> None:
    vehicle_text = shipped("vehicles", "bluerov2_heavy").read_text()
    t2 = vehicle_text.index('name = "T2"')
    flipped = vehicle_text[:t2] + vehicle_text[t2:].replace("reversed = false", "reversed = true", 1)
    (tmp_path / "heavy_t2_reversed.toml").write_text(flipped)
    station_file = tmp_path / "station.toml"
    station_file.write_text(shipped("station", "sim").read_text().replace(
        'vehicle = "bluerov2_heavy"', 'vehicle = "heavy_t2_reversed.toml"'))
    vehicle = load_station(station_file).vehicle.to_params()
    assert vehicle.thrusters[1].reversed

    result = invoke("--config", str(station_file), "--thruster", "T2", "--thruster", "7", "--thruster", "T2",
                    "--thrust-fraction", "0.2", *FAST, "--yes")
    assert result.exit_code == 0, result.output
    (driver,) = recording.instances
    spun = [(nonzero(c), c, thrust) for c, _, thrust in driver.writes() if nonzero(c)]
    assert [s for i, (s, _, _) in enumerate(spun) if i == 0 or s != spun[i - 1][0]] == [[1], [6]]
    t2_commands = [c for s, c, _ in spun if s == [1]]
    assert all(c.normalised[1] < 0 and c.pwm_us[1] < 1500 for c in t2_commands)  # reversed: negative command
    assert t2_commands[0].normalised[1] == pytest.approx(expected_command(1, 0.2, vehicle))
    # ... and still positive thrust along T2's direction in the simulator
    assert max(thrust[1] for s, _, thrust in spun if s == [1]) > 0.4 * 0.2 * vehicle.thrust_curve.max_forward_n
    assert "T2 (front port" in result.output and "T7 (rear starboard" in result.output and "T1 (" not in result.output
    check_ended_safely(driver)


def test_asks_first_and_spins_only_on_yes(recording) -> None:
    result = invoke("--config", "sim", "--thruster", "T1", *FAST, input="y\n")
    assert result.exit_code == 0, result.output
    assert "spin thrusters on bluerov2_heavy via sim? [y/N]" in result.output
    assert any(nonzero(c) for c, _, _ in recording.instances[0].writes())


@pytest.mark.parametrize("answer", ["n\n", "\n", "yess\n", ""])
def test_refused_prompt_spins_nothing(recording, answer: str) -> None:
    result = invoke("--config", "sim", *FAST, input=answer)
    assert result.exit_code == 1
    assert "spin thrusters on bluerov2_heavy via sim? [y/N]" in result.output
    assert "aborted: nothing spun" in result.output
    (driver,) = recording.instances
    assert ("arm",) not in driver.calls
    assert all(c.is_neutral for c, _, _ in driver.writes())
    assert driver.calls[-1] == ("close",)


# -- stopping early: unhealthy link, errors, signals ---------------------------------------------


def test_unhealthy_driver_stops_the_test_neutral_last(recording) -> None:
    # counted in spinning writes, not all writes: on a loaded machine T1's 0.2 s may hold only a
    # few sends, and a count of all writes then fell in the pause after T1 ("T1: done")
    recording.unhealthy_after_spins = 1
    result = invoke("--config", "sim", *FAST, "--yes")
    assert result.exit_code == 1
    assert "motor test stopped: driver unhealthy: link_lost (injected by the test)" in result.stderr
    (driver,) = recording.instances
    spun = {i for c, _, _ in driver.writes() for i in nonzero(c)}
    assert spun == {0}  # stopped during T1, nothing after
    assert "T1: stopped after" in result.output and "T2 (" not in result.output
    check_ended_safely(driver)


def test_arming_refused_exits_1_with_neutral_and_disarm(recording) -> None:
    recording.fail_arm = True
    result = invoke("--config", "sim", *FAST, "--yes")
    assert result.exit_code == 1
    assert "arming failed: injected: vehicle refused to arm" in result.stderr
    (driver,) = recording.instances
    assert all(c.is_neutral for c, _, _ in driver.writes())
    check_ended_safely(driver)


def test_error_mid_test_still_ends_neutral_and_disarmed(recording) -> None:
    recording.fail_write_at = 8
    result = invoke("--config", "sim", *FAST, "--yes")
    assert result.exit_code == 1
    assert "motor test stopped: DriverError: injected write failure" in result.stderr
    check_ended_safely(recording.instances[0])


def test_sigterm_stops_within_a_period_neutral_last(recording) -> None:
    recording.sigterm_at_write = 5
    previous = signal.getsignal(signal.SIGTERM)
    result = invoke("--config", "sim", "--seconds", "5", "--pause", "0.1", "--yes")
    assert signal.getsignal(signal.SIGTERM) is previous  # handler restored
    assert result.exit_code == 1
    assert "stopped by signal" in result.stderr
    (driver,) = recording.instances
    assert len(driver.writes()) <= 5 + 3  # the signal's cycle, then neutral, disarm, neutral
    check_ended_safely(driver)


# -- bad input: exit 2, naming it, nothing built -------------------------------------------------


@pytest.mark.parametrize("fraction", ["0.31", "0", "-0.1", "1", "nan", "inf"])
def test_thrust_fraction_outside_the_safety_limit_exits_2(recording, fraction: str) -> None:
    result = invoke("--config", "sim", "--thrust-fraction", fraction, "--yes")
    assert result.exit_code == 2
    assert f"--thrust-fraction {float(fraction)}" in result.stderr and "(0, 0.3]" in result.stderr
    assert recording.instances == []


@pytest.mark.parametrize(("option", "value"), [("--seconds", "0"), ("--seconds", "11"), ("--pause", "-1")])
def test_bad_durations_exit_2(recording, option: str, value: str) -> None:
    result = invoke("--config", "sim", option, value, "--yes")
    assert result.exit_code == 2 and option in result.stderr
    assert recording.instances == []


@pytest.mark.parametrize("name", ["T9", "t1", "0", "9", ""])
def test_unknown_thruster_exits_2_naming_it(recording, name: str) -> None:
    result = invoke("--config", "sim", "--thruster", "T1", "--thruster", name, "--yes")
    assert result.exit_code == 2
    assert f"--thruster {name!r}" in result.stderr and "T1, T2, T3" in result.stderr and "1..8" in result.stderr
    assert recording.instances == []


def test_bad_station_file_exits_2_naming_file_and_key(recording, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('rate_hz = 5000\n[driver]\nname = "sim"\n')
    result = invoke("--config", str(bad), "--yes")
    assert result.exit_code == 2
    assert str(bad) in result.stderr and "rate_hz" in result.stderr
    assert recording.instances == []


def test_manual_control_output_is_refused(recording) -> None:
    result = invoke("--config", "mavlink_sim_manual_control", "--yes")
    assert result.exit_code == 2
    assert "driver.output = 'manual_control'" in result.stderr and "passthrough" in result.stderr


# -- the pure parts ----------------------------------------------------------------------------------


def test_selection_by_name_or_index_in_order_once() -> None:
    assert motor_test.select_thrusters(HEAVY, []) == list(range(8))
    assert motor_test.select_thrusters(HEAVY, ["T3", "1", "T3", "8"]) == [2, 0, 7]


def test_description_says_which_way_it_pushes_and_turns() -> None:
    t1 = motor_test.describe(HEAVY, 0)  # front starboard, direction (0.71, -0.71, 0): N = -0.19 m
    assert t1.startswith("T1 (front starboard, at (+0.156, +0.111, +0.085) m) should push the vehicle forward and to port")
    assert t1.endswith("and turn it to port")
    t5 = motor_test.describe(HEAVY, 4)  # front starboard vertical pushing up: K = -0.218 m, M = +0.12 m
    assert "push the vehicle up" in t5 and "roll it port side down" in t5 and "pitch it nose up" in t5


def test_single_thruster_commands_are_exactly_neutral_elsewhere() -> None:
    thruster_map = ThrusterMap(HEAVY.thrust_curve, [False] * 8)
    c = motor_test.single_thruster_commands(HEAVY, thruster_map, 5, 4.0, time_s=1.25)
    assert nonzero(c) == [5] and c.time_s == 1.25
    assert c.normalised[5] == pytest.approx(float(thruster_map.curve_command(np.array(4.0))))
    assert c.wrench == pytest.approx(tuple(HEAVY.allocation_array()[:, 5] * 4.0))


# -- against the simulated ArduSub vehicle in its own process, over UDP -----------------------------


class RecordingMavlink(MavlinkDriver):
    """The MAVLink driver, recording at each write the command and the servo outputs the
    vehicle last reported (SERVO_OUTPUT_RAW)."""

    instances: list[RecordingMavlink] = []

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.seen: list[tuple[ThrusterCommands, tuple[int, ...]]] = []
        type(self).instances.append(self)

    def write(self, commands: ThrusterCommands) -> None:
        super().write(commands)
        self.seen.append((commands, tuple(self.status().servo_us)))


@pytest.fixture
def ardusub_process() -> Iterator[int]:
    """``sim-vehicle mavlink --passthrough`` listening on an ephemeral port of 127.0.0.1."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "station.cli.sim_vehicle", "mavlink", "--vehicle", "bluerov2_heavy", "--passthrough",
         "--listen", "udpin:127.0.0.1:0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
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


@pytest.mark.integration
def test_passthrough_motor_test_drives_each_servo_in_turn(ardusub_process: int, monkeypatch, tmp_path: Path) -> None:
    cls = type("RecordingMavlinkForTest", (RecordingMavlink,), {"instances": []})
    _register(monkeypatch, "mavlink", cls)
    station_file = tmp_path / "mavlink_sim.toml"
    # the link and staleness limits widened: this test checks which servo each command drives, and
    # on a loaded 2-core machine the two processes were starved past the pool's 1 s (link_lost)
    text = shipped("station", "mavlink_sim").read_text()
    for pool, loose in (("udpout:127.0.0.1:14551", f"udpout:127.0.0.1:{ardusub_process}"),
                        ("link_timeout_s = 1.0", "link_timeout_s = 5.0"),
                        ("depth_stale_s = 0.5", "depth_stale_s = 2.0"),
                        ("attitude_stale_s = 0.5", "attitude_stale_s = 2.0")):
        assert pool in text, pool
        text = text.replace(pool, loose)
    station_file.write_text(text)
    result = invoke("--config", str(station_file), "--thruster", "T1", "--thruster", "T6",
                    "--seconds", "0.6", "--pause", "0.3", "--settle", "0", "--yes")
    assert result.exit_code == 0, result.output + result.stderr
    (driver,) = cls.instances
    for index in (0, 5):
        pwm = round(1500 + 400 * expected_command(index, vehicle=HEAVY_ARDUSUB))
        servos = [servo for c, servo in driver.seen if nonzero(c) == [index] and len(servo) >= 8]
        assert servos, f"no SERVO_OUTPUT_RAW while {NAMES[index]} ran"
        # the vehicle's own report: the tested channel at the commanded pulse, every other one neutral
        assert any(s[index] == pwm and all(s[j] == 1500 for j in range(8) if j != index) for s in servos), servos
        assert f"{NAMES[index]}: done after" in result.output
        assert f"vehicle reported SERVO{index + 1} {pwm} us" in result.output
    assert driver.seen[-1][0].is_neutral
    assert "motor test done: neutral and disarmed" in result.output


def test_the_next_spin_waits_for_the_roll_and_pitch_to_calm_not_only_the_yaw() -> None:
    # Seen under load (2026-12-22): T6 spun while the vehicle still swung 20-35 deg from T5's
    # spin, with a yaw rate under 3 deg/s, and its depth's baseline trend made it "unclear".
    def at(t_s: float, roll_deg: float, pitch_deg: float = 0.0, yaw_rate_deg_s: float = 0.0) -> drivers.Measurement:
        return drivers.Measurement(roll_rad=np.radians(roll_deg), pitch_rad=np.radians(pitch_deg),
                                   yaw_rate_rad_s=np.radians(yaw_rate_deg_s), attitude_time_s=t_s)

    swinging = motor_test._Calm()
    assert not any([swinging(at(0.1 * k, 30.0 - 10.0 * 0.1 * k)) for k in range(6)])  # rolling back at 10 deg/s
    pitching = motor_test._Calm()
    assert not any([pitching(at(0.1 * k, 0.0, 2.0 + 5.0 * 0.1 * k)) for k in range(6)])
    still = motor_test._Calm()
    assert [still(at(0.1 * k, 5.0 + 0.1 * 0.1 * k)) for k in range(4)] == [False, False, True, True]  # 0.2 s seen
    turning = motor_test._Calm()
    assert not any([turning(at(0.1 * k, 5.0, yaw_rate_deg_s=5.0)) for k in range(6)])
    # a driver without attitude times: the yaw rate alone, as before
    assert motor_test._Calm()(drivers.Measurement(yaw_rate_rad_s=0.0))
    assert motor_test._Calm()(drivers.Measurement(roll_rad=float("nan"), yaw_rate_rad_s=0.0, attitude_time_s=1.0))
