"""The SocketCAN driver against a scripted vehicle on python-can's virtual bus: decoding to
SI, the arm handshake, neutral unless armed, heartbeats, and every health fault."""

from __future__ import annotations

import math
import threading

import can
import pytest

from drivers import Driver, driver_class
from drivers.messages import DriverError, ThrusterCommands

ACCEPTED = 0


def commands(values, t=0.0):
    pwm = tuple(int(1500 + 400 * v) if math.isfinite(v) else 1500 for v in values)
    return ThrusterCommands(normalised=tuple(values), pwm_us=pwm, time_s=t)


def answer_arm_requests(vehicle, *, result=ACCEPTED, armed=None, stop):
    """A thread that answers every ARM_REQUEST with an ARM_ACK carrying its token."""

    def run():
        while not stop.is_set():
            msg = vehicle.bus.recv(0.05)
            if msg is None or msg.arbitration_id != 0x120:
                continue
            _, req = vehicle.decode(msg)
            is_armed = bool(req["Request"]) if armed is None else armed
            vehicle.send("ARM_ACK", Armed=int(is_armed and result == ACCEPTED), Result=result, Token=req["Token"])

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_registered_and_satisfies_the_protocol(make_driver):
    assert driver_class("socketcan").__name__ == "SocketCanDriver"
    driver = make_driver()
    assert isinstance(driver, Driver)
    assert driver.n_thrusters == 8


def test_sensor_frames_become_si_measurements(make_driver, vehicle, feed, clock):
    driver = make_driver()
    feed(driver, ATTITUDE={"Heading": 270.0})
    m = driver.read(clock())
    assert m.depth_m == pytest.approx(1.5)
    assert m.heading_rad == pytest.approx(-math.pi / 2)  # 270 deg wrapped to (-pi, pi]
    assert m.yaw_rate_rad_s == pytest.approx(math.radians(10.0))
    assert m.roll_rad == pytest.approx(math.radians(1.0))
    assert m.pitch_rad == pytest.approx(math.radians(-2.0))
    assert m.dvl_velocity_m_s == pytest.approx((0.2, -0.1, 0.05))
    assert m.dvl_valid
    assert m.altitude_m == pytest.approx(2.5)
    assert m.depth_time_s == m.attitude_time_s == m.dvl_time_s == clock()
    assert driver.health(clock()).battery_v == pytest.approx(15.8)


def test_each_signal_keeps_its_own_arrival_time(make_driver, vehicle, feed, clock):
    driver = make_driver()
    feed(driver)
    clock.t += 0.3
    vehicle.send("DEPTH", Depth=2.0)
    assert driver.store.wait_until(lambda s: s.latest("DEPTH").values["Depth"] == 2.0, 2.0)
    m = driver.read(clock())
    assert m.depth_m == pytest.approx(2.0)
    assert m.ages_s(clock()) == pytest.approx((0.0, 0.3, 0.3))
    ages = driver.signal_ages_s(clock())
    assert ages["DEPTH.Depth"] == 0.0
    assert ages["VEHICLE_STATUS.BatteryCurrent"] == pytest.approx(0.3)
    assert ages["ATTITUDE.YawRate"] == pytest.approx(0.3)


def test_dvl_without_bottom_lock_or_with_poor_figure_of_merit_is_invalid(make_driver, vehicle, feed, clock):
    driver = make_driver(dvl_max_fom_m_s=0.01)
    feed(driver, DVL_VELOCITY={"Valid": 0})
    assert not driver.read(clock()).dvl_valid
    feed(driver, DVL_VELOCITY={"Valid": 1, "Fom": 0.05})
    assert not driver.read(clock()).dvl_valid
    feed(driver, DVL_VELOCITY={"Valid": 1, "Fom": 0.005}, DVL_ALTITUDE={"Valid": 0})
    m = driver.read(clock())
    assert m.dvl_valid and math.isnan(m.altitude_m)


