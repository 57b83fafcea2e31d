"""The fault wrapper holds the heading's own receive time (Measurement.heading_time_s) with the
attitude's: a stale or clock-stalled heading from a driver that has one (CAN: the heading frame's
arrival) is held, not a repeated value on fresh heading times (which the sensor checks would
count towards heading_frozen instead of the attitude going stale)."""

from __future__ import annotations

import pytest

from drivers.fault_plan import FaultPlan, FaultSpec
from drivers.faults import FaultyDriver
from drivers.messages import Health, Measurement, ThrusterCommands


class Inner:
    n_thrusters = 2

    def open(self) -> None: ...

    def close(self) -> None: ...

    def arm(self) -> None: ...

    def disarm(self) -> None: ...

    def read(self, now_s: float) -> Measurement:
        # the yaw rate's frame arrived 0.05 s before the heading's: the attitude time is the older
        return Measurement(depth_m=1.0, depth_time_s=now_s, heading_rad=0.1 * now_s, yaw_rate_rad_s=0.1,
                           attitude_time_s=now_s - 0.05, heading_time_s=now_s, attitude_sample_s=500.0 + now_s)

    def write(self, commands: ThrusterCommands) -> None: ...

    def health(self, now_s: float) -> Health:
        return Health()


@pytest.mark.parametrize("kind, signal", [("stale", "heading"), ("clock_stall", None)])
def test_a_held_heading_holds_its_own_time_too(kind, signal):
    d = FaultyDriver(Inner(), FaultPlan(seed=1, fault=[FaultSpec(kind=kind, signal=signal, start_s=1.0,  # type: ignore[arg-type]
                                                                  duration_s=2.0)]))
    d.read(0.0)
    d.read(0.9)
    for t in (1.0, 1.5, 2.5):
        m = d.read(t)
        assert m.heading_time_s == pytest.approx(0.9) and m.attitude_time_s == pytest.approx(0.85)
        assert m.attitude_sample_s == pytest.approx(500.9)
    after = d.read(3.5)
    assert after.heading_time_s == 3.5 and after.attitude_time_s == pytest.approx(3.45)
