"""Bytes from the bus are untrusted: random frames never crash the driver, each is counted
once, and none of them changes a measurement unless it is a valid frame."""

from __future__ import annotations

import math

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.codec import RollingCounter, RxCodec, RxKind

DB = dbcmod.load_dbc(dbcmod.dbc_path("rov"))
TX = {"THR_CMD_1_4", "THR_CMD_5_8", "STATION_HEARTBEAT", "ARM_REQUEST"}
RX_IDS = [m.frame_id for m in DB.messages if m.name not in TX]

random_frames = st.lists(
    st.one_of(
        st.builds(  # anything at all
            lambda i, e, d, err, rtr: can.Message(arbitration_id=i if e else i & 0x7FF, is_extended_id=e, data=d,
                                                  is_error_frame=err, is_remote_frame=rtr and not err),
            st.integers(0, 0x1FFFFFFF), st.booleans(), st.binary(max_size=8), st.booleans(), st.booleans()),
        st.builds(  # the vehicle's own ids with random payloads and lengths
            lambda i, d: can.Message(arbitration_id=i, is_extended_id=False, data=d),
            st.sampled_from(RX_IDS), st.binary(max_size=8)),
    ),
    max_size=40,
)


@pytest.fixture
def fuzzed(make_driver):
    return make_driver()


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(frames=random_frames)
def test_random_frames_never_crash_and_each_is_counted_once(fuzzed, vehicle, clock, frames):
    driver = fuzzed
    before = driver.store.counters()
    for msg in frames:
        vehicle.send_raw(msg)
    assert driver.store.wait_for_frames(before["rx_total"] + len(frames), timeout_s=5.0)
    after = driver.store.counters()
    kinds = [k.value for k in RxKind]
    assert sum(after[k] - before[k] for k in kinds) == len(frames) == after["rx_total"] - before["rx_total"]
    m = driver.read(clock())
    for value in (m.depth_m, m.heading_rad, m.yaw_rate_rad_s, m.altitude_m, *m.dvl_velocity_m_s):
        assert math.isnan(value) or math.isfinite(value)
    if not math.isnan(m.heading_rad):
        assert -math.pi < m.heading_rad <= math.pi
    health = driver.health(clock())
    assert isinstance(health.ok, bool)


def _frame(name, **values):
    m = DB.get_message_by_name(name)
    data = {s.name: 0 for s in m.signals}
    data.update(values)
    return can.Message(arbitration_id=m.frame_id, is_extended_id=False, data=m.encode(data, strict=False))


def test_each_kind_of_bad_frame_has_its_counter():
    codec = RxCodec(DB, TX, "Counter")
    depth = _frame("DEPTH", Depth=1.0, Counter=1)
    cases = [
        (_frame("DEPTH", Depth=1.0, Counter=0), RxKind.OK),
        (depth, RxKind.OK),
        (depth, RxKind.STALE_COUNTER),  # the same counter again
        (can.Message(arbitration_id=0x200, is_extended_id=False, data=bytes(depth.data)[:3]), RxKind.BAD_LENGTH),
        (can.Message(arbitration_id=0x200, is_extended_id=True, data=bytes(depth.data)), RxKind.UNKNOWN_ID),
        (can.Message(arbitration_id=0x7AB, is_extended_id=False, data=b""), RxKind.UNKNOWN_ID),
        (_frame("THR_CMD_1_4"), RxKind.UNEXPECTED_ID),  # another node sending thruster setpoints
        (can.Message(arbitration_id=0x210, is_extended_id=False, data=b"\xff\xff" + bytes(6)), RxKind.OUT_OF_RANGE),
        (can.Message(arbitration_id=0x040, is_error_frame=True, data=bytes(8)), RxKind.ERROR_FRAME),
        (can.Message(arbitration_id=0x200, is_extended_id=False, is_remote_frame=True, dlc=4), RxKind.REMOTE_FRAME),
        (can.Message(arbitration_id=0x200, is_extended_id=False, is_fd=True, data=bytes(depth.data)), RxKind.BAD_LENGTH),
    ]
    assert [codec.classify(msg)[0] for msg, _ in cases] == [kind for _, kind in cases]


def test_out_of_range_frames_do_not_reach_the_measurement(make_driver, vehicle, feed, clock):
    driver = make_driver()
    feed(driver)
    before = driver.read(clock()).heading_rad
    vehicle.send_raw(can.Message(arbitration_id=0x210, is_extended_id=False, data=b"\xff\xff" + bytes(6)))
    assert driver.store.wait_until(lambda s: s.counters()["rx_out_of_range"] == 1, 2.0)
    assert driver.read(clock()).heading_rad == before


@pytest.mark.parametrize(
    ("sequence", "accepted"),
    [
        ([0, 1, 2, 3], [True, True, True, True]),
        ([5, 5, 6], [True, False, True]),  # repeat
        ([5, 4, 6], [True, False, True]),  # one back
        ([15, 0, 1], [True, True, True]),  # wraps
        ([0, 8], [True, True]),  # up to half the range lost
        ([0, 9], [True, False]),  # more than half: taken as going backwards
    ],
)
def test_rolling_counter(sequence, accepted):
    counter = RollingCounter(4)
    assert [counter.accept(v) for v in sequence] == accepted