def test_nothing_received_reads_as_never_measured(make_driver, clock):
    m = make_driver().read(clock())
    assert math.isnan(m.depth_m) and math.isnan(m.depth_time_s) and not m.dvl_valid
    assert m.ages_s(clock()) == (math.inf, math.inf, math.inf)


def test_neutral_until_armed_then_setpoints_with_advancing_counters(make_driver, vehicle, feed, clock):
    driver = make_driver()
    vehicle.received(0.0)  # what open() sent
    feed(driver)
    driver.write(commands([0.5, -0.25, 0, 0, 1.0, -1.0, 0.125, 0]))
    sent = dict(vehicle.received_decoded(0.5))
    assert all(sent["THR_CMD_1_4"][f"T{i}"] == 0.0 for i in range(1, 5))
    assert all(sent["THR_CMD_5_8"][f"T{i}"] == 0.0 for i in range(5, 9))
    stop = threading.Event()
    answer_arm_requests(vehicle, stop=stop)
    try:
        driver.arm()
    finally:
        stop.set()
    assert driver.armed
    vehicle.received(0.2)
    counters = []
    for _ in range(3):
        driver.write(commands([0.5, -0.25, 0, 0, 1.0, -1.0, 0.125, 0]))
        frames = vehicle.received_decoded(0.5)
        a = next(v for n, v in frames if n == "THR_CMD_1_4")
        b = next(v for n, v in frames if n == "THR_CMD_5_8")
        counters.append(a["Counter"])
        assert (a["T1"], a["T2"], b["T5"], b["T6"], b["T7"]) == pytest.approx((0.5, -0.25, 1.0, -1.0, 0.125))
    assert [(c - counters[0]) % 16 for c in counters] == [0, 1, 2]


def test_heartbeat_follows_the_station_clock(make_driver, vehicle, clock):
    driver = make_driver(heartbeat_period_s=0.2)
    vehicle.received(0.0)
    beats = 0
    for _ in range(50):  # 1 s of ticks at 50 Hz
        clock.t += 0.02
        driver.write(ThrusterCommands.neutral(8))
        beats += sum(1 for n, v in vehicle.received_decoded(0.2) if n == "STATION_HEARTBEAT")
    assert beats == 5


def test_arm_refused_by_the_vehicle_raises_with_its_reason(make_driver, vehicle, feed):
    driver = make_driver()
    feed(driver)
    stop = threading.Event()
    answer_arm_requests(vehicle, result=1, stop=stop)  # REJECTED_LEAK
    try:
        with pytest.raises(DriverError, match="REJECTED_LEAK"):
            driver.arm()
    finally:
        stop.set()
    assert not driver.armed


def test_arm_without_acknowledgement_times_out(make_driver, vehicle, feed):
    driver = make_driver(arm_timeout_s=0.3)
    feed(driver)
    with pytest.raises(DriverError, match="no ARM_ACK .* within 0.3 s"):
        driver.arm()
    assert not driver.armed
    requests = [v for n, v in vehicle.received_decoded(0.0) if n == "ARM_REQUEST"]
    assert len(requests) >= 2 and len({r["Token"] for r in requests}) == 1  # resent, same token


def test_arm_refused_locally_when_the_vehicle_is_silent(make_driver):
    with pytest.raises(DriverError, match="no valid frame from the vehicle"):
        make_driver(arm_timeout_s=0.2).arm()


def test_arm_waits_for_the_vehicle_status_first(make_driver, vehicle, clock):
    driver = make_driver(arm_timeout_s=0.2)
    vehicle.send("DEPTH", Depth=1.0)
    assert driver.store.wait_for_frames(1, 2.0)
    with pytest.raises(DriverError, match="no VEHICLE_STATUS from the vehicle within 1 s"):
        driver.arm()
    stop = threading.Event()
    answer_arm_requests(vehicle, stop=stop)
    try:
        sender = threading.Timer(0.05, lambda: vehicle.send("VEHICLE_STATUS", BatteryVoltage=16.0))
        sender.start()  # the status arrives while arm() waits for it
        driver.arm()
        sender.join()
    finally:
        stop.set()
    assert driver.armed


