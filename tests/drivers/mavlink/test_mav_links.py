"""MAVLink on every link: UDP, TCP (either end listening) and a serial port (a pseudo-terminal
pair), with the same frame accounting, signing and reconnect behaviour; and the stream framer
that cuts TCP and serial bytes into frames."""

from __future__ import annotations

import os
import select
import threading
import time
import tty
from collections.abc import Callable, Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.mavlink import MavlinkDriver
from drivers.mavlink.wire import StreamFramer, WireCodec, mavlink, parse_endpoint
from drivers.messages import ThrusterCommands
from tests.waiting import wait_until

pytestmark = pytest.mark.integration
KEY = bytes(range(32))


def clock() -> Callable[[], float]:
    t0 = time.monotonic()
    return lambda: time.monotonic() - t0


# -- the stream framer ---------------------------------------------------------------------

def _frames(n: int, signed: bool = False) -> list[bytes]:
    codec = WireCodec(1, 1, signing_key=KEY if signed else None)
    return [codec.encode(codec.mav.attitude_encode(i, 0.0, 0.0, 0.01 * i, 0.0, 0.0, 0.0)) for i in range(n)]


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(0, 10_000), max_size=30), signed=st.booleans(), junk=st.binary(max_size=20))
def test_a_stream_cut_anywhere_yields_the_frames_a_datagram_would(cuts: list[int], signed: bool, junk: bytes) -> None:
    frames = _frames(12, signed)
    junk = bytes(b for b in junk if b not in (0xFD, 0xFE))  # junk that cannot look like a frame start
    stream = junk + b"".join(frames[:6]) + junk + b"".join(frames[6:])
    rx = WireCodec(255, 190, signing_key=KEY if signed else None, accept_unsigned=not signed)
    whole = rx.decode(stream)
    positions = sorted({c % (len(stream) + 1) for c in cuts} | {0, len(stream)})
    framer = StreamFramer()
    rx2 = WireCodec(255, 190, signing_key=KEY if signed else None, accept_unsigned=not signed)
    got, errors = [], 0
    for a, b in zip(positions, positions[1:]):
        result = rx2.decode(framer.feed(stream[a:b]))
        got += [m.yaw for m in result.messages]
        errors += result.n_errors + sum(framer.take_errors().values())
        assert framer.pending < 280 + 13  # never more than one frame held back
    assert got == [m.yaw for m in whole.messages] and len(got) == 12
    assert errors == whole.n_errors == (2 if junk else 0)  # each junk run counted once, as bad_prefix
    assert framer.pending == 0


def test_the_framer_holds_an_incomplete_frame_and_reset_drops_it() -> None:
    frame = _frames(1)[0]
    framer = StreamFramer()
    assert framer.feed(frame[:5]) == b"" and framer.pending == 5
    assert framer.feed(frame[5:]) == frame and framer.pending == 0
    assert framer.feed(frame[:-1]) == b""
    assert framer.reset() == len(frame) - 1 and framer.pending == 0


def test_endpoints_of_every_link_parse() -> None:
    assert str(parse_endpoint("tcp:127.0.0.1:5760")) == "tcp:127.0.0.1:5760"
    tcpin = parse_endpoint("tcpin:0.0.0.0:0")
    assert (tcpin.mode, tcpin.port, tcpin.listens, tcpin.stream) == ("tcpin", 0, True, True)
    serial = parse_endpoint("serial:/dev/ttyACM0:57600")
    assert (serial.device, serial.baud, serial.listens, serial.stream) == ("/dev/ttyACM0", 57600, False, True)
    assert parse_endpoint("serial:/dev/ttyACM0").baud == 115200
    assert not parse_endpoint("udpout:127.0.0.1:14550").stream


# -- a pseudo-terminal pair ----------------------------------------------------------------

