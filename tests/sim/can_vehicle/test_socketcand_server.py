"""The socketcand-protocol server against python-can's own socketcand client, on loopback
ephemeral ports; its parsers against arbitrary bytes."""

from __future__ import annotations

import socket
import time

import can
import pytest
from can.interfaces.socketcand.socketcand import (
    convert_ascii_message_to_can_message,
    convert_can_message_to_ascii_message,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.can_vehicle.socketcand import MAX_PENDING, SocketcandServer, format_frame, parse_send, split_commands

frames = st.builds(
    lambda ext, can_id, data: can.Message(
        arbitration_id=can_id if ext else can_id & 0x7FF, is_extended_id=ext, data=data, timestamp=1234.5678
    ),
    st.booleans(),
    st.integers(0, 0x1FFFFFFF),
    st.binary(min_size=0, max_size=8),
)


@settings(max_examples=200, deadline=None)
@given(frames)
def test_what_the_client_sends_parses_back_to_the_same_frame(msg):
    parsed = parse_send(convert_can_message_to_ascii_message(msg))
    assert parsed is not None
    assert (parsed.arbitration_id, parsed.is_extended_id, bytes(parsed.data)) == (
        msg.arbitration_id, msg.is_extended_id, bytes(msg.data))


@settings(max_examples=200, deadline=None)
@given(frames)
def test_what_the_server_sends_the_client_parses_to_the_same_frame(msg):
    parsed = convert_ascii_message_to_can_message(format_frame(msg))
    assert (parsed.arbitration_id, parsed.is_extended_id, bytes(parsed.data)) == (
        msg.arbitration_id, msg.is_extended_id, bytes(msg.data))
    assert parsed.timestamp == pytest.approx(1234.5678, abs=1e-6)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=st.sampled_from("<> send0123456789abcdefABCDEFxyz\n\x00é"), max_size=120))
def test_arbitrary_text_never_breaks_the_parsers(text):
    commands, rest = split_commands(text)
    assert all(c.startswith("<") and c.endswith(">") and c.count(">") == 1 for c in commands)
    assert len(rest) <= MAX_PENDING and (not rest or rest.startswith("<"))
    for c in commands:
        msg = parse_send(c)
        assert msg is None or (0 <= len(msg.data) <= 8 and msg.arbitration_id <= 0x1FFFFFFF)


@pytest.mark.parametrize(
    "command",
    ["< send 800 1 00 >", "< send 123 2 01 >", "< send 123 9 1 2 3 4 5 6 7 8 9 >", "< send 1g3 0 >",
     "< send 123 1 100 >", "< send >", "< sned 123 0 >", "< send 123 -1 >"],
)
def test_malformed_send_commands_are_refused(command):
    assert parse_send(command) is None


@pytest.fixture
def served(channel):
    """A socketcand server for a virtual channel, and the 'vehicle' end of that channel."""
    vehicle_bus = can.Bus(interface="virtual", channel=channel)
    server = SocketcandServer(lambda: can.Bus(interface="virtual", channel=channel), channel="rov0",
                              stream_grace_s=0.05)
    host, port = server.start()
    yield server, vehicle_bus, host, port
    server.stop()
    vehicle_bus.shutdown()


def client(host, port, channel="rov0"):
    return can.Bus(interface="socketcand", channel=channel, host=host, port=port)


def recv_until(bus, predicate, timeout_s=2.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = bus.recv(0.1)
        if msg is not None and predicate(msg):
            return msg
    return None


def counts_reach(server, minimum: dict[str, int], timeout_s: float = 5.0) -> dict[str, int]:
    """The server's counters once each has reached its minimum (or at the deadline): the server
    thread bumps a counter after ``sendall``/``bus.send`` returns, which can be after the peer
    already holds the frame."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and any(server.counts[k] < n for k, n in minimum.items()):
        time.sleep(0.01)
    return dict(server.counts)


@pytest.mark.integration
def test_frames_cross_both_ways_through_python_cans_client(served):
    server, vehicle_bus, host, port = served
    assert host == "127.0.0.1" and port > 0
    bus = client(host, port)
    try:
        bus.send(can.Message(arbitration_id=0x100, is_extended_id=False, data=bytes([1, 2, 3])))
        got = recv_until(vehicle_bus, lambda m: m.arbitration_id == 0x100)
        assert got is not None and bytes(got.data) == b"\x01\x02\x03" and not got.is_extended_id
        vehicle_bus.send(can.Message(arbitration_id=0x18FF0012, is_extended_id=True, data=b"\xaa\x55"))
        got = recv_until(bus, lambda m: m.arbitration_id == 0x18FF0012)
        assert got is not None and got.is_extended_id and bytes(got.data) == b"\xaa\x55"
        vehicle_bus.send(can.Message(arbitration_id=0x040, is_error_frame=True, data=bytes(8)))
        err = recv_until(bus, lambda m: m.is_error_frame)
        assert err is not None and err.arbitration_id == 0x040
        counts = counts_reach(server, {"frames_in": 1, "frames_out": 2})
    finally:
        bus.shutdown()
    assert counts["frames_in"] == 1 and counts["frames_out"] >= 2


@pytest.mark.integration
def test_two_clients_share_the_bus(served):
    _, _, host, port = served
    a, b = client(host, port), client(host, port)
    try:
        b.send(can.Message(arbitration_id=0x7FF, is_extended_id=False, data=b""))  # b starts streaming
        got = None
        deadline = time.monotonic() + 2.0
        while got is None and time.monotonic() < deadline:  # until b's stream is running
            a.send(can.Message(arbitration_id=0x321, is_extended_id=False, data=b"\x01"))
            got = recv_until(b, lambda m: m.arbitration_id == 0x321, timeout_s=0.1)
        assert got is not None and bytes(got.data) == b"\x01"
    finally:
        a.shutdown()
        b.shutdown()


@pytest.mark.integration
def test_a_listening_client_gets_frames_after_the_grace(served):
    _, vehicle_bus, host, port = served
    bus = client(host, port)
    try:
        deadline = time.monotonic() + 2.0
        got = None
        while got is None and time.monotonic() < deadline:
            vehicle_bus.send(can.Message(arbitration_id=0x200, is_extended_id=False, data=b"\x07"))
            got = bus.recv(0.05)
        assert got is not None and got.arbitration_id == 0x200
    finally:
        bus.shutdown()


@pytest.mark.integration
def test_unknown_channel_is_refused_in_the_handshake(served):
    _, _, host, port = served
    with pytest.raises(can.CanError, match="could not open bus 'can9'"):
        client(host, port, channel="can9")


@pytest.mark.integration
def test_garbage_from_a_client_is_counted_and_ignored(served):
    server, vehicle_bus, host, port = served
    with socket.create_connection((host, port), timeout=2.0) as sock:
        assert sock.recv(64) == b"< hi >"
        sock.sendall(b"< open rov0 >")
        assert sock.recv(64) == b"< ok >"
        sock.sendall(b"< rawmode >")
        assert sock.recv(64) == b"< ok >"
        sock.sendall(b"\xff\xfe garbage < send 12G 1 00 > < bogus > < send 123 2 01 > < echo >")
        assert sock.recv(64) == b"< echo >"
        sock.sendall(b"< send 123 1 5a >")
        got = recv_until(vehicle_bus, lambda m: m.arbitration_id == 0x123)
        assert got is not None and bytes(got.data) == b"\x5a"
    assert counts_reach(server, {"bad_commands": 3})["bad_commands"] == 3