def test_disarm_is_immediate_and_its_ack_is_followed_up(make_driver, vehicle, feed, clock):
    driver = make_driver()
    feed(driver)
    stop = threading.Event()
    answer_arm_requests(vehicle, stop=stop)
    try:
        driver.arm()
        driver.drain_events()
        driver.disarm()  # returns at once: never blocks the tick
        assert not driver.armed
        assert driver.store.wait_until(lambda s: s.latest("ARM_ACK").values["Armed"] == 0, 2.0)
    finally:
        stop.set()
    vehicle.received(0.1)
    driver.write(commands([0.5] * 8))
    assert ("info", "vehicle disarmed (acknowledged)") in [(lv, t) for _, lv, t in driver.drain_events()]
    frames = [v for n, v in vehicle.received_decoded(0.5) if n.startswith("THR_CMD")]
    assert frames and all(v[f"T{i}"] == 0.0 for v in frames for i in range(1, 9) if f"T{i}" in v)


def test_unanswered_disarm_is_repeated_then_reported(make_driver, vehicle, feed, clock):
    driver = make_driver(arm_timeout_s=1.0)
    feed(driver)
    vehicle.received(0.0)
    driver.disarm()
    for _ in range(60):  # 1.2 s of ticks
        clock.t += 0.02
        driver.write(ThrusterCommands.neutral(8))
    requests = [v for n, v in vehicle.received_decoded(0.2) if n == "ARM_REQUEST"]
    assert len(requests) == 4 and {r["Request"] for r in requests} == {0}  # at 0, 0.25, 0.5, 0.75 s
    assert len({r["Token"] for r in requests}) == 1
    texts = [t for _, level, t in driver.drain_events() if level == "warning"]
    assert any("no ARM_ACK for the disarm request within 1 s; thrusters are held neutral" in t for t in texts)
    assert not driver.armed


def test_close_sends_neutral_and_a_disarm_request(make_driver, vehicle, feed):
    driver = make_driver()
    feed(driver)
    vehicle.received(0.0)
    driver.close()
    names = [n for n, _ in vehicle.received_decoded(0.5)]
    assert {"THR_CMD_1_4", "THR_CMD_5_8", "ARM_REQUEST"} <= set(names)
    health = driver.health(0.0)
    assert not health.ok and health.faults == ("closed",)
    with pytest.raises(DriverError, match="not open"):
        driver.read(0.0)


def test_wrong_number_of_commands_or_nan_is_an_error_and_neutral(make_driver, vehicle):
    driver = make_driver()
    with pytest.raises(DriverError, match="expected 8 thruster commands, got 3"):
        driver.write(commands([0.1, 0.2, 0.3]))
    driver.armed = True  # as after an acknowledged arm
    vehicle.received(0.0)
    with pytest.raises(DriverError, match="thruster 2 command is nan"):
        driver.write(commands([0.1, 0.2, math.nan, 0, 0, 0, 0, 0]))
    frames = [v for n, v in vehicle.received_decoded(0.5) if n == "THR_CMD_1_4"]
    assert frames and frames[-1]["T1"] == 0.0


# -- health ---------------------------------------------------------------------------------
def test_healthy_while_the_vehicle_talks(make_driver, feed, clock):
    driver = make_driver()
    feed(driver)
    health = driver.health(clock())
    assert health.ok, health.faults
    assert health.link_age_s == 0.0 and health.counters["rx_frames"] == 5


def test_silent_vehicle_is_link_lost_then_heartbeat_lost(make_driver, feed, clock):
    driver = make_driver(link_timeout_s=0.5, status_timeout_s=1.0)
    assert "link_lost" in driver.health(clock()).faults  # never heard
    feed(driver)
    clock.t += 0.6
    health = driver.health(clock())
    assert not health.ok and health.faults == ("link_lost",)
    assert health.link_age_s == pytest.approx(0.6)
    clock.t += 0.5
    assert driver.health(clock()).faults == ("link_lost", "heartbeat_lost")
    events = [text for _, _, text in driver.drain_events()]
    assert any("link_lost" in e for e in events)


