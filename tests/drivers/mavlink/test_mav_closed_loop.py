"""The station loop with FSMC against the simulated ArduSub vehicle in its own process, over UDP.

The flights run at the wall clock's pace (SPEED 1), as in the pool. The test without a flight
(arming refused) runs both ends FAST times faster than the wall clock: the vehicle with
``--speed``, the station on a real clock scaled by the same factor (``station.runtime.RealClock``
replaced for the test). Everything else is as in the pool: sockets, threads, heartbeats,
acknowledgements, the shipped station files.
"""

from __future__ import annotations

import dataclasses
import math
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import station.runtime as runtime
from drivers.messages import DriverError
from station.config.station import load_station
from station.loop import Request
from station.safety import SafetyState

pytestmark = pytest.mark.integration
# The flights at the wall clock's pace. At 2x a 20 ms tick has 10 ms of wall time, which a loaded
# 2-core machine does not give the station's loop and driver threads: with two CPU-bound processes
# beside it 460-540 of 700 ticks ran late, 14 s of ticks took 19-26 s and the heading, held within
# 2-3 deg at 1x, swung 5-12 deg in the last 2 s (measured 2026-12-22). At 1x, same load: 280-360
# late, 14.5-17 s, within 2.6 deg.
SPEED = 1.0
FAST = 2.0  # the arming refusal flies nothing: twice the wall clock's pace
STALL_FACTOR = 2.0
DEPTH_M = 1.5
HEADING_RAD = math.radians(90.0)


class ScaledClock:
    """The monotonic clock running ``speed`` times faster (the vehicle runs at the same speed)."""

    realtime = True
    speed = SPEED

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    def sleep_until(self, t_s: float) -> None:
        remaining = (t_s - self.now()) / self.speed
        if remaining > 0.0:
            time.sleep(remaining)


class FastClock(ScaledClock):
    speed = FAST


@pytest.fixture
def scaled_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runtime, "RealClock", ScaledClock)


