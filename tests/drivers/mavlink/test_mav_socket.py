"""The driver against the simulated vehicle in another process, across UDP on 127.0.0.1."""

from __future__ import annotations

import math
import time

import pytest

from drivers.mavlink import MavlinkDriver
from drivers.mavlink.signing import load_signing_key
from drivers.messages import DriverError, ThrusterCommands
from sim.ardusub.settings import ArduSubSettings
from tests.waiting import wait_until

pytestmark = pytest.mark.integration


def clock():
    t0 = time.monotonic()
    return lambda: time.monotonic() - t0


def settle(driver: MavlinkDriver, seconds: float) -> None:
    """Keep writing neutral (as the station does every tick) for ``seconds``."""
    end = time.monotonic() + seconds
    neutral = ThrusterCommands.neutral(driver.n_thrusters)
    while time.monotonic() < end:
        driver.write(neutral)
        time.sleep(0.02)


def test_connect_request_rates_arm_mode_disarm(vehicle_process, heavy) -> None:
    vp = vehicle_process("--vehicle", "bluerov2_heavy")
    now = clock()
    driver = MavlinkDriver({"connection": vp.address}, vehicle=heavy, now=now)
    with driver:
        # every requested rate reached over a 2.5 s window, to one message or 25 % (where the
        # window's edges fall; 2 Hz is 4 to 6 messages, 1 Hz would be 2 or 3). Waited for with
        # a deadline: a vehicle process starved of CPU at load 8 sends late for a while
        window = 2.5
        wanted = driver.settings.message_rates_hz

        def off_rate() -> list[tuple[str, float, float]]:
            rates = driver.message_rates_hz(window_s=window)
            return [(name, rates.get(name, 0.0), rate) for name, rate in wanted.items()
                    if abs(rates.get(name, 0.0) - rate) * window > max(1.0, 0.25 * rate * window)]

        settle(driver, window)
        neutral = ThrusterCommands.neutral(driver.n_thrusters)
        assert wait_until(lambda: not off_rate(), 20.0, every=lambda: driver.write(neutral)), off_rate()
        assert wait_until(lambda: driver.health(now()).link_age_s < 0.2, 10.0, every=lambda: driver.write(neutral))
        health = driver.health(now())
        assert health.ok and health.faults == ()
        assert 0.0 < health.latency_s < 0.05  # TIMESYNC round trip over loopback
        assert health.counters["rx_frames"] > 40 and health.counters["rx_dropped"] == 0
        m = driver.read(now())
        assert m.mode == "MANUAL" and not m.armed
        assert 0.0 <= m.depth_m < 1.0  # the set B Heavy is 1 N heavy: it sinks slowly from the surface
        # fresh attitude, waited for (a vehicle process starved at load 8 sends late)
        assert wait_until(lambda: now() - driver.read(now()).attitude_time_s < 0.2, 10.0,
                          every=lambda: driver.write(neutral))
        driver.arm()
        assert driver.read(now()).armed and driver.thrust_allowed
        driver.set_mode("ALT_HOLD")
        assert driver.read(now()).mode == "ALT_HOLD"
        driver.set_mode("MANUAL")
        driver.disarm()
        assert not driver.read(now()).armed and not driver.thrust_allowed
        texts = [text for _, _, text in driver.drain_events()]
        assert texts == ["Arming motors", "Disarming motors"]
    out = vp.stop()
    assert "armed=False" in out and "rx_control_refused" not in out


def test_commands_refused_or_unanswered_are_clear_errors(vehicle_thread, heavy) -> None:
    now = clock()
    driver = MavlinkDriver(
        {"connection": "udpin:127.0.0.1:0", "mode": None, "message_rates_hz": {"ATTITUDE": 20.0}},
        vehicle=heavy, now=now,
    )
    _, port = driver.bind()
    # the vehicle expects SYSID_MYGCS 254; it sends to us (BlueOS GCS Client Link style) all the same
    vt = vehicle_thread(ArduSubSettings(gcs_system_id=254), endpoint=f"udpout:127.0.0.1:{port}")
    with driver:
        driver.arm()  # COMMAND_LONG is not filtered by sender in ArduSub: it arms ...
        down = ThrusterCommands((0.0,) * 8, (1500,) * 8, wrench=(0.0, 0.0, 30.0, 0.0, 0.0, 0.0))
        # keep pushing down until the vehicle has reported its servos after 0.3 s of it (a
        # condition with a deadline: a busy machine may delay the report, never fail the test)
        start, sent = now(), 0
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and not (sent >= 30 and driver.status().servo_time_s > start + 0.3):
            driver.write(down)
            sent += 1
            time.sleep(0.02)
        status = driver.status()
        assert status.servo_time_s > start + 0.3, "no SERVO_OUTPUT_RAW while pushing"
        assert status.servo_us[4:8] == (1500,) * 4  # ... and the thrusters stay at 1500
        with pytest.raises(DriverError, match="mode GUIDED refused by the vehicle: COMMAND_ACK MAV_RESULT_FAILED"):
            driver.commands.set_mode("GUIDED")
    assert vt.vehicle.counters["rx_control_refused"] > 10
    silent = MavlinkDriver(
        {"connection": "udpout:127.0.0.1:9", "connect_timeout_s": 0.3}, vehicle=heavy, now=clock()
    )
    with pytest.raises(DriverError, match=r"no HEARTBEAT from system 1 .* within 0.3 s: .*MAV_GCS_SYSID \(SYSID_MYGCS .*\) is 255"):
        silent.open()
    with pytest.raises(DriverError, match="not open"):
        silent.arm()


