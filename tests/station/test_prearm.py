"""The pre-arm check: one pure function listing every unmet condition, and the loop's arm
that waits for it (ticks go on, neutral) and then arms, or refuses naming each condition."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

from drivers.messages import Health, Measurement
from station.config.station import load_station
from station.estimator import Estimator
from station.logging.reader import read_run
from station.loop import Request
from station.runtime import build_station
from station.safety import SafetyState, prearm_problems


def fresh_state(t=10.0, **fields):
    m = Measurement(depth_m=1.0, depth_time_s=t, heading_rad=0.0, yaw_rate_rad_s=0.0,
                    attitude_time_s=t, dvl_velocity_m_s=(0, 0, 0), dvl_valid=True, dvl_time_s=t)
    return replace(Estimator().update(m, t), **fields)


# -- the pure function ----------------------------------------------------------------------
def test_everything_fresh_and_healthy_has_no_problem():
    assert prearm_problems(fresh_state(), Health(), SafetyState.DISARMED) == []


def test_every_unmet_condition_is_named_once():
    state = Estimator().update(Measurement(), 10.0)  # nothing ever received
    health = Health(ok=False, faults=("link_lost", "heartbeat_lost"),
                    arm_blockers=("no VEHICLE_STATUS from the vehicle yet",))
    problems = prearm_problems(state, health, SafetyState.DISARMED, require_dvl=True)
    assert problems == [
        "driver fault: link_lost",
        "driver fault: heartbeat_lost",
        "no VEHICLE_STATUS from the vehicle yet",
        "depth: never received",
        "attitude (heading): never received",
        "DVL: never received",
    ]


def test_stale_signals_say_how_old_they_are():
    m = Measurement(depth_m=1.0, depth_time_s=8.0, heading_rad=0.0, yaw_rate_rad_s=0.0, attitude_time_s=10.0)
    problems = prearm_problems(Estimator().update(m, 10.0), Health(), SafetyState.DISARMED)
    assert problems == ["depth: 2.00 s old"]


def test_informational_faults_block_arming_too():
    # a stream below its floor leaves Health.ok True (no failsafe in flight) but must stop an arm
    health = Health(ok=True, faults=("rate_low:ATTITUDE",))
    assert prearm_problems(fresh_state(), health, SafetyState.DISARMED) == ["driver fault: rate_low:ATTITUDE"]


def test_estop_failsafe_missing_health_and_non_finite_values():
    assert prearm_problems(fresh_state(), Health(), SafetyState.ESTOP) == [
        "emergency stop is latched (reset it first)"]
    assert prearm_problems(fresh_state(), Health(), SafetyState.FAILSAFE, failsafe_causes=("leak",)) == [
        "in failsafe (leak); clear it first"]
    assert prearm_problems(fresh_state(), None, SafetyState.DISARMED) == ["driver reported no health"]
    assert prearm_problems(fresh_state(north_m=math.nan), Health(), SafetyState.DISARMED) == [
        "non-finite estimate: north_m"]
    assert prearm_problems(fresh_state(), Health(), SafetyState.DISARMED, extra=("roll 50 deg",)) == ["roll 50 deg"]


# -- the loop's arm -------------------------------------------------------------------------
class BlockedDriver:
    """Wraps the sim driver; its health carries ``blockers`` and ``faults`` for the first
    ``ticks`` health calls (forever if None), as a vehicle that has not sent its status yet."""

    def __init__(self, inner, ticks, blockers=("no VEHICLE_STATUS from the vehicle yet",),
                 faults=("heartbeat_lost",)):
        self.inner, self.ticks, self.blockers, self.faults = inner, ticks, blockers, faults
        self.n_thrusters = inner.n_thrusters
        self.calls = 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def health(self, now_s):
        self.calls += 1
        if self.ticks is None or self.calls <= self.ticks:
            return Health(ok=False, faults=self.faults, arm_blockers=self.blockers)
        return self.inner.health(now_s)


def station(tmp_path: Path | None, **safety):
    resolved = load_station("sim", mission="depth_step")
    if safety:
        cfg = resolved.config
        resolved = replace(resolved, config=cfg.model_copy(update={"safety": cfg.safety.model_copy(update=safety)}))
    log = None if tmp_path is None else tmp_path / "run.mcap"
    return build_station(resolved, lockstep=True, log_path=log, driver_overrides={"start_depth_m": 0.5})


def test_an_arm_before_the_vehicle_status_waits_then_arms_and_never_fails_safe(tmp_path):
    st = station(tmp_path)
    st.loop.driver = BlockedDriver(st.loop.driver, ticks=60)  # status after 1.2 s at 50 Hz
    arm = st.loop.arm()
    mission = st.loop.start_mission(st.resolved.mission)
    results = []
    st.loop.run(3.0, on_tick=results.append)
    st.close()
    waiting = [r for r in results if r.safety_state == SafetyState.DISARMED]
    assert 59 <= len(waiting) <= 61 and all(r.commands.is_neutral for r in waiting)
    assert not any(r.safety_state == SafetyState.FAILSAFE for r in results)
    assert results[-1].safety_state == SafetyState.MISSION  # the mission waited behind the arm
    assert arm.outcome is not None and arm.outcome.status == "acked", arm.line()
    assert mission.outcome is not None and mission.outcome.ok, mission.line()
    events = [m["message"] for _, m in read_run(tmp_path / "run.mcap").messages["/events"]]
    # on the first tick no sensor sample has arrived either
    assert any(e.startswith("arm waiting for the pre-arm check (up to 5 s): driver fault: heartbeat_lost; "
                            "no VEHICLE_STATUS from the vehicle yet; depth: never received") for e in events), events


def test_an_arm_that_cannot_be_met_is_refused_after_the_wait_naming_each_condition(tmp_path):
    st = station(tmp_path, arm_wait_s=2.0)
    st.loop.driver = BlockedDriver(st.loop.driver, ticks=None,
                                   blockers=("DEPTH at 3.9 Hz, below its floor of 10.0 Hz",), faults=("leak",))
    arm = st.loop.arm()
    mission = st.loop.start_mission(st.resolved.mission)
    results = []
    answered_at = []
    st.loop.run(4.0, on_tick=lambda r: (results.append(r), arm.outcome and not answered_at and answered_at.append(r.t_s)))
    st.close()
    assert all(r.safety_state == SafetyState.DISARMED and r.commands.is_neutral for r in results)
    assert arm.line() == ("refused: arm: pre-arm check after 2.0 s: driver fault: leak; "
                          "DEPTH at 3.9 Hz, below its floor of 10.0 Hz")
    assert 2.0 <= answered_at[0] - results[0].t_s <= 2.0 + 0.021
    assert mission.outcome is not None and mission.outcome.status == "refused"  # dropped behind it
    events = [(m["level"], m["message"]) for _, m in read_run(tmp_path / "run.mcap").messages["/events"]]
    errors = [text for level, text in events if level >= 4]
    assert any(text.startswith("refused arm: pre-arm check after 2.0 s: driver fault: leak; DEPTH at 3.9 Hz")
               for text in errors), events


def test_an_estop_cancels_a_waiting_arm_and_is_applied_in_the_same_tick():
    st = station(None)
    st.loop.driver = BlockedDriver(st.loop.driver, ticks=None)
    arm = st.loop.arm()
    st.loop.tick()
    assert arm.outcome is None and st.loop.arm_waiting_on  # waiting, and says for what
    st.loop.request(Request("estop"))
    result = st.loop.tick()
    st.close()
    assert result.safety_state == SafetyState.ESTOP
    assert arm.outcome is not None and arm.outcome.status == "refused" and "cancelled" in arm.outcome.text