@pytest.fixture
def fast_clock(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(runtime, "RealClock", FastClock)


def build(config: str, port: int, speed: float = SPEED):
    resolved = load_station(config)
    # Twice the pool's wall-clock tolerance of scheduling jitter: limits in sim seconds grow with
    # the speed (a 0.5 s stale limit at speed 2 would be 0.25 s of wall time), and a two-core machine
    # shared by several test runs stalls a process for over 0.5 s now and then (seen: depth 0.53
    # s of wall time old at load 13).
    safety = resolved.config.safety
    slack = {
        "depth_stale_s": safety.depth_stale_s * speed * STALL_FACTOR,
        "attitude_stale_s": safety.attitude_stale_s * speed * STALL_FACTOR,
        "max_consecutive_overruns": int(safety.max_consecutive_overruns * speed),
        # On a loaded machine every loop delay is ``speed`` x longer in sim time, and at 2x the
        # leveller then rolled the vehicle in a limit cycle (58 deg peak to peak and 42 deg of
        # roll measured at load 12): what the outcome monitors are for (station/outcomes.py;
        # tests/station/test_incidents.py), not what this test is about: they only warn here.
        "oscillation": safety.oscillation.model_copy(update={"action": "warn"}),
        "attitude": safety.attitude.model_copy(update={"action": "warn"}),
    }
    config = resolved.config.model_copy(update={"safety": safety.model_copy(update=slack)})
    resolved = dataclasses.replace(resolved, config=config)
    link_timeout_s = resolved.driver_settings.get("link_timeout_s", 1.0) * speed
    # heartbeats every 0.3 wall s = 0.75 sim s: the vehicle's 5 s GCS failsafe is in sim time
    overrides = {"connection": f"udpout:127.0.0.1:{port}", "heartbeat_period_s": 0.3, "link_timeout_s": link_timeout_s}
    return runtime.build_station(resolved, lockstep=False, driver_overrides=overrides)


def hold_depth_and_turn(station) -> list:
    loop = station.loop
    loop.arm()
    loop.request(Request("setpoint", targets=(None, None, DEPTH_M, HEADING_RAD)))
    results: list = []
    loop.run(duration_s=14.0, on_tick=results.append)
    return results


def check_settled(station, results: list) -> None:
    final = results[-1]
    assert final.safety_state == SafetyState.ARMED, station.loop.supervisor.cause
    tail = results[-100:]  # the last 2 s of loop time
    depth_error = max(abs(r.state.position[2] - DEPTH_M) for r in tail)
    heading_error = max(abs(math.remainder(r.state.position[3] - HEADING_RAD, 2 * math.pi)) for r in tail)
    late = sum(r.lateness_s > 0.5 * station.loop.period_s for r in results)
    assert depth_error < 0.1, (depth_error, f"{late} of {len(results)} ticks late")
    assert heading_error < math.radians(5), (math.degrees(heading_error), f"{late} of {len(results)} ticks late")
    assert max(r.state.position[2] for r in results) < DEPTH_M + 0.25  # no big overshoot


@pytest.mark.usefixtures("scaled_clock")
def test_fsmc_holds_depth_and_turns_in_passthrough(vehicle_process) -> None:
    # The simulated hull is not the station's file: less damped and heavier, as a real one can be.
    vp = vehicle_process("--vehicle", "bluerov2_heavy", "--passthrough", "--speed", str(SPEED),
                         "--sim-scale", "damping=0.8,mass=1.1")
    station = build("mavlink_sim", vp.port)
    feed = station.loop.feed.subscribe()  # the loop hands the driver's events to the operator
    try:
        results = hold_depth_and_turn(station)
        check_settled(station, results)
        driver = station.loop.driver
        assert driver.read(station.loop.clock.now()).dvl_valid  # 1.5 m down, 2.5 m above the bottom
        status = driver.status()
        assert any(abs(p - 1500) > 20 for p in status.servo_us[4:8])  # verticals on their own channels
        station.loop.request(Request("disarm"))
        station.loop.run(duration_s=2.5)
        assert not driver.read(station.loop.clock.now()).armed
        texts = [text for _, _, text in driver.drain_events()]
        while not feed.empty():
            texts.append(feed.get().text)
        assert "Arming motors" in texts and "Disarming motors" in texts
        health = driver.health(station.loop.clock.now())
        assert health.ok and health.counters.get("rx_bad_crc", 0) == 0 and health.counters["rx_frames"] > 500
    finally:
        station.close()
    assert "armed=False" in vp.stop()


@pytest.mark.usefixtures("fast_clock")
def test_the_published_heavy_file_in_passthrough_is_refused_arming(vehicle_process, tmp_path: Path) -> None:
    """Issue 9, incident 1: bluerov2_heavy's flags against ArduSub as it ships (MOT_n_DIRECTION +1)
    would spin, roll and sink the vehicle; the pre-arm check refuses, naming the six thrusters."""
    vp = vehicle_process("--vehicle", "bluerov2_heavy", "--passthrough", "--speed", str(FAST))
    config = tmp_path / "published_heavy.toml"
    text = Path(load_station("mavlink_sim").path).read_text()  # type: ignore[arg-type]
    config.write_text(re.sub(r'^vehicle = "[^"]+"', 'vehicle = "bluerov2_heavy"', text, flags=re.M))
    station = build(str(config), vp.port, FAST)
    loop = station.loop
    try:
        ticket = loop.arm()
        results: list = []
        loop.run(duration_s=loop.arm_timeout_s + 2.0, on_tick=results.append)
        assert ticket.outcome is not None and ticket.outcome.status == "refused", ticket.outcome
        reason = ticket.outcome.text
        for name in ("T1", "T2", "T3", "T4", "T5", "T8"):
            assert f"{name} on RC{name[1]} -> SERVO{name[1]}: the file says" in reason
            assert f"correct the file's [[thrusters]] {name}: reversed = true" in reason
        assert "T6 on RC6" not in reason and "T7 on RC7" not in reason
        assert all(r.safety_state != SafetyState.ARMED and r.commands.is_neutral for r in results)
        assert not loop.driver.read(loop.clock.now()).armed
    finally:
        station.close()
    assert "armed=False" in vp.stop()


@pytest.mark.usefixtures("scaled_clock")
def test_fsmc_in_manual_control_then_the_vehicle_dies(vehicle_process) -> None:
    vp = vehicle_process("--vehicle", "bluerov2_heavy", "--speed", str(SPEED))
    station = build("mavlink_sim_manual_control", vp.port)
    loop = station.loop
    try:
        results = hold_depth_and_turn(station)
        check_settled(station, results)
        timeout = loop.driver.settings.link_timeout_s
        vp.kill()
        killed_at = loop.clock.now()
        after: list = []
        lost_at: list[float] = []
        age_when_lost: list[float] = []

        def on_tick(result) -> None:
            after.append(result)
            health = loop.driver.health(result.t_s)
            if not lost_at and "link_lost" in health.faults:
                lost_at.append(result.t_s)
                age_when_lost.append(health.link_age_s)

        loop.run(duration_s=timeout + 1.0, on_tick=on_tick)
        # the driver reports link loss once its timeout has passed since the last frame, and the loop
        # sees it at the next tick (allowing for a tick and a blocked disarm's wait slice). Timed from
        # the last frame, not from the kill: on a loaded machine the vehicle may have sent its last
        # one well before it was killed (seen: 0.13 s at load 12).
        assert lost_at and timeout <= age_when_lost[0] <= timeout + 0.5, (age_when_lost, timeout)
        last_frame_at = lost_at[0] - age_when_lost[0]
        assert last_frame_at <= killed_at + 0.1  # nothing from the dead vehicle but what was already on its way
        failsafe = next(r for r in after if r.safety_state == SafetyState.FAILSAFE)
        assert failsafe.t_s <= lost_at[0] + 0.02  # stale sensors may trip it first; link loss at the latest
        assert all(r.commands.is_neutral for r in after if r.t_s >= failsafe.t_s)  # failsafe_action = neutral
        health = loop.driver.health(loop.clock.now())
        assert not health.ok and "link_lost" in health.faults and health.link_age_s > timeout
        with pytest.raises(DriverError, match="cannot confirm disarming"):
            loop.driver.disarm()
    finally:
        station.close()


def test_killed_station_is_disarmed_by_the_vehicles_gcs_failsafe(vehicle_process, tmp_path: Path) -> None:
    """``rov-station run`` armed in its own process, then SIGKILL: no neutral, no disarm, no goodbye."""
    from drivers.mavlink.wire import WireCodec

    vp = vehicle_process("--vehicle", "bluerov2_heavy", "--passthrough", "--fs-gcs-timeout", "2",
                         "--fs-pilot-input", "0")
    config = tmp_path / "station.toml"
    shipped = Path(load_station("mavlink_sim").path)  # type: ignore[arg-type]
    config.write_text(shipped.read_text().replace("udpout:127.0.0.1:14551", vp.address))
    proc = subprocess.Popen(
        [sys.executable, "-c", "from station.cli.app import main; main()", "run", "--config", str(config), "--arm",
         "--no-console", "--out", str(tmp_path / "run.mcap")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline:
            line = proc.stdout.readline()  # type: ignore[union-attr]
            if "-> ARMED" in line or not line:
                break
        assert "-> ARMED" in line, line  # printed once the vehicle confirmed it
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        killed = time.monotonic()
        observer = WireCodec(255, 190)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("127.0.0.1", 0))
            sock.settimeout(5.0)
            # any valid frame from system 255 but a heartbeat: the vehicle sends here now
            sock.sendto(observer.encode(observer.mav.timesync_encode(0, 1)), ("127.0.0.1", vp.port))
            armed_seen = disarmed_at = None
            texts = []
            while disarmed_at is None and time.monotonic() - killed < 8.0:
                for msg in observer.decode(sock.recvfrom(65535)[0]).messages:
                    if msg.get_type() == "STATUSTEXT":
                        texts.append(msg.text)
                    if msg.get_type() == "HEARTBEAT":
                        if msg.base_mode & 128:
                            armed_seen = True
                        elif armed_seen:
                            disarmed_at = time.monotonic()
        assert armed_seen, "the vehicle was not armed when the station died"
        # FS_GCS_TIMEOUT 2 s after the last heartbeat, which left up to 1 s before the kill
        assert disarmed_at is not None and 0.9 < disarmed_at - killed < 4.0
        assert "MYGCS: heartbeat lost" in texts and "Disarming motors" in texts
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=10)
