"""One contract, every driver: the same checks over the sim driver, the MAVLink driver to the
simulated ArduSub vehicle in its own process (UDP on 127.0.0.1), and the SocketCAN driver to
the simulated CAN vehicle on python-can's virtual bus. Like python-can's back2back tests."""

from __future__ import annotations

import math
import re
import select
import subprocess
import sys
import time
from collections.abc import Iterator

import can
import pytest

from drivers import Driver, ThrusterCommands, create_driver
from sim.can_vehicle import CanVehicle, RealtimeRunner, virtual_channel
from sim.vehicle import SimVehicle
from station.clock import RealClock
from station.config.station import load_station
from tests.waiting import wait_until

pytestmark = pytest.mark.integration
WAIT_S = 10.0


def _mavlink_vehicle() -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "station.cli.sim_vehicle", "mavlink", "--vehicle", "bluerov2_heavy",
         "--passthrough", "--listen", "udpin:127.0.0.1:0"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], 30.0)
    line = proc.stdout.readline() if ready else ""
    found = re.search(r"on udpin:[\d.]+:(\d+)", line)
    if not found:
        proc.kill()
        raise RuntimeError(f"sim-vehicle mavlink did not start: {line!r} {proc.communicate(timeout=5)[1]}")
    return proc, int(found.group(1))


@pytest.fixture(params=["sim", "mavlink", "socketcan"])
def link(request) -> Iterator[tuple[Driver, RealClock]]:
    """(an unopened driver talking to a simulated vehicle, the clock it is stamped with)."""
    clock = RealClock()
    if request.param == "sim":
        resolved = load_station("sim")
        params = resolved.vehicle.to_params()
        settings = {**resolved.driver_settings, "lockstep": False, "start_depth_m": 1.0}
        yield create_driver("sim", settings, vehicle=params, now=clock.now), clock
    elif request.param == "mavlink":
        resolved = load_station("mavlink_sim")
        params = resolved.vehicle.to_params()
        proc, port = _mavlink_vehicle()
        settings = {**resolved.driver_settings, "connection": f"udpout:127.0.0.1:{port}"}
        try:
            yield create_driver("mavlink", settings, vehicle=params, now=clock.now), clock
        finally:
            proc.kill()
            proc.communicate(timeout=10)
    else:
        resolved = load_station("can_sim")
        params = resolved.vehicle.to_params()
        channel = virtual_channel("contract")
        bus = can.Bus(interface="virtual", channel=channel)
        vehicle = CanVehicle(SimVehicle(params, seed=2, initial_eta=(0, 0, 1.0, 0, 0, 0)), bus)
        runner = RealtimeRunner(vehicle).start()
        settings = {**resolved.driver_settings, "interface": "virtual", "channel": channel}
        try:
            yield create_driver("socketcan", settings, vehicle=params, now=clock.now), clock
        finally:
            runner.stop()
            bus.shutdown()


def test_every_driver_keeps_the_contract(link):
    driver, clock = link
    assert isinstance(driver, Driver)
    assert driver.n_thrusters == 8
    with driver as opened:
        assert opened is driver

        def fresh():
            m = driver.read(clock.now())
            return m if math.isfinite(m.depth_m) and math.isfinite(m.heading_rad) else None

        m = wait_until(fresh, WAIT_S)
        assert m is not None, "no depth and heading within the wait"
        now = clock.now()
        depth_age, attitude_age, _ = m.ages_s(now)
        assert 0.0 <= depth_age < 1.0 and 0.0 <= attitude_age < 1.0  # stamped on the station clock
        assert 0.0 <= m.depth_m < 2.0  # each simulated vehicle starts near the surface
        assert not m.armed
        assert wait_until(lambda: driver.health(clock.now()).ok, WAIT_S), driver.health(clock.now())

        neutral = ThrusterCommands.neutral(8, clock.now())
        driver.write(neutral)  # disarmed: accepted, nothing moves
        driver.arm()
        small = ThrusterCommands(normalised=(0.1,) * 8, pwm_us=(1540,) * 8, time_s=clock.now())
        for _ in range(10):
            driver.write(small)
            time.sleep(0.02)
        armed = wait_until(lambda: driver.read(clock.now()).armed, 3.0)
        assert armed, "the vehicle never reported armed"
        driver.write(ThrusterCommands.neutral(8, clock.now()))
        driver.disarm()
        assert wait_until(lambda: not driver.read(clock.now()).armed, 3.0)
        health = driver.health(clock.now())
        assert isinstance(health.counters, dict) and health.link_age_s < 1.0


def test_every_drivers_health_counters_are_its_own_and_never_change(link):
    """The log keeps a Health's counters without a copy (station/telemetry.py): each Health
    gets a dict of its own that the driver never changes afterwards (drivers/messages.py)."""
    driver, clock = link
    with driver:
        first = driver.health(clock.now())
        kept = dict(first.counters)
        neutral = ThrusterCommands.neutral(8, clock.now())

        def moved():
            driver.write(neutral)
            driver.read(clock.now())
            h = driver.health(clock.now())
            return h if h.counters != kept else None

        later = wait_until(moved, WAIT_S)
        assert later is not None, "no counter moved within the wait"
        assert later.counters is not first.counters
        assert first.counters == kept
