"""A sender's stamps cannot make the mapped sample time lag its receipt without bound
(station/sensor_checks.py, SampleClock, ``MAX_SAMPLE_LAG_S``).

The attack: stamps that advance at half speed for 10 s (the least receive-minus-sample offset
stays the first one, so the mapped time falls 5 s behind receipt), then catch up with a 90 deg
compass step. Judged against the mapped times alone, the step came after 5 s of 'sample time'
and the 120 deg/s band let it in.
"""

from __future__ import annotations

import math

import pytest

from station.sensor_checks import MAX_SAMPLE_LAG_S, SampleClock, SensorChecks

PERIOD_S = 0.02


def test_half_speed_stamps_then_a_catch_up_with_a_90_deg_step_is_rejected():
    checks = SensorChecks()
    heading = checks.heading
    t = 0.0
    for k in range(500):  # 10 s received at 50 Hz, stamped at half speed
        t = PERIOD_S * k
        assert heading.check((0.0,), t, True, sample_s=0.5 * t)
    out = []
    for k in range(1, 51):  # caught up: stamps at the receive time, the heading 90 deg off
        t_k = t + PERIOD_S * k
        out.append(heading.check((math.radians(90.0),), t_k, True, sample_s=t_k))
    assert not any(out)
    assert checks.causes() and checks.causes()[0].startswith("heading_jump: ")


def test_the_mapped_time_lags_the_receipt_by_at_most_the_stated_maximum():
    c = SampleClock()
    for k in range(500):
        t = PERIOD_S * k
        tj = c.judged(0.5 * t, t)
        assert t - MAX_SAMPLE_LAG_S - 1e-9 <= tj <= t
    assert tj == t - MAX_SAMPLE_LAG_S
    # lagging by the maximum, a burst keeps the sender's own intervals
    first = c.judged(5.0, 10.0)
    assert first == pytest.approx(10.0 - MAX_SAMPLE_LAG_S)
    assert c.judged(5.02, 10.001) - first == pytest.approx(0.02)
    assert c.judged(5.04, 10.002) - first == pytest.approx(0.04)
