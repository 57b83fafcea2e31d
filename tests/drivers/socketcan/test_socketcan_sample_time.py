"""Each CAN sample carries its frame's bus-side time stamp (python-can ``timestamp``: the
kernel's, socketcand's) beside the station-clock arrival; the sensor checks' rate limits use
it, so frames queued while the receive thread waited are not judged as one instant
(station/sensor_checks.py, "Two clocks")."""

from __future__ import annotations

import math

import pytest

from drivers.socketcan.store import bus_time_s
from station.estimator import Estimator


def _attitude(vehicle, heading_deg: float, stamp: float):
    msg = vehicle.frame("ATTITUDE", Heading=heading_deg % 360.0, YawRate=100.0, Roll=0.0, Pitch=0.0)
    msg.timestamp = stamp
    return msg


def test_the_bus_time_stamp_is_the_sample_time_and_arrival_the_age(make_driver, vehicle, clock):
    driver = make_driver()
    depth = vehicle.frame("DEPTH", Depth=2.0)
    depth.timestamp = 1_700_000_000.25
    driver.store.on_message_received(depth)  # what the Notifier's thread calls
    driver.store.on_message_received(_attitude(vehicle, 90.0, 1_700_000_000.5))
    m = driver.read(clock())
    assert m.depth_time_s == clock() and m.depth_sample_s == 1_700_000_000.25
    assert m.attitude_time_s == clock() and m.attitude_sample_s == 1_700_000_000.5
    assert math.isnan(m.dvl_sample_s)  # no DVL frame yet


@pytest.mark.parametrize("raw", [0.0, -5.0, math.nan, math.inf, None, "12.5", True])
def test_an_unusable_bus_time_stamp_is_none(raw):
    assert math.isnan(bus_time_s(raw))


def test_frames_queued_while_the_thread_waited_with_honest_motion_do_not_trip(make_driver, vehicle, clock):
    """A turn at 100 deg/s; 0.4 s of ATTITUDE frames (on the bus 20 ms apart) taken by the
    receive thread at one instant, the station ticking once in the middle of them."""
    driver = make_driver()
    est = Estimator()
    est.driven = True
    est.wrench = (0.0, 0.0, 0.0, 0.0, 0.0, 20.0)
    bus0 = 1_700_000_000.0
    causes = []

    def on_time(k: int) -> None:
        clock.t = 100.0 + 0.02 * k
        driver.store.on_message_received(_attitude(vehicle, 2.0 * k, bus0 + 0.02 * k))
        causes.append(est.update(driver.read(clock()), clock()).sensor_causes)

    for k in range(50):
        on_time(k)
    clock.t = 100.0 + 0.02 * 70
    driver.store.on_message_received(_attitude(vehicle, 2.0 * 50, bus0 + 0.02 * 50))
    causes.append(est.update(driver.read(clock()), clock()).sensor_causes)
    for k in range(51, 70):
        driver.store.on_message_received(_attitude(vehicle, 2.0 * k, bus0 + 0.02 * k))
    for k in range(71, 120):
        on_time(k)
    assert all(c == () for c in causes), next(c for c in causes if c)
