"""Received wire data fuzzed (hypothesis), in-process and without sockets: MAVLink datagrams
and streams through the driver's receive path, CAN frames through the driver's frame store.
Never an exception out of the driver; every frame counted, each under one name; a frame with
a valid checksum but values no vehicle can report is counted out of range and not taken in."""

from __future__ import annotations

import math
import struct

import can
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.mavlink import telemetry as tm
from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.wire import StreamFramer, WireCodec
from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.codec import RxCodec, RxKind
from drivers.socketcan.store import FrameStore

FUZZ = settings(max_examples=150, deadline=None)
VEHICLE = WireCodec(1, 1)
ADDR = ("127.0.0.1", 14550)
floats32 = st.one_of(st.floats(width=32, allow_nan=True, allow_infinity=True), st.floats(-4.0, 4.0, width=32))


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def link() -> MavlinkLink:
    return MavlinkLink(MavlinkSettings(), now=lambda: 0.0)


def ok_angle(*values: float) -> bool:
    return all(math.isfinite(v) and abs(v) <= 2 * math.pi for v in values)


# (encoded frame, whether a vehicle could have sent these values)
attitudes = st.builds(
    lambda r, p, y, rs, ps, ys: (
        VEHICLE.encode(VEHICLE.mav.attitude_encode(0, r, p, y, rs, ps, ys)),
        ok_angle(f32(r), f32(p), f32(y)) and all(math.isfinite(f32(v)) and abs(f32(v)) <= 50.0 for v in (rs, ps, ys)),
    ),
    floats32, floats32, floats32, floats32, floats32, floats32,
)
pressures = st.builds(
    lambda press: (VEHICLE.encode(VEHICLE.mav.scaled_pressure2_encode(0, press, 0.0, 0)),
                   math.isfinite(f32(press)) and 0.0 < f32(press) <= 200_000.0),
    st.one_of(floats32, st.floats(900.0, 1500.0, width=32)),
)
speeds = st.builds(
    lambda x, y, z: (VEHICLE.encode(VEHICLE.mav.vision_speed_estimate_encode(0, x, y, z)),
                     all(math.isfinite(f32(v)) and abs(f32(v)) <= 20.0 for v in (x, y, z))),
    floats32, floats32, floats32,
)
heartbeats = st.builds(
    lambda mode, base: (VEHICLE.encode(VEHICLE.mav.heartbeat_encode(12, 3, base, mode, 4)), True),
    st.integers(0, 2**32 - 1), st.integers(0, 255),
)
frames = st.one_of(attitudes, pressures, speeds, heartbeats)


@FUZZ
@given(st.lists(frames, min_size=1, max_size=20))
def test_hostile_values_in_valid_mavlink_frames_are_counted_and_kept_out(sent):
    lk = link()
    for frame, _ in sent:
        lk.receive_datagram(frame, ADDR, 1.0)
    c = lk.counter_snapshot()
    bad = sum(1 for _, plausible in sent if not plausible)
    assert c["rx_datagrams"] == len(sent) and c["rx_frames"] == len(sent)
    assert c.get("rx_out_of_range", 0) == bad
    m = lk.store.measurement()
    assert math.isnan(m.heading_rad) or -math.pi <= m.heading_rad <= math.pi
    assert math.isnan(m.depth_m) or abs(m.depth_m) < 20_000.0
    assert all(math.isnan(v) or abs(v) <= 25.0 for v in m.dvl_velocity_m_s)


@FUZZ
@given(st.lists(frames, min_size=1, max_size=8), st.lists(st.binary(max_size=40), max_size=8),
       st.lists(st.integers(1, 64), min_size=1, max_size=10))
def test_a_mavlink_stream_cut_anywhere_with_junk_between_frames(sent, junk, cuts):
    """TCP or serial: bytes arrive in arbitrary pieces, with junk between frames; the framer
    and the decoder never raise, and a frame after the junk is still taken in."""
    stream = b""
    for i, (frame, _) in enumerate(sent):
        stream += (junk[i] if i < len(junk) else b"") + frame
    last = VEHICLE.encode(VEHICLE.mav.attitude_encode(0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0))
    stream += b"\x00" * 300 + last  # a long gap resynchronises even after a corrupt length byte
    framer = StreamFramer()
    lk = link()
    i = 0
    for n in cuts * (len(stream) // sum(cuts) + 1):
        chunk, i = stream[i:i + n], i + n
        if not chunk:
            break
        whole = framer.feed(chunk)
        if whole:
            lk.receive_datagram(whole, ADDR, 2.0)
    assert framer.pending == 0
    assert lk.store.measurement().heading_rad == f32(0.25) and lk.store.measurement().attitude_time_s == 2.0


DB = dbcmod.load_dbc(dbcmod.dbc_path("rov"))
TX = {"THR_CMD_1_4", "THR_CMD_5_8", "STATION_HEARTBEAT", "ARM_REQUEST"}
RX = [m for m in DB.messages if m.name not in TX]


def encoded(message, values: list[float]) -> can.Message:
    data = {s.name: v for s, v in zip(message.signals, values)}
    try:
        payload = message.encode(data, strict=False, scaling=True)
    except Exception:  # values cantools cannot pack (NaN into an integer signal): raw bits instead
        payload = bytes(message.length)
    return can.Message(arbitration_id=message.frame_id, is_extended_id=message.is_extended_frame, data=payload)


can_frames = st.one_of(
    st.builds(lambda i, e, d, err, rtr, fd: can.Message(arbitration_id=i if e else i & 0x7FF, is_extended_id=e, data=d,
                                                        is_error_frame=err, is_remote_frame=rtr and not err,
                                                        is_fd=fd and not (err or rtr)),
              st.integers(0, 0x1FFFFFFF), st.booleans(), st.binary(max_size=12), st.booleans(), st.booleans(),
              st.booleans()),
    st.builds(lambda m, d: can.Message(arbitration_id=m.frame_id, is_extended_id=False, data=d),
              st.sampled_from(RX), st.binary(max_size=8)),
    st.builds(encoded, st.sampled_from(RX), st.lists(st.floats(-1e6, 1e6), min_size=8, max_size=8)),
)


@FUZZ
@given(st.lists(can_frames, max_size=40))
def test_can_frames_into_the_drivers_store_each_counted_once(frames_in):
    store = FrameStore(RxCodec(DB, TX, "Counter"), lambda: 1.0)
    for msg in frames_in:
        store.on_message_received(msg)
    c = store.counters()
    assert c["rx_total"] == len(frames_in)
    assert sum(c[k.value] for k in RxKind) == len(frames_in)  # each frame under exactly one name
    for name, latest in store.snapshot().items():  # only values inside the DBC ranges were taken in
        message = DB.get_message_by_name(name)
        for signal in message.signals:
            lo, hi = dbcmod.physical_range(signal)
            assert lo <= latest.values[signal.name] <= hi


def test_the_plausibility_limits_are_the_documented_ones():
    assert tm.MAX_RATE_RAD_S == 50.0 and tm.MAX_SPEED_M_S == 20.0 and tm.MAX_PRESSURE_HPA == 200_000.0
