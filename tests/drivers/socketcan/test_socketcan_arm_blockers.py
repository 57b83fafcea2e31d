"""The SocketCAN driver's arm blockers (Health.arm_blockers): no vehicle status yet, a status
too old, and the messages the station flies on arriving below their rate floor (a share of
the DBC's GenMsgCycleTime), each a readable line the pre-arm check refuses on."""

from __future__ import annotations

FLOWN = {
    "DEPTH": {"Depth": 1.5},
    "ATTITUDE": {"Heading": 90.0, "YawRate": 0.0, "Roll": 0.0, "Pitch": 0.0},
    "VEHICLE_STATUS": {"BatteryVoltage": 15.8},
}


def stream(vehicle, driver, clock, seconds, period_s=0.02, skip=()):
    """Every ``period_s`` of station time: one of each flown-on frame (but ``skip``), then a
    health call, as the loop makes one per tick. Returns the last Health."""
    health = None
    for _ in range(int(round(seconds / period_s))):
        clock.t += period_s
        names = [n for n in FLOWN if n not in skip]
        before = driver.store.counters()["rx_total"]
        for name in names:
            vehicle.send(name, **FLOWN[name])
        assert driver.store.wait_for_frames(before + len(names), timeout_s=2.0)
        health = driver.health(clock())
    return health


def test_no_status_yet_blocks_arming_with_a_readable_reason(make_driver, vehicle, clock):
    driver = make_driver()
    health = stream(vehicle, driver, clock, 0.2, skip=("VEHICLE_STATUS",))
    assert "no VEHICLE_STATUS from the vehicle yet" in health.arm_blockers
    assert "heartbeat_lost" in health.faults


def test_steady_streams_clear_the_blockers_once_their_rate_is_measured(make_driver, vehicle, clock):
    driver = make_driver(rate_window_s=0.5)
    early = stream(vehicle, driver, clock, 0.2)
    assert any("rate not measured yet" in b for b in early.arm_blockers), early.arm_blockers
    later = stream(vehicle, driver, clock, 0.6)
    assert later.ok and later.arm_blockers == ()


def test_a_slow_depth_stream_blocks_arming_naming_its_rate_and_floor(make_driver, vehicle, clock):
    driver = make_driver(rate_window_s=0.5, rate_floor=0.5)
    stream(vehicle, driver, clock, 0.6)
    health = None
    for _ in range(6):  # depth at ~4 Hz for 1.44 s; the DBC's DEPTH cycle is 50 ms: floor 10 Hz
        before = driver.store.counters()["rx_total"]
        vehicle.send("DEPTH", **FLOWN["DEPTH"])
        assert driver.store.wait_for_frames(before + 1, timeout_s=2.0)
        health = stream(vehicle, driver, clock, 0.24, skip=("DEPTH",))
    blockers = [b for b in health.arm_blockers if b.startswith("DEPTH")]
    assert len(blockers) == 1, health.arm_blockers
    assert "below its floor of 10.0 Hz" in blockers[0]
    rate = float(blockers[0].split(" at ")[1].split(" Hz")[0])
    assert 2.0 < rate < 8.0  # about 4 Hz, counted over a window of 0.5 s


def test_a_status_older_than_its_timeout_blocks_arming(make_driver, vehicle, clock):
    driver = make_driver(status_timeout_s=0.3)
    stream(vehicle, driver, clock, 0.6)
    health = stream(vehicle, driver, clock, 0.5, skip=("VEHICLE_STATUS",))
    assert any(b.startswith("VEHICLE_STATUS last heard") and "status_timeout_s 0.3" in b
               for b in health.arm_blockers), health.arm_blockers


def test_a_closed_driver_says_so():
    from drivers.socketcan import SocketCanDriver
    from station.config.vehicle import load_vehicle

    driver = SocketCanDriver({"interface": "virtual", "channel": "never-opened"},
                             vehicle=load_vehicle("bluerov2_heavy").to_params(), now=lambda: 0.0)
    assert driver.health(0.0).arm_blockers == ("the CAN bus is not open",)
