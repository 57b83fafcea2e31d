"""The driver's receive path fed untrusted bytes: counted and ignored, never a crash."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.wire import WireCodec

VEHICLE = WireCodec(1, 1)
STRANGER = WireCodec(7, 1)


def link() -> MavlinkLink:
    return MavlinkLink(MavlinkSettings(), now=lambda: 0.0)


def attitude(codec: WireCodec, yaw: float) -> bytes:
    return codec.encode(codec.mav.attitude_encode(0, 0.0, 0.0, yaw, 0.0, 0.0, 0.1))


def test_each_kind_of_bad_frame_is_counted() -> None:
    lk = link()
    good = attitude(VEHICLE, 0.5)
    bad_crc = bytearray(attitude(VEHICLE, 0.7))
    bad_crc[-1] ^= 0x55
    assert lk.receive_datagram(bytes(bad_crc), ("127.0.0.1", 1), 1.0) == 0
    assert lk.receive_datagram(good[:-3], ("127.0.0.1", 1), 1.0) == 0
    assert lk.receive_datagram(b"\x00\x11\x22", ("127.0.0.1", 1), 1.0) == 0
    assert lk.receive_datagram(attitude(STRANGER, 2.0), ("127.0.0.1", 1), 1.0) == 0
    assert math.isnan(lk.store.measurement().heading_rad)
    assert lk.peer is None  # nothing valid from the vehicle: no address learned
    assert lk.receive_datagram(good, ("127.0.0.1", 5), 2.0) == 1
    assert lk.store.measurement().heading_rad == 0.5 and lk.store.measurement().attitude_time_s == 2.0
    assert lk.peer == ("127.0.0.1", 5)
    c = lk.counter_snapshot()
    assert (c["rx_bad_crc"], c["rx_truncated"], c["rx_bad_prefix"], c["rx_other_system"]) == (1, 1, 1, 1)
    assert c["rx_frames"] == 1 and c["rx_datagrams"] == 5


def test_sequence_gaps_count_as_dropped() -> None:
    lk = link()
    vehicle = WireCodec(1, 1)
    frames = [attitude(vehicle, 0.1 * i) for i in range(20)]
    for i, frame in enumerate(frames):
        if i % 4 != 3:  # 3, 7, 11, 15 lost in transit; 19 too, but nothing came after it
            lk.receive_datagram(frame, None, float(i))
    assert lk.counter_snapshot()["rx_dropped"] == 4


def test_udpout_reads_only_the_vehicle_address() -> None:
    lk = MavlinkLink(MavlinkSettings(connection="udpout:127.0.0.1:14551"), now=lambda: 0.0)
    lk.peer = ("127.0.0.1", 14551)
    assert lk.receive_datagram(attitude(VEHICLE, 1.0), ("127.0.0.1", 9999), 0.0) == 0
    assert lk.receive_datagram(attitude(VEHICLE, 1.0), ("127.0.0.1", 14551), 0.0) == 1
    assert lk.counter_snapshot()["rx_foreign_datagrams"] == 1


def test_a_stray_valid_frame_from_another_system_cannot_take_the_address() -> None:
    lk = link()
    lk.receive_datagram(attitude(VEHICLE, 1.0), ("127.0.0.1", 5), 0.0)
    lk.receive_datagram(attitude(STRANGER, 1.0), ("10.0.0.9", 6), 0.0)
    lk.receive_datagram(b"\xfd\x01\x00garbage", ("10.0.0.9", 6), 0.0)
    assert lk.peer == ("127.0.0.1", 5)


frames = st.one_of(
    st.binary(max_size=120),
    st.builds(lambda y: attitude(VEHICLE, y), st.floats(-3.0, 3.0)),
    st.builds(lambda y: attitude(STRANGER, y), st.floats(-3.0, 3.0)),
    st.builds(lambda y, cut: attitude(VEHICLE, y)[:cut], st.floats(-3.0, 3.0), st.integers(0, 30)),
    st.builds(lambda y, i, v: _flip(attitude(VEHICLE, y), i, v), st.floats(-3.0, 3.0), st.integers(1, 39),
              st.integers(1, 255)),
)


def _flip(frame: bytes, index: int, xor: int) -> bytes:
    out = bytearray(frame)
    out[index] ^= xor
    return bytes(out)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.lists(frames, min_size=1, max_size=3).map(b"".join), max_size=12), st.floats(-3.0, 3.0))
def test_random_datagrams_never_crash_and_never_hide_the_truth(datagrams: list[bytes], yaw: float) -> None:
    lk = link()
    for data in datagrams:
        lk.receive_datagram(data, ("127.0.0.1", 9), 1.0)
    # whatever came before, a valid frame from the vehicle is taken in
    assert lk.receive_datagram(attitude(VEHICLE, yaw), ("127.0.0.1", 9), 2.0) == 1
    m = lk.store.measurement()
    assert m.heading_rad == pytest.approx(yaw, abs=1e-6) and m.attitude_time_s == 2.0  # float32 on the wire
    c = lk.counter_snapshot()
    assert c["rx_datagrams"] == len(datagrams) + 1