def test_vehicle_reported_faults(make_driver, feed, clock):
    driver = make_driver(battery_min_v=14.0)
    feed(driver, VEHICLE_STATUS={"Leak": 1, "FaultOvertemp": 1, "BatteryVoltage": 13.5, "CommandTimeout": 1})
    faults = driver.health(clock()).faults
    assert set(faults) == {"leak", "overtemp", "battery_low"}  # command timeout only counts when armed


def test_command_timeout_and_vehicle_disarmed_count_while_armed(make_driver, vehicle, feed, clock):
    driver = make_driver()
    feed(driver, VEHICLE_STATUS={"Armed": 1})
    stop = threading.Event()
    answer_arm_requests(vehicle, stop=stop)
    try:
        driver.arm()
    finally:
        stop.set()
    assert driver.health(clock()).ok
    feed(driver, VEHICLE_STATUS={"Armed": 1, "CommandTimeout": 1})
    assert driver.health(clock()).faults == ("vehicle_command_timeout",)
    feed(driver, VEHICLE_STATUS={"Armed": 0})
    assert driver.health(clock()).faults == ("vehicle_disarmed",)


def test_bus_off_error_frame_is_a_fault_until_the_bus_restarts(make_driver, vehicle, feed, clock):
    driver = make_driver()
    feed(driver)
    vehicle.send_raw(can.Message(arbitration_id=0x040, is_error_frame=True, data=bytes(8)))
    assert driver.store.wait_until(lambda s: s.bus_off, 2.0)
    assert "bus_off" in driver.health(clock()).faults
    vehicle.send_raw(can.Message(arbitration_id=0x100, is_error_frame=True, data=bytes(8)))
    assert driver.store.wait_until(lambda s: not s.bus_off, 2.0)
    assert driver.health(clock()).ok
    assert driver.health(clock()).counters["rx_error_frames"] == 2


def test_a_burst_of_error_frames_is_a_fault(make_driver, vehicle, feed, clock):
    driver = make_driver(error_frames_limit=5, error_window_s=1.0)
    feed(driver)
    for _ in range(5):
        vehicle.send_raw(can.Message(arbitration_id=0x088, is_error_frame=True, data=bytes(8)))
    assert driver.store.wait_for_frames(10, 2.0)
    assert driver.health(clock()).faults == ("bus_errors",)
    clock.t += 0.2  # still fresh frames from the vehicle, but the burst is over
    feed(driver)
    clock.t += 1.0
    feed(driver)
    assert driver.health(clock()).ok


def test_failing_sends_are_counted_and_become_a_fault(make_driver, feed, clock, monkeypatch):
    driver = make_driver(tx_fail_limit=3)
    feed(driver)

    def refuse(msg, timeout=None):
        raise can.CanOperationError("No buffer space available [Error Code 105]")

    monkeypatch.setattr(driver._bus, "send", refuse)
    for _ in range(3):
        driver.write(ThrusterCommands.neutral(8))
    health = driver.health(clock())
    assert "tx_failed" in health.faults and health.counters["tx_errors"] >= 3


def test_exceptions_from_the_bus_are_a_fault_not_a_crash(make_driver, feed, clock):
    driver = make_driver()
    feed(driver)
    driver.store.on_error(can.CanOperationError("interface went down"))
    health = driver.health(clock())
    assert "rx_failed" in health.faults and "interface went down" in health.detail


