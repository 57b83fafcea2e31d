"""An unstamped sample between stamped ones (a CAN frame whose time stamp is 0 or missing,
untrusted bytes) re-anchors the sample clock: the next stamped sample is not mapped onto an
offset from before the gap, to a time earlier than the last accepted sample's, where the
check took it as 'an older sample' and accepted it unjudged (station/sensor_checks.py)."""

from __future__ import annotations

import math

from station.sensor_checks import SensorChecks


def test_a_compass_jump_after_unstamped_samples_is_still_judged():
    checks = SensorChecks()
    heading = checks.heading
    assert heading.check((0.0,), 5.0, True, sample_s=1.0)  # stamped: the offset anchored at 4 s
    for k in range(1, 50):  # a second of unstamped samples, judged on their receive time
        assert heading.check((0.0,), 5.0 + 0.02 * k, True, sample_s=math.nan)
    t = 6.0
    accepted = [heading.check((math.radians(90.0),), t + 0.02 * k, True, sample_s=1.02 + 0.02 * k)
                for k in range(20)]
    assert not any(accepted)  # a 90 deg step in 20 ms is a jump, stamped or not
    assert checks.causes() and checks.causes()[0].startswith("heading_jump: ")


def test_honest_motion_across_unstamped_samples_is_accepted():
    checks = SensorChecks()
    heading = checks.heading
    rate = math.radians(60.0)
    for k in range(150):  # stamped, unstamped, stamped again; the sender's clock 3 s behind
        t = 0.02 * k
        stamp = math.nan if 50 <= k < 100 else t - 3.0
        assert heading.check((math.remainder(rate * t, 2 * math.pi),), t, True, sample_s=stamp), k
    assert checks.causes() == ()
