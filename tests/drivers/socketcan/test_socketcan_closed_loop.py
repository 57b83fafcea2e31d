"""The station loop over CAN, in real time, with the FSMC: over python-can's virtual bus to a
simulated CAN vehicle in this process, and over socketcand (TCP on loopback) to the vehicle
in its own process. Arm, depth and heading steps, disarm; a vehicle that stops talking is a
failsafe within the link timeout; a station that stops makes the vehicle go neutral."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import can
import numpy as np
import pytest

from sim.can_vehicle import CanVehicle, RealtimeRunner, virtual_channel
from sim.perturb import VehicleScale, scale_vehicle
from sim.vehicle import SimVehicle
from station.config.station import load_station
from station.loop import Request
from station.runtime import build_station
from station.safety import SafetyState

pytestmark = pytest.mark.integration

START_DEPTH_M = 0.6
LINK_TIMEOUT_S = 0.3
# The simulated hull is not the station's file: less damped and heavier, as a real one can be.
TRUTH = VehicleScale(damping=0.8, mass=1.1)
MISSION = f"""name = "can_steps"
description = "depth and heading steps over CAN"
duration_s = 8.0

[start]
depth_m = {START_DEPTH_M}
heading_deg = 0.0

[shaping]
north = {{ max_velocity = 0.3, max_acceleration = 0.2 }}
east = {{ max_velocity = 0.3, max_acceleration = 0.2 }}
depth = {{ max_velocity = 0.4, max_acceleration = 0.4 }}
heading = {{ max_velocity = 60.0, max_acceleration = 120.0 }}