# -- another vehicle, another DBC: only data changes ----------------------------------------
def test_a_vehicle_with_other_units_and_setpoints_needs_only_its_dbc(params, channel, clock, other_vehicle):
    import dataclasses

    import cantools

    from drivers.socketcan import SocketCanDriver

    dbc, table = other_vehicle
    two = dataclasses.replace(params, thrusters=params.thrusters[:2])
    db = cantools.database.load_file(str(dbc))
    bus = can.Bus(interface="virtual", channel=channel)

    def send(name, **values):
        m = db.get_message_by_name(name)
        bus.send(can.Message(arbitration_id=m.frame_id, is_extended_id=False, data=m.encode(values, strict=False)))

    driver = SocketCanDriver({"interface": "virtual", "channel": channel, **table}, vehicle=two, now=clock)
    try:
        driver.open()
        send("NAV", DepthCm=150, HeadingRad=3.5)
        send("STAT", On=0, Wet=0, Volts=12.5)
        assert driver.store.wait_for_frames(2, 2.0)
        m = driver.read(clock())
        assert m.depth_m == pytest.approx(1.5)
        assert m.heading_rad == pytest.approx(3.5 - 2 * math.pi, abs=1e-4)
        health = driver.health(clock())
        assert health.ok, health.faults
        assert health.battery_v == pytest.approx(12.5)
        driver.armed = True  # as after an acknowledged arm
        while bus.recv(0.0) is not None:
            pass
        driver.write(ThrusterCommands(normalised=(0.5, -0.25), pwm_us=(1700, 1400)))
        sent = bus.recv(1.0)
        values = db.get_message_by_frame_id(sent.arbitration_id).decode(bytes(sent.data))
        assert values["Left"] == 1700 and values["Right"] == pytest.approx(-25.0)
    finally:
        driver.close()
        bus.shutdown()


def test_dronecan_profile_sends_raw_command_transfers(make_driver, vehicle, feed):
    import dronecan

    driver = make_driver(output="dronecan", dronecan={"node_id": 42, "esc_index": [7, 6, 5, 4, 3, 2, 1, 0]})
    feed(driver)
    driver.armed = True  # as after an acknowledged arm
    vehicle.received(0.0)
    target = [0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7, -1.0]
    driver.write(commands(target))
    frames = [m for m in vehicle.received(0.5) if m.is_extended_id]
    assert len(frames) == 3  # 14 payload bytes + CRC over 7-byte frames
    manager = dronecan.transport.TransferManager()
    done = None
    for m in frames:
        assert m.arbitration_id & 0x7F == 42  # source node
        done = manager.receive_frame(dronecan.transport.Frame(m.arbitration_id, bytes(m.data))) or done
    transfer = dronecan.transport.Transfer()
    transfer.from_frames(done)
    cmd = list(transfer.payload.cmd)
    assert cmd == [round(v * 8191) for v in reversed(target)]


@pytest.mark.integration
def test_a_closed_socketcand_server_is_a_fault_and_stops_the_receive_thread(params, channel, clock):
    from drivers.socketcan import SocketCanDriver
    from sim.can_vehicle import SocketcandServer

    vehicle_bus = can.Bus(interface="virtual", channel=channel)
    server = SocketcandServer(lambda: can.Bus(interface="virtual", channel=channel))
    host, port = server.start()
    driver = SocketCanDriver({"interface": "socketcand", "channel": "rov0", "host": host, "port": port},
                             vehicle=params, now=clock)
    try:
        driver.open()
        for _ in range(40):  # the server streams once it has the client's first command
            vehicle_bus.send(can.Message(arbitration_id=0x200, is_extended_id=False, data=bytes(4)))
            if driver.store.wait_for_frames(1, 0.05):
                break
        assert driver.store.counters()["rx_total"] >= 1
        assert "socketcand_closed" not in driver.health(clock()).faults
        server.stop()  # closes the connection under the client
        clock.t += 1.0
        faults = driver.health(clock()).faults
        assert "link_lost" in faults and "socketcand_closed" in faults
        assert not any(t.is_alive() for t in driver._notifier._readers)  # no spinning receive thread
    finally:
        driver.close()
        vehicle_bus.shutdown()


def test_no_socketcand_server_fails_at_once_with_what_to_start(params, clock):
    import socket as socket_mod

    from drivers.socketcan import SocketCanDriver

    with socket_mod.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    driver = SocketCanDriver({"interface": "socketcand", "channel": "rov0", "port": port}, vehicle=params, now=clock)
    with pytest.raises(DriverError, match=f"no socketcand server at 127.0.0.1:{port}.*sim-vehicle can --serve"):
        driver.open()