def test_signing_on_both_ends(vehicle_thread, heavy, tmp_path) -> None:
    key_file = tmp_path / "rov.key"
    key_file.write_text("pool day passphrase\n")
    key = load_signing_key(key_file)
    vt = vehicle_thread(signing_key=key)
    now = clock()
    fast = {"connection": vt.address, "command_timeout_s": 0.3, "command_retries": 1, "connect_timeout_s": 0.6}
    signed = MavlinkDriver({**fast, "signing_key_file": str(key_file), "connect_timeout_s": 5.0}, vehicle=heavy, now=now)
    with signed:
        signed.arm()
        assert signed.read(now()).armed
        assert signed.health(now()).counters.get("rx_unsigned", 0) == 0
        signed.disarm()
    # without the key its frames are refused, so it cannot even take the telemetry for itself
    unsigned = MavlinkDriver(fast, vehicle=heavy, now=now)
    with pytest.raises(DriverError, match="no HEARTBEAT"):
        unsigned.open()
    assert vt.vehicle.counters["rx_unsigned"] > 0
    # a signing driver rejects an unsigned vehicle
    plain = vehicle_thread()
    strict = MavlinkDriver({**fast, "connection": plain.address, "signing_key_file": str(key_file)}, vehicle=heavy, now=now)
    with pytest.raises(DriverError, match="no HEARTBEAT"):
        strict.open()
    assert strict.link.counter_snapshot()["rx_unsigned"] > 0
    assert math.isnan(strict.read(now()).heading_rad)


def test_junk_on_the_socket_is_counted_and_ignored(vehicle_thread, heavy) -> None:
    import socket

    from drivers.mavlink.wire import WireCodec

    now = clock()
    driver = MavlinkDriver({"connection": "udpin:127.0.0.1:0"}, vehicle=heavy, now=now)
    _, port = driver.bind()
    vehicle_thread(endpoint=f"udpout:127.0.0.1:{port}")
    stranger = WireCodec(1, 1)  # claims the vehicle's id but corrupts its frames
    other = WireCodec(42, 1)
    with driver, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as stray:
        peer = driver.link.peer
        good = stranger.encode(stranger.mav.attitude_encode(0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0))
        bad_crc = bytearray(good)
        bad_crc[-2] ^= 0xFF
        junk = [b"", b"\x00" * 300, bytes(range(256)), good[:-4], bytes(bad_crc),
                other.encode(other.mav.heartbeat_encode(12, 3, 209, 19, 4, 3))]
        for data in junk * 5:
            stray.sendto(data, ("127.0.0.1", port))
        neutral = ThrusterCommands.neutral(driver.n_thrusters)

        def counted() -> bool:
            c = driver.health(now()).counters  # a counter appears with its first count
            return all(c.get(k, 0) >= n for k, n in (("rx_bad_prefix", 10), ("rx_truncated", 5), ("rx_bad_crc", 5),
                                                       ("rx_other_system", 5))) \
                and math.isfinite(driver.read(now()).heading_rad)  # and the vehicle's own attitude is in

        # every junk datagram counted and the vehicle heard (a condition with a deadline), writing neutral meanwhile
        assert wait_until(counted, 10.0, every=lambda: driver.write(neutral)), driver.health(now()).counters
        assert driver.link.peer == peer  # the vehicle's address, not the stray's
        health = driver.health(now())
        assert health.ok and not driver.read(now()).armed
        assert abs(driver.read(now()).heading_rad - 3.0) > 0.5  # the corrupt frame was not taken in
