"""Stream scheduling: ArduSub default rates and SET_MESSAGE_INTERVAL semantics."""

from __future__ import annotations

from collections import Counter

import pytest

from drivers.mavlink.wire import mavlink
from sim.ardusub.streams import DEFAULT_RATES_HZ, StreamScheduler

ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
SYS_STATUS = mavlink.MAVLINK_MSG_ID_SYS_STATUS
VISION = mavlink.MAVLINK_MSG_ID_VISION_SPEED_ESTIMATE


def count(scheduler: StreamScheduler, seconds: float, dt: float = 0.01, start: float = 0.0) -> Counter[int]:
    counts: Counter[int] = Counter()
    for k in range(1, int(round(seconds / dt)) + 1):
        counts.update(scheduler.due(start + k * dt))
    return counts


def test_default_rates_are_ardusubs_defaults() -> None:
    assert DEFAULT_RATES_HZ[ATTITUDE] == 10.0
    assert DEFAULT_RATES_HZ[mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT] == 3.0
    assert DEFAULT_RATES_HZ[SYS_STATUS] == 2.0
    counts = count(StreamScheduler(), 10.0)
    assert counts[ATTITUDE] == 100
    assert counts[SYS_STATUS] == 20
    assert counts[mavlink.MAVLINK_MSG_ID_BATTERY_STATUS] == 30
    assert VISION not in counts


def test_set_message_interval_sets_restores_and_stops() -> None:
    s = StreamScheduler()
    assert s.set_interval(ATTITUDE, 50_000, 0.0)  # 20 Hz
    assert count(s, 5.0)[ATTITUDE] == 100
    assert s.set_interval(ATTITUDE, 0, 5.0)  # back to the default
    assert s.rate_hz(ATTITUDE) == pytest.approx(10.0)
    assert s.set_interval(ATTITUDE, -1, 5.0)
    assert count(s, 2.0, start=5.0)[ATTITUDE] == 0
    assert s.set_interval(VISION, 100_000, 7.0)  # streamable on request
    assert s.rate_hz(VISION) == pytest.approx(10.0)
    assert not s.set_interval(mavlink.MAVLINK_MSG_ID_PARAM_VALUE, 100_000, 7.0)


def test_rates_are_capped_at_the_loop_rate() -> None:
    s = StreamScheduler(max_rate_hz=100.0)
    s.set_interval(ATTITUDE, 1_000, 0.0)  # 1 kHz asked
    assert s.rate_hz(ATTITUDE) == pytest.approx(100.0)
    assert count(s, 1.0)[ATTITUDE] == 100