[[steps]]
t_s = 0.5
depth_m = 1.0
heading_deg = 30.0
label = "steps"
"""
HAS_VCAN = Path("/sys/class/net/vcan0").exists()
NO_VCAN = "no vcan0 here: this kernel has no vcan module (`ip link add dev vcan0 type vcan` fails)"


@pytest.fixture
def mission(tmp_path):
    path = tmp_path / "can_steps.toml"
    path.write_text(MISSION)
    return path


def station_for(mission_path, log_path=None, link_timeout_s=None, **driver):
    """The can_sim station on ``driver``; ``link_timeout_s`` shorter than the file's 0.5 s only
    for the tests of link loss (a vehicle process starved for 0.3 s at load 9 is a true
    link_lost, and failed the steps tests)."""
    resolved = load_station("can_sim", mission=str(mission_path) if mission_path else None)
    overrides = dict(driver) if link_timeout_s is None else {"link_timeout_s": link_timeout_s, **driver}
    return build_station(resolved, lockstep=False, log_path=log_path, driver_overrides=overrides)


def run_script(station, script, duration_s):
    """Run the real-time loop; ``script`` is [(t_s after start, action(loop, result))]."""
    pending = sorted(script, key=lambda item: item[0])
    results = []
    t0 = None

    def on_tick(result):
        nonlocal t0
        t0 = result.t_s if t0 is None else t0
        results.append(result)
        while pending and result.t_s - t0 >= pending[0][0]:
            pending.pop(0)[1](station.loop, result)

    station.loop.run(duration_s, on_tick=on_tick)
    return results, t0


def steps_scenario(station):
    """Arm, run the step mission, disarm; returns the tick results."""
    mission = station.resolved.mission
    script = [
        (0.4, lambda loop, r: loop.arm()),
        (0.6, lambda loop, r: loop.start_mission(mission)),
        (6.6, lambda loop, r: loop.request(Request("disarm"))),
    ]
    sup = station.loop.supervisor
    trip, sup.trips_seen = sup.trip, []

    def recording_trip(t_s, cause, *args, **kwargs):  # every cause as it came (disarm clears them)
        if sup.state not in (SafetyState.DISARMED, SafetyState.FAILSAFE):
            sup.trips_seen.append(cause)
        return trip(t_s, cause, *args, **kwargs)

    sup.trip = recording_trip
    results, _ = run_script(station, script, 7.0)
    return results


def check_steps(results, station=None):
    at_end = [r for r in results if r.safety_state == SafetyState.MISSION]
    assert at_end, "never reached MISSION"
    failsafe = [r for r in results if r.safety_state == SafetyState.FAILSAFE]
    if failsafe:  # say why (a flake at load 8 once went uncaptured)
        first, cause = failsafe[0], () if station is None else getattr(station.loop.supervisor, "trips_seen", ())[:3]
        s = first.state
        late = sum(r.lateness_s > 0.02 for r in results)
        raise AssertionError(f"failsafe at {first.t_s - results[0].t_s:.2f} s: {cause!r}; ages depth "
                             f"{s.depth_age_s:.3f} attitude {s.attitude_age_s:.3f} dvl {s.dvl_age_s:.3f} s, "
                             f"sensor causes {s.sensor_causes}; {late} of {len(results)} ticks late")
    last = at_end[-1]
    assert last.state.depth_m == pytest.approx(1.0, abs=0.08)
    assert math.degrees(last.state.heading_rad) == pytest.approx(30.0, abs=3.0)
    assert results[-1].safety_state == SafetyState.DISARMED
    assert results[-1].commands.is_neutral


@pytest.fixture(params=["virtual", "vcan0"])
def in_process_vehicle(request, params):
    """The simulated CAN vehicle in this process, on python-can's virtual bus, and (where the
    kernel has it) on vcan0: the same tests over both. Returns (vehicle, driver overrides)."""
    if request.param == "vcan0":
        if not HAS_VCAN:
            pytest.skip(NO_VCAN)
        bus = can.Bus(interface="socketcan", channel="vcan0")
        overrides = {"interface": "socketcan", "channel": "vcan0"}
    else:
        channel = virtual_channel("closed-loop")
        bus = can.Bus(interface="virtual", channel=channel)
        overrides = {"interface": "virtual", "channel": channel}
    vehicle = CanVehicle(SimVehicle(scale_vehicle(params, TRUTH), seed=5, initial_eta=(0, 0, START_DEPTH_M, 0, 0, 0)), bus)
    runner = RealtimeRunner(vehicle).start()
    yield vehicle, overrides
    runner.stop()
    bus.shutdown()


def test_steps_over_the_bus(in_process_vehicle, mission, tmp_path):
    from station.logging.reader import read_run

    vehicle, bus = in_process_vehicle
    station = station_for(mission, tmp_path / "can.mcap", **bus)
    try:
        results = steps_scenario(station)
        assert not vehicle.armed and np.all(vehicle.applied_commands == 0.0)
    finally:
        station.close()
    check_steps(results, station)
    run = read_run(tmp_path / "can.mcap")
    health = [m for _, m in run.messages["/vehicle/health"]]
    assert health and health[-1]["counters"]["rx_frames"] > 500 and health[-1]["counters"]["rx_bad_length"] == 0
    assert run.metadata["run"]["driver"] == "socketcan"


def test_silent_vehicle_is_a_failsafe_within_the_link_timeout(in_process_vehicle):
    vehicle, bus = in_process_vehicle
    station = station_for(None, link_timeout_s=LINK_TIMEOUT_S, **bus)
    muted_at = []

    def mute(loop, result):
        vehicle.muted = True
        muted_at.append(result.t_s)

    try:
        results, _ = run_script(station, [(0.4, lambda loop, r: loop.arm()), (1.0, mute)], 1.8)
        causes = station.loop.supervisor.failsafe_causes
    finally:
        station.close()
    failsafe = next(r for r in results if r.safety_state == SafetyState.FAILSAFE)
    assert failsafe.t_s - muted_at[0] <= LINK_TIMEOUT_S + 2 * station.loop.period_s
    # On a loaded machine the vehicle may also have missed the station's heartbeat just before
    # it froze (and said so); link loss must be among the causes either way.
    assert any(c.startswith("link_lost") for c in causes), causes


def test_silent_station_leaves_the_vehicle_neutral(in_process_vehicle):
    vehicle, bus = in_process_vehicle
    station = station_for(None, **bus)
    try:
        script = [(0.4, lambda loop, r: loop.arm()),
                  (0.6, lambda loop, r: loop.request(Request("setpoint", targets=(None, None, 1.2, None))))]
        run_script(station, script, 1.5)  # then the station stops ticking, its link still open
        assert vehicle.armed and np.any(vehicle.applied_commands != 0.0)
        store = station.loop.driver.store

        def timed_out(s):
            status = s.latest("VEHICLE_STATUS")
            return status is not None and status.values["CommandTimeout"] == 1

        assert store.wait_until(timed_out, timeout_s=3.0)
        assert np.all(vehicle.applied_commands == 0.0)
    finally:
        station.close()


# -- across a process boundary ------------------------------------------------------------
@pytest.fixture(scope="module")
def vehicle_process():
    """``sim-vehicle can`` in its own process on an ephemeral loopback port."""
    cmd = [sys.executable, "-m", "station.cli.sim_vehicle_can", "can", "--vehicle", "bluerov2_heavy",
           "--serve", "127.0.0.1:0", "--start-depth", str(START_DEPTH_M), "--seed", "5", "--sim-scale", TRUTH.describe()]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    line = proc.stdout.readline()
    assert "socketcand 127.0.0.1:" in line, line + proc.stderr.read()
    port = int(line.split("socketcand 127.0.0.1:")[1].split()[0])
    yield proc, port
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGCONT)
        proc.terminate()
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err


def test_steps_over_socketcand_across_processes(vehicle_process, mission):
    proc, port = vehicle_process
    station = station_for(mission, interface="socketcand", channel="rov0", host="127.0.0.1", port=port)
    try:
        results = steps_scenario(station)
        health = station.loop.driver.health(station.loop.clock.now())
    finally:
        station.close()
    check_steps(results, station)
    assert health.counters["rx_frames"] > 500 and health.counters["rx_stale_counter"] == 0


def test_frozen_vehicle_process_is_a_failsafe_within_the_link_timeout(vehicle_process):
    proc, port = vehicle_process
    station = station_for(None, link_timeout_s=LINK_TIMEOUT_S, interface="socketcand", channel="rov0",
                          host="127.0.0.1", port=port)
    frozen_at: list[float] = []
    results: list = []
    tickets: list = []
    loop = station.loop

    def on_tick(result) -> None:
        # arm at 0.4 s; once armed (the pre-arm check can take longer than 0.6 s on a loaded
        # machine: frozen while still disarmed there is no failsafe to see) and 1 s in, freeze;
        # stop once the link timeout and a margin have passed (a deadline of 15 s in all)
        results.append(result)
        t = result.t_s - results[0].t_s
        if len(results) == 1 + round(0.4 / loop.period_s):
            tickets.append(loop.arm())
        elif (not frozen_at and tickets and tickets[-1].outcome is not None
              and result.safety_state == SafetyState.DISARMED):
            tickets.append(loop.arm())  # refused (the vehicle process starved past 0.3 s at load 9): again
        if not frozen_at and t >= 1.0 and result.safety_state == SafetyState.ARMED:
            os.kill(proc.pid, signal.SIGSTOP)  # the vehicle's electronics hang: no frames at all
            frozen_at.append(result.t_s)
        if (frozen_at and result.t_s - frozen_at[0] > LINK_TIMEOUT_S + 0.5) or t > 15.0:
            loop.stop()

    try:
        loop.run(16.0, on_tick=on_tick)
        causes = station.loop.supervisor.failsafe_causes
    finally:
        os.kill(proc.pid, signal.SIGCONT)
        station.close()
    assert frozen_at, "the station never armed"
    failsafe = next(r for r in results if r.safety_state == SafetyState.FAILSAFE)
    # seen at the tick after the timeout: two periods, plus however late those ticks ran (an
    # overrun on a loaded machine: 0.03 s seen at load 6)
    late = max(r.lateness_s for r in results if frozen_at[0] <= r.t_s <= failsafe.t_s)
    assert failsafe.t_s - frozen_at[0] <= LINK_TIMEOUT_S + 2 * station.loop.period_s + late
    # On a loaded machine the vehicle may also have missed the station's heartbeat just before
    # it froze (and said so); link loss must be among the causes either way.
    assert any(c.startswith("link_lost") for c in causes), causes


def test_silent_station_across_processes_the_vehicle_reports_neutral(vehicle_process):
    proc, port = vehicle_process
    station = station_for(None, interface="socketcand", channel="rov0", host="127.0.0.1", port=port)
    loop = station.loop
    store = loop.driver.store
    ticks: list = []

    def on_tick(result) -> None:
        # arm at 0.4 s, then tick until the vehicle says it is armed (the pre-arm check can take
        # longer than the 0.6 s this gave it on a loaded machine), 10 s at most; then go silent
        ticks.append(result)
        if len(ticks) == 1 + round(0.4 / loop.period_s):
            loop.arm()
        status = store.latest("VEHICLE_STATUS")
        armed = status is not None and status.values["Armed"] == 1
        if (armed and len(ticks) * loop.period_s >= 1.0) or len(ticks) * loop.period_s > 10.0:
            loop.stop()

    try:
        loop.run(11.0, on_tick=on_tick)
        status = store.latest("VEHICLE_STATUS")
        assert status is not None and status.values["Armed"] == 1 and status.values["CommandTimeout"] == 0

        def neutral(s):
            st = s.latest("VEHICLE_STATUS")
            return st is not None and st.values["CommandTimeout"] == 1

        assert store.wait_until(neutral, timeout_s=3.0)
    finally:
        station.close()