class PtyPair:
    """Two serial devices wired to each other (like ``socat pty pty``): two pseudo-terminals
    whose master sides a thread of this test bridges. Each end opens one of ``paths``."""

    def __init__(self) -> None:
        self._masters: list[int] = []
        self.paths: list[str] = []
        for _ in range(2):
            master, slave = os.openpty()
            tty.setraw(slave)
            self._masters.append(master)
            self.paths.append(os.ttyname(slave))
            self._slaves = [*getattr(self, "_slaves", []), slave]  # kept open: no hang-up while ends reopen
        self._stop = threading.Event()
        self.bytes = 0
        self._thread = threading.Thread(target=self._relay, daemon=True)
        self._thread.start()

    def _relay(self) -> None:
        a, b = self._masters
        while not self._stop.is_set():
            ready, _, _ = select.select([a, b], [], [], 0.05)
            for fd in ready:
                try:
                    data = os.read(fd, 4096)
                except OSError:
                    continue
                os.write(b if fd == a else a, data)
                self.bytes += len(data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        for fd in self._masters + self._slaves:
            os.close(fd)


@pytest.fixture
def pty_pair() -> Iterator[PtyPair]:
    pair = PtyPair()
    yield pair
    pair.close()


# -- the driver against the simulated vehicle on each link -----------------------------------

def _exercise(driver: MavlinkDriver, now: Callable[[], float]) -> dict[str, int]:
    """Telemetry flows, commands are acknowledged both ways, thrust goes out; the counters."""
    neutral = ThrusterCommands.neutral(driver.n_thrusters)
    assert wait_until(lambda: driver.health(now()).counters.get("rx_frames", 0) > 40, 10.0,
                      every=lambda: driver.write(neutral))
    health = driver.health(now())
    assert health.ok, health.faults
    m = driver.read(now())
    assert m.mode == "MANUAL" and not m.armed
    # fresh attitude: waited for (a vehicle process starved for a second at load 8 sends late)
    assert wait_until(lambda: now() - driver.read(now()).attitude_time_s < 0.5, 10.0, every=lambda: driver.write(neutral))
    driver.arm()
    assert driver.read(now()).armed and driver.thrust_allowed
    forward = ThrusterCommands(normalised=(0.2,) * driver.n_thrusters, pwm_us=(1580,) * driver.n_thrusters)
    for _ in range(10):
        driver.write(forward)
    driver.disarm()
    assert not driver.read(now()).armed
    assert [text for _, _, text in driver.drain_events()] == ["Arming motors", "Disarming motors"]
    return driver.health(now()).counters


def _no_bad_frames(counters: dict[str, int]) -> None:
    bad = {k: v for k, v in counters.items() if k.startswith("rx_bad") or k in ("rx_truncated", "rx_unsigned")}
    assert not any(bad.values()), bad
    assert counters["tx_frames"] > 10


@pytest.mark.parametrize("signed", [False, True])
def test_udp(vehicle_thread, heavy, signed: bool) -> None:
    vt = vehicle_thread(signing_key=KEY if signed else None)
    now = clock()
    with _driver(vt.address, heavy, now, signed) as driver:
        _no_bad_frames(_exercise(driver, now))


@pytest.mark.parametrize("signed", [False, True])
def test_tcp_to_a_listening_vehicle(vehicle_thread, heavy, signed: bool) -> None:
    vt = vehicle_thread(signing_key=KEY if signed else None, endpoint="tcpin:127.0.0.1:0")
    assert vt.address.startswith("tcp:")
    now = clock()
    with _driver(vt.address, heavy, now, signed) as driver:
        counters = _exercise(driver, now)
    _no_bad_frames(counters)
    assert counters["tcp_connects"] == 1


def test_tcpin_with_the_vehicle_connecting(vehicle_thread, heavy) -> None:
    now = clock()
    driver = MavlinkDriver({"connection": "tcpin:127.0.0.1:0"}, vehicle=heavy, now=now)
    _, port = driver.bind()
    vehicle_thread(endpoint=f"tcp:127.0.0.1:{port}")
    with driver:
        counters = _exercise(driver, now)
    _no_bad_frames(counters)
    assert counters["tcp_connects"] == 1


def test_a_tcp_link_comes_back_when_the_vehicle_does(vehicle_thread, heavy) -> None:
    first = vehicle_thread(endpoint="tcpin:127.0.0.1:0")
    now = clock()
    with MavlinkDriver({"connection": first.address, "link_timeout_s": 0.5}, vehicle=heavy, now=now) as driver:
        neutral = ThrusterCommands.neutral(driver.n_thrusters)
        assert wait_until(lambda: driver.health(now()).ok, 5.0, every=lambda: driver.write(neutral))
        first.stop()
        assert wait_until(lambda: "link_lost" in driver.health(now()).faults, 5.0, every=lambda: driver.write(neutral))
        vehicle_thread(endpoint=f"tcpin:127.0.0.1:{first.port}")
        assert wait_until(lambda: driver.health(now()).ok, 10.0, every=lambda: driver.write(neutral))
        counters = driver.health(now()).counters
    assert counters["tcp_disconnects"] >= 1 and counters["tcp_reconnects"] >= 1


def test_serial_over_a_pty_pair(vehicle_thread, heavy, pty_pair: PtyPair) -> None:
    vehicle_end, station_end = pty_pair.paths
    vehicle_thread(endpoint=f"serial:{vehicle_end}:115200")
    now = clock()
    with MavlinkDriver({"connection": f"serial:{station_end}:115200"}, vehicle=heavy, now=now) as driver:
        counters = _exercise(driver, now)
    _no_bad_frames(counters)
    assert pty_pair.bytes > 1000


def test_a_serial_device_that_is_not_there_is_a_clear_error(heavy) -> None:
    from drivers.messages import DriverError

    driver = MavlinkDriver({"connection": "serial:/dev/nonexistent-tty:57600"}, vehicle=heavy, now=clock())
    with pytest.raises(DriverError, match="serial:/dev/nonexistent-tty:57600: cannot open"):
        driver.open()


def test_corrupted_serial_bytes_are_counted_and_the_link_goes_on(heavy) -> None:
    """Bytes that are not MAVLink on a stream are counted like bad datagrams; frames after
    them are still read."""
    pair = PtyPair()
    try:
        vehicle_end, station_end = pair.paths
        now = clock()
        driver = MavlinkDriver({"connection": f"serial:{station_end}"}, vehicle=heavy, now=now)
        driver.bind()
        driver.link.start()
        try:
            import serial

            codec = WireCodec(1, 1)
            heartbeat = codec.mav.heartbeat_encode(mavlink.MAV_TYPE_SUBMARINE, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0)
            with serial.Serial(vehicle_end, 115200) as port:
                bad = bytearray(codec.encode(heartbeat))
                bad[-3] ^= 0xFF
                port.write(b"noise" + bytes(bad) + codec.encode(heartbeat)[:4])
                port.write(codec.encode(heartbeat)[4:] + codec.encode(heartbeat))  # the first one was cut
                assert wait_until(lambda: driver.link.counter_snapshot().get("rx_frames", 0) >= 2, 5.0)
            c = driver.link.counter_snapshot()
            assert (c["rx_bad_prefix"], c.get("rx_bad_crc", 0)) == (1, 1)
        finally:
            driver.link.close()
    finally:
        pair.close()


def _driver(address: str, heavy, now, signed: bool) -> MavlinkDriver:  # type: ignore[no-untyped-def]
    if not signed:
        return MavlinkDriver({"connection": address}, vehicle=heavy, now=now)
    import tempfile

    folder = tempfile.mkdtemp(prefix="mav-key-")
    path = os.path.join(folder, "key")
    with open(path, "w") as f:
        f.write(KEY.hex())
    return MavlinkDriver({"connection": address, "signing_key_file": path}, vehicle=heavy, now=now)


def test_sim_vehicle_process_listening_on_tcp(vehicle_process, heavy) -> None:
    """``sim-vehicle mavlink --listen tcpin:...`` in its own process, the driver on ``tcp:``."""
    vp = vehicle_process("--vehicle", "bluerov2_heavy", listen="tcpin:127.0.0.1:0")
    assert vp.mode == "tcpin" and vp.address == f"tcp:127.0.0.1:{vp.port}"
    now = clock()
    with MavlinkDriver({"connection": vp.address}, vehicle=heavy, now=now) as driver:
        counters = _exercise(driver, now)
    _no_bad_frames(counters)
    out = vp.stop()
    assert "tcp_connects 1" in out and "armed=False" in out
