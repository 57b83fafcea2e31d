"""The sensor checks' rate limits on the sender's sample time, ages on the receive time
(station/sensor_checks.py, "Two clocks"; docs/safety.md, "Burst of queued telemetry").

The false ``heading_jump`` this fixes: under load the MAVLink receive thread takes a backlog of
ATTITUDE messages in one go while the station ticks, so the tick sees one sample of the
backlog stamped T and the newest stamped T + 20 ms although they were measured 0.4 s apart.
Judged by receive time that is a turn at ~2,000 deg/s; by ``time_boot_ms`` it is the turn at
110 deg/s the vehicle really made.
"""

from __future__ import annotations

import math

from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.wire import WireCodec
from drivers.messages import Measurement
from station.estimator import Estimator, EstimatorSettings
from station.sensor_checks import SampleClock, SensorChecks, SensorCheckSettings

RATE_DEG_S = 110.0  # under the default limit: honest motion
PERIOD_S = 0.02  # ATTITUDE at 50 Hz, the station at 50 Hz


def heading_at(t_s: float, rate_deg_s: float = RATE_DEG_S) -> float:
    return math.remainder(math.radians(rate_deg_s) * t_s, 2.0 * math.pi)


class Feed:
    """The real receive path (MavlinkLink.receive_datagram) and the estimator, ticked by hand."""

    def __init__(self, settings: SensorCheckSettings = SensorCheckSettings()) -> None:
        self.link = MavlinkLink(MavlinkSettings(), now=lambda: 0.0)
        self.codec = WireCodec(1, 1)
        self.est = Estimator(EstimatorSettings(checks=settings))
        self.est.driven = True
        self.est.wrench = (0.0, 0.0, 0.0, 0.0, 0.0, 20.0)  # yawing hard

    def deliver(self, sample_s: float, recv_s: float, heading: float | None = None) -> None:
        yaw = heading_at(sample_s) if heading is None else heading
        msg = self.codec.mav.attitude_encode(int(round(sample_s * 1000)), 0.0, 0.0, yaw, 0.0, 0.0,
                                             math.radians(RATE_DEG_S))
        assert self.link.receive_datagram(self.codec.encode(msg), ("127.0.0.1", 14550), recv_s) == 1

    def tick(self, now_s: float) -> tuple[str, ...]:
        return self.est.update(self.link.store.measurement(), now_s).sensor_causes


def fly_with_a_burst(feed: Feed, jump_deg: float = 0.0) -> list[tuple[str, ...]]:
    """1 s on time, then 0.4 s of backlog taken in around a tick, then 1 s on time again;
    ``jump_deg`` added to every sample from the middle of the backlog on (a real jump)."""
    causes = []
    t = 0.0
    for _ in range(50):  # on time: measured, received and ticked at once
        feed.deliver(t, t)
        causes.append(feed.tick(t))
        t += PERIOD_S
    backlog = [t + k * PERIOD_S for k in range(20)]  # measured over 0.4 s, nothing received meanwhile
    recv = backlog[-1]
    jump = math.radians(jump_deg)
    feed.deliver(backlog[0], recv, heading_at(backlog[0]))
    causes.append(feed.tick(recv))  # the tick sees the backlog's oldest, stamped now
    for k, s in enumerate(backlog[1:], start=1):
        feed.deliver(s, recv + 0.001, heading_at(s) + (jump if k >= 10 else 0.0))
    t = recv + PERIOD_S
    for _ in range(50):
        feed.deliver(t, t, heading_at(t) + jump)
        causes.append(feed.tick(t))
        t += PERIOD_S
    return causes


def test_a_burst_of_queued_attitude_with_honest_motion_does_not_trip():
    feed = Feed()
    causes = fly_with_a_burst(feed)
    assert all(c == () for c in causes), next(c for c in causes if c)
    assert not any("rejected" in text for _, _, text in feed.est.drain_events())


