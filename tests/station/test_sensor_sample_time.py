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

import pytest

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
    assert m.ages_s(100.3)[1] == pytest.approx(0.3)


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


# Recorded on 52e3cde^ (the checks before sample times existed) with the flight below:
# which samples were rejected, and every event. Unstamped samples (NaN: the sim drivers) must
# still give exactly these.
RECORDED_REJECTED = (
    [("heading", k) for k in (51, *range(53, 60))] + [("depth", k) for k in range(80, 87)]
    + [("heading", k) for k in range(120, 140)] + [("depth", 150)]
)
RECORDED_EVENTS = [
    (2.0, "error", "depth frozen at 2.000 m"),
    (4.0, "warning", "depth sample rejected: 3.000 m, a step of 1 m in 0.05 s (at most 0.15 m at 2 m/s); "
                     "holding 2.000 m"),
    (4.0, "info", "depth is changing again"),
    (0.05 * 87, "info", "depth samples accepted again (within limits) after 7 rejected over 0.35 s"),
    (5.0, "warning", "depth: 6 more samples rejected in 1.0 s"),
    (0.05 * 127, "error", "depth frozen at 2.000 m"),
    (7.5, "warning", "depth sample rejected: 3.000 m, a step of 1 m in 0.05 s (at most 0.15 m at 2 m/s); "
                     "holding 2.000 m"),
    (7.5, "info", "depth is changing again"),
    (0.05 * 191, "error", "depth frozen at 2.000 m"),
    (0.05 * 51, "warning", "heading sample rejected: 45.000 deg, a step of 30 deg in 0.05 s (at most 9 deg at "
                           "120 deg/s); holding 75.000 deg"),
    (3.0, "info", "heading samples accepted again (within limits) after 7 rejected over 0.35 s"),
    (0.05 * 71, "warning", "heading: 7 more samples rejected in 1.0 s"),
    (6.0, "warning", "heading sample rejected: 220.000 deg, a step of 41.5 deg in 0.05 s (at most 9 deg at "
                     "120 deg/s); holding 178.500 deg"),
    (7.0, "info", "heading samples accepted again (within limits) after 20 rejected over 1.00 s"),
    (7.0, "warning", "heading: 19 more samples rejected in 1.0 s"),
]


def test_without_sample_times_the_checks_decide_as_before_sample_times():
    """Sim drivers send none (NaN): receive time only, the decisions and events recorded before
    the sample clock existed (a fast spin, a 40 deg compass offset for 1 s, depth spikes)."""
    checks = SensorChecks()
    rejected = []
    for k in range(200):
        t = 0.05 * k
        heading = heading_at(t, 300.0 if 50 < k < 60 else 30.0) + (math.radians(40.0) if 120 <= k < 140 else 0.0)
        depth = 2.0 + (1.0 if 80 <= k <= 86 or k == 150 else 0.0)
        if not checks.heading.check((heading,), t, True, sample_s=math.nan):
            rejected.append(("heading", k))
        if not checks.depth.check((depth,), t, True, sample_s=math.nan):
            rejected.append(("depth", k))
    assert sorted(rejected, key=lambda r: (r[1], r[0])) == sorted(RECORDED_REJECTED, key=lambda r: (r[1], r[0]))
    events = checks.drain_events()
    assert [(e[1], e[2]) for e in events] == [(e[1], e[2]) for e in RECORDED_EVENTS]
    assert [e[0] for e in events] == pytest.approx([e[0] for e in RECORDED_EVENTS])


def test_measurement_fields_default_to_none_seen():
    m = Measurement()
    assert math.isnan(m.depth_sample_s) and math.isnan(m.attitude_sample_s) and math.isnan(m.dvl_sample_s)
