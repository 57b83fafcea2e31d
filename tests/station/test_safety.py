import pytest

from drivers.messages import Health, Measurement
from station.estimator import Estimator
from station.safety import FailsafeAction, SafetyError, SafetySettings, SafetyState, Supervisor


def fresh_state(t=0.0):
    m = Measurement(depth_m=1.0, depth_time_s=t, heading_rad=0.0, yaw_rate_rad_s=0.0,
                    attitude_time_s=t, dvl_velocity_m_s=(0, 0, 0), dvl_valid=True, dvl_time_s=t)
    return Estimator().update(m, t)


def test_neutral_unless_armed_and_transitions_are_recorded():
    sup = Supervisor()
    assert not sup.thrust_allowed
    sup.arm(1.0)
    assert sup.thrust_allowed and sup.state == SafetyState.ARMED
    sup.start_mission(2.0)
    sup.disarm(3.0)
    assert not sup.thrust_allowed
    trs = sup.drain_transitions()
    assert [(t.previous, t.state) for t in trs] == [
        (SafetyState.DISARMED, SafetyState.ARMED),
        (SafetyState.ARMED, SafetyState.MISSION),
        (SafetyState.MISSION, SafetyState.DISARMED),
    ]
    assert trs[0].time_s == 1.0 and trs[0].cause == "operator"


def test_estop_is_latched():
    sup = Supervisor()
    sup.arm(0.0)
    sup.estop(1.0)
    assert not sup.thrust_allowed
    with pytest.raises(SafetyError):
        sup.arm(2.0)
    sup.disarm(2.5)
    assert sup.state == SafetyState.ESTOP
    sup.reset_estop(3.0)
    assert sup.state == SafetyState.DISARMED
    sup.arm(4.0)
    assert sup.armed


def test_stale_depth_trips_failsafe_and_hold_depth_falls_back_to_neutral():
    sup = Supervisor(SafetySettings(failsafe_action=FailsafeAction.HOLD_DEPTH))
    sup.arm(0.0)
    est = Estimator()
    m = Measurement(depth_m=1.0, depth_time_s=0.0, heading_rad=0.0, yaw_rate_rad_s=0.0, attitude_time_s=10.0)
    state = est.update(m, 10.0)  # depth 10 s old, attitude fresh
    causes = sup.check(10.0, state, Health(), overrun=False)
    assert sup.state == SafetyState.FAILSAFE
    assert causes and causes[0].startswith("depth_stale")
    # holding depth needs depth: the action that can be carried out is neutral
    assert sup.effective_action == FailsafeAction.NEUTRAL
    assert not sup.thrust_allowed


def test_link_loss_with_hold_depth_is_neutral_and_driver_fault_holds_depth():
    sup = Supervisor(SafetySettings(failsafe_action=FailsafeAction.HOLD_DEPTH))
    sup.arm(0.0)
    sup.check(0.1, fresh_state(0.1), Health(ok=False, faults=("leak",)), overrun=False)
    assert sup.state == SafetyState.FAILSAFE
    assert sup.effective_action == FailsafeAction.HOLD_DEPTH and sup.thrust_allowed
    sup.check(0.2, fresh_state(0.2), Health(ok=False, faults=("link_lost",)), overrun=False)
    assert sup.effective_action == FailsafeAction.NEUTRAL and not sup.thrust_allowed


def test_persistent_overrun_trips_but_a_single_one_does_not():
    sup = Supervisor(SafetySettings(max_consecutive_overruns=3))
    sup.arm(0.0)
    state = fresh_state(0.0)
    sup.check(0.0, state, Health(), overrun=True)
    sup.check(0.0, state, Health(), overrun=False)
    sup.check(0.0, state, Health(), overrun=True)
    sup.check(0.0, state, Health(), overrun=True)
    assert sup.state == SafetyState.ARMED
    sup.check(0.0, state, Health(), overrun=True)
    assert sup.state == SafetyState.FAILSAFE
    assert sup.failsafe_causes[0].startswith("overrun")


def test_repeated_cause_is_recorded_once_and_clear_returns_to_hold():
    sup = Supervisor(SafetySettings(failsafe_action=FailsafeAction.SURFACE))
    sup.arm(0.0)
    for t in (1.0, 1.1, 1.2):
        sup.check(t, fresh_state(t), Health(ok=False, faults=("leak",)), overrun=False)
    assert len(sup.failsafe_causes) == 1
    assert len([t for t in sup.drain_transitions() if t.state == SafetyState.FAILSAFE]) == 1
    sup.clear_failsafe(2.0)
    assert sup.state == SafetyState.HOLD
