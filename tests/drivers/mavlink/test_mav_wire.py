"""Datagram framing, error counting and signing of the shared MAVLink 2 codec."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.mavlink.wire import SequenceTracker, WireCodec, mavlink, parse_endpoint

KEY = bytes(range(32))


def attitude(codec: WireCodec) -> bytes:
    return codec.encode(codec.mav.attitude_encode(1000, 0.1, -0.2, 1.5, 0.0, 0.0, 0.3))


def heartbeat(codec: WireCodec) -> bytes:
    return codec.encode(codec.mav.heartbeat_encode(12, 3, 81, 19, 3, 3))


def test_round_trip_and_several_frames_per_datagram() -> None:
    tx, rx = WireCodec(1, 1), WireCodec(255, 190)
    data = attitude(tx) + heartbeat(tx)
    assert data[0] == 0xFD  # MAVLink 2
    result = rx.decode(data)
    assert [m.get_type() for m in result.messages] == ["ATTITUDE", "HEARTBEAT"]
    assert result.errors == {}
    assert result.messages[0].yaw == pytest.approx(1.5)
    assert [m.get_seq() for m in result.messages] == [0, 1]


def test_bad_frames_are_counted_by_reason_and_good_ones_kept() -> None:
    tx, rx = WireCodec(1, 1), WireCodec(255, 190)
    good = attitude(tx)
    corrupt = bytearray(attitude(tx))
    corrupt[12] ^= 0xFF  # payload byte: CRC fails
    unknown = bytearray(WireCodec(1, 1).encode(tx.mav.heartbeat_encode(12, 3, 81, 19, 3, 3)))
    unknown[7:10] = (0xEF, 0xBE, 0x00)  # message id 48879: not in the dialect
    result = rx.decode(b"\x00\x01junk" + bytes(corrupt) + bytes(unknown) + good + good[:7])
    assert [m.get_type() for m in result.messages] == ["ATTITUDE"]
    assert result.errors == {"bad_prefix": 1, "bad_crc": 1, "unknown_id": 1, "truncated": 1}
    assert rx.decode(bytes([0xFD, 9, 0x80]) + good).errors == {"bad_header": 1}
    assert rx.decode(b"").n_errors == 0


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=600))
def test_random_bytes_never_raise(data: bytes) -> None:
    result = WireCodec(255, 190).decode(data)
    assert all(isinstance(m, mavlink.MAVLink_message) for m in result.messages)


@settings(max_examples=150, deadline=None)
@given(st.integers(0, 39), st.integers(0, 255), st.integers(1, 40))
def test_mutated_frames_are_rejected_or_decode_cleanly(index: int, value: int, cut: int) -> None:
    frame = bytearray(attitude(WireCodec(1, 1)))
    original = frame[index]
    frame[index] = value
    result = WireCodec(255, 190).decode(bytes(frame[: len(frame) - cut + 1]))
    if value == original and cut == 1:
        assert [m.get_type() for m in result.messages] == ["ATTITUDE"]
    else:  # X.25 catches every single-byte error; a cut frame is truncated
        assert result.messages == []
        assert result.n_errors >= 1


def test_signing_accepts_signed_and_rejects_unsigned_and_forged() -> None:
    signer = WireCodec(1, 1, signing_key=KEY)
    checker = WireCodec(255, 190, signing_key=KEY)
    signed = attitude(signer)
    assert signed[2] & 0x01  # incompat flag: signed
    assert [m.get_type() for m in checker.decode(signed).messages] == ["ATTITUDE"]
    assert checker.decode(attitude(WireCodec(1, 1))).errors == {"unsigned": 1}
    wrong_key = WireCodec(1, 1, signing_key=bytes(32))
    assert checker.decode(attitude(wrong_key)).errors == {"bad_signature": 1}
    replay = checker.decode(signed)  # same timestamp again: pymavlink rejects the replay
    assert replay.errors == {"bad_signature": 1}
    lenient = WireCodec(255, 190, signing_key=KEY, accept_unsigned=True)
    assert len(lenient.decode(attitude(WireCodec(1, 1))).messages) == 1


def test_a_forged_future_timestamp_does_not_lock_out_the_real_sender() -> None:
    signer = WireCodec(1, 1, signing_key=KEY)
    checker = WireCodec(255, 190, signing_key=KEY)
    forged = bytearray(attitude(WireCodec(1, 1, signing_key=bytes(32), unix_time=lambda: 4e9)))
    forged[-13] = signer.mav.signing.link_id
    assert checker.decode(bytes(forged)).errors == {"bad_signature": 1}
    assert len(checker.decode(attitude(signer)).messages) == 1


def test_sequence_gaps_are_counted_per_sender() -> None:
    tx, rx = WireCodec(1, 1), WireCodec(255, 190)
    frames = [attitude(tx) for _ in range(10)]
    tracker = SequenceTracker()
    for i in (0, 1, 4, 5, 9):  # lost 2, 3, 6, 7, 8
        tracker.observe(rx.decode(frames[i]).messages[0])
    assert tracker.dropped == 5
    other = WireCodec(2, 1)
    tracker.observe(rx.decode(attitude(other)).messages[0])  # a new sender: no loss
    assert tracker.dropped == 5
    tracker.observe(rx.decode(frames[9]).messages[0])  # a duplicate is not a loss
    assert tracker.dropped == 5


def test_endpoints_parse_or_say_what_was_expected() -> None:
    spec = parse_endpoint("udpin:0.0.0.0:14550")
    assert (spec.mode, spec.host, spec.port) == ("udpin", "0.0.0.0", 14550)
    assert str(parse_endpoint("udpout:127.0.0.1:14551")) == "udpout:127.0.0.1:14551"
    for bad, message in [
        ("ftp:127.0.0.1:5760", "expected udpin:HOST:PORT"),
        ("tcp:127.0.0.1:0", "out of range"),
        ("tcpin::5760", "expected tcpin:HOST:PORT"),
        ("serial:/dev/ttyACM0:9", "out of range"),
        ("udpin:127.0.0.1:x", "is not a number"),
        ("udpout:127.0.0.1:0", "out of range"),
        ("udpin:127.0.0.1", "expected udpin"),
    ]:
        try:
            parse_endpoint(bad)
        except ValueError as exc:
            assert message in str(exc)
        else:
            raise AssertionError(f"{bad} was accepted")