def test_the_same_burst_judged_by_receive_time_alone_trips_which_is_the_flake():
    """The check without the sample time (what the station did before): the same flight trips."""
    checks = SensorChecks()
    t = 0.0
    for _ in range(50):
        assert checks.heading.check((heading_at(t),), t, True)
        t += PERIOD_S
    backlog = [t + k * PERIOD_S for k in range(20)]
    recv = backlog[-1]
    checks.heading.check((heading_at(backlog[0]),), recv, True)
    t = recv + PERIOD_S
    for _ in range(20):
        checks.heading.check((heading_at(t),), t, True)
        t += PERIOD_S
    assert checks.causes() and checks.causes()[0].startswith("heading_jump: ")


def test_a_true_jump_inside_the_burst_still_trips():
    feed = Feed()
    causes = fly_with_a_burst(feed, jump_deg=90.0)
    tripped = [c for c in causes if c]
    assert tripped and tripped[0][0].startswith("heading_jump: ")
    assert len(tripped) >= 40  # and it stays a cause while the offset lasts


def test_ages_keep_the_receive_time():
    feed = Feed()
    feed.deliver(5.0, 100.0)
    m = feed.link.store.measurement()
    assert m.attitude_time_s == 100.0 and m.attitude_sample_s == 5.0
    assert m.ages_s(100.3)[1] == __import__("pytest").approx(0.3)


# -- SampleClock: untrusted sample times ----------------------------------------------------
def test_sample_clock_maps_by_the_least_latency_and_never_after_receipt():
    c = SampleClock()
    assert c.judged(10.0, 1000.0) == 1000.0  # first: anchored, offset 990
    assert c.judged(10.02, 1000.5) == 1000.02  # late by 0.48 s: its own sample time
    assert c.judged(10.04, 1000.03) == 1000.03  # less latency than ever: re-anchored on it
    assert c.judged(10.06, 1000.5) == 1000.05


def test_sample_clock_falls_back_to_receipt_when_missing_backward_or_repeated():
    c = SampleClock()
    c.judged(100.0, 1.0)
    assert c.judged(math.nan, 1.02) == 1.02  # missing
    c.judged(100.04, 1.04)
    assert c.judged(0.5, 1.06) == 1.06  # a reboot: time_boot_ms back near 0
    assert c.judged(0.52, 1.08) == 1.08  # and the new boot is followed from there
    assert c.judged(0.54, 1.30) == 1.10
    assert c.judged(0.54, 1.32) == 1.32  # repeated (a stuck clock)
    wrap = (2**32 - 1) / 1000.0  # time_boot_ms wraps after 49.7 days
    c.judged(wrap - 0.02, 2.0)
    assert c.judged(0.0, 2.02) == 2.02
    assert c.judged(math.inf, 2.04) == 2.04


def test_a_sender_cannot_widen_the_band_with_its_time_stamps():
    """A time stamp 1,000 s ahead does not let a 90 deg jump in: the sample is judged at its
    receive time, as without sample times."""
    checks = SensorChecks(SensorCheckSettings(persist_s=0.2))
    for k in range(20):
        assert checks.heading.check((0.0,), 0.02 * k, True, sample_s=50.0 + 0.02 * k)
    out = [checks.heading.check((math.radians(90.0),), 0.4 + 0.02 * k, True, sample_s=1050.0 + 0.02 * k)
           for k in range(15)]
    assert not any(out)
    assert checks.causes()[0].startswith("heading_jump: ")


def test_without_sample_times_the_checks_are_unchanged():
    """Sim drivers send none (NaN): receive time only, bit for bit as before."""
    a, b = SensorChecks(), SensorChecks()
    for k in range(200):
        value = (heading_at(0.05 * k, 300.0 if 50 < k < 60 else 30.0),)
        assert a.heading.check(value, 0.05 * k, True) == b.heading.check(value, 0.05 * k, True, sample_s=math.nan)
    assert a.causes() == b.causes() and a.drain_events() == b.drain_events()


def test_measurement_fields_default_to_none_seen():
    m = Measurement()
    assert math.isnan(m.depth_sample_s) and math.isnan(m.attitude_sample_s) and math.isnan(m.dvl_sample_s)
