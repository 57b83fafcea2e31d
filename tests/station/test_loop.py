"""The station loop on the simulator in lockstep: log contents, tracking, failsafes."""

import math
from pathlib import Path

import numpy as np
import pytest

from drivers.messages import DriverError, Measurement
from station.config.station import load_station
from station.logging.reader import read_run
from station.logging.schemas import TOPICS
from station.loop import Request
from station.runtime import build_station
from station.safety import SafetyState


def build(tmp_path: Path | None, mission="paper_yaw", controller="fsmc", **station):
    resolved = load_station("sim", mission=mission, controller=controller, **station)
    start = resolved.mission.start
    overrides = {"start_depth_m": start.depth_m, "start_heading_deg": start.heading_deg,
                 "start_north_m": start.north_m, "start_east_m": start.east_m}
    log = None if tmp_path is None else tmp_path / "run.mcap"
    return build_station(resolved, lockstep=True, log_path=log, driver_overrides=overrides)


@pytest.fixture(scope="module")
def pool_box_run(tmp_path_factory):
    """60 s of the pool_box mission, logged."""
    tmp = tmp_path_factory.mktemp("loop")
    st = build(tmp, mission="pool_box")
    results = []
    st.loop.arm()
    st.loop.start_mission(st.resolved.mission)
    truth = []
    st.loop.run(60.0, on_tick=lambda r: (results.append(r), truth.append(st.loop.driver.sim.eta.copy())))
    st.close()
    st.truth = np.array(truth)
    return st, results, read_run(tmp / "run.mcap")


def test_every_topic_has_its_schema_and_one_loop_message_per_tick(pool_box_run):
    st, results, run = pool_box_run
    for topic in TOPICS:
        assert topic in run.channels, topic
        assert run.channels[topic].schema_encoding == "jsonschema"
        assert run.messages[topic], topic
    loop = run.messages["/loop"]
    assert len(loop) == st.loop.stats.ticks == 3000
    assert [m["tick"] for _, m in loop] == list(range(3000))
    for topic, msgs in run.messages.items():
        times = [t for t, _ in msgs]
        assert all(b >= a for a, b in zip(times, times[1:])), topic
    assert run.metadata["run"]["clock"] == "lockstep"
    assert "station" in run.metadata["config"] and run.metadata["versions"]["numpy"]
    assert {a.name for a in run.attachments} >= {"sim.toml", "bluerov2_heavy.toml", "fsmc.toml", "pool_box.toml"}


def test_mission_setpoints_are_tracked(pool_box_run):
    _, results, run = pool_box_run
    # pool_box: 1.5 m dive from t=2 s, 3 m north from t=20 s, turn east at 50 s; by 60 s all are held
    last = results[-1]
    assert last.safety_state == SafetyState.MISSION
    assert last.state.depth_m == pytest.approx(1.5, abs=0.05)
    assert last.state.north_m == pytest.approx(3.0, abs=0.15)
    assert abs(last.state.east_m) < 0.15
    assert math.degrees(last.state.heading_rad) == pytest.approx(90.0, abs=3.0)  # turned east at 50 s
    # the log says the same thing the loop saw
    t, depth = run.series("/vehicle/state", "depth_m")
    assert depth[-1] == pytest.approx(last.state.depth_m, abs=1e-9)
    _, ref_depth = run.series("/control/reference", "depth.x_d")
    assert ref_depth[-1] == pytest.approx(1.5)


def test_vehicle_stays_level_and_the_estimate_stays_near_the_truth(pool_box_run):
    st, results, _ = pool_box_run
    roll, pitch = st.truth[:, 3], st.truth[:, 4]
    assert np.max(np.abs(roll)) < math.radians(10) and np.max(np.abs(pitch)) < math.radians(10)
    est = np.array([r.state.position[:2] for r in results])
    assert np.max(np.abs(est - st.truth[:, :2])) < 0.3  # DVL dead reckoning drift over 60 s


def test_a_fast_north_run_does_not_pitch_the_vehicle_over():
    # Munk moment and thrust below the centre pitch a moving Heavy far more than its small
    # restoring moment holds; the leveller keeps roll and pitch small (paper assumption 4).
    st = build(None, mission="paper_northbound")
    st.loop.arm()
    st.loop.start_mission(st.resolved.mission)
    truth = []
    st.loop.run(30.0, on_tick=lambda r: truth.append(st.loop.driver.sim.eta.copy()))
    eta = np.array(truth)
    assert np.max(np.abs(np.degrees(eta[:, 3:5]))) < 10.0
    assert eta[-1, 0] == pytest.approx(5.0, abs=0.4) and eta[-1, 2] == pytest.approx(1.0, abs=0.1)
    st.close()


def test_neutral_unless_armed(tmp_path):
    st = build(None)
    results = []
    st.loop.run(2.0, on_tick=results.append)  # never armed
    assert all(r.commands.is_neutral for r in results)
    assert all(r.output is None for r in results)
    st.close()


def test_arming_resets_the_controller_integral_and_a_mission_change_keeps_it():
    st = build(None, mission="depth_step", controller="pid")
    loop = st.loop
    loop.arm()
    loop.run(3.0)
    assert loop.controller.integral is not None and np.any(loop.controller.integral != 0.0)
    loop.start_mission(st.resolved.mission)
    loop.run(0.04)
    assert loop.controller.integral is not None  # a mission change keeps what was learnt
    loop.request(Request("disarm"))
    loop.run(0.1)
    learnt = loop.controller.integral.copy()
    loop.arm()
    loop.run(0.02)  # the arming tick: integral restarted from zero, one step of e1 dt
    after = loop.controller.integral
    # one step from zero: e1 dt, e1 below a metre on the arming tick; before: seconds of error
    assert np.abs(after).max() <= 1.0 * loop.period_s < np.abs(learnt).max()
    st.close()


def test_events_log_safety_transitions_with_cause(pool_box_run):
    _, _, run = pool_box_run
    texts = [m["message"] for _, m in run.messages["/events"]]
    assert any("DISARMED -> ARMED" in t for t in texts)
    assert any("ARMED -> MISSION" in t for t in texts)
    assert any("-> DISARMED (shutdown)" in t for t in texts)


class FlakyDriver:
    """Wraps the sim driver; from ``t_fail`` on, misbehaves as told."""

    def __init__(self, inner, t_fail, mode):
        self.inner, self.t_fail, self.mode = inner, t_fail, mode
        self.n_thrusters = inner.n_thrusters
        self.written = []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def read(self, now_s):
        m = self.inner.read(now_s)
        if now_s < self.t_fail:
            self.frozen = m
            return m
        if self.mode == "silent_depth":
            return Measurement(**{**{k: getattr(m, k) for k in m.__slots__},
                                  "depth_m": self.frozen.depth_m, "depth_time_s": self.frozen.depth_time_s})
        if self.mode == "nan":
            return Measurement(**{**{k: getattr(m, k) for k in m.__slots__}, "yaw_rate_rad_s": math.nan})
        raise DriverError("link went away")

    def write(self, commands):
        self.written.append(commands)
        self.inner.write(commands)


@pytest.mark.parametrize("mode,cause", [("silent_depth", "depth_stale"), ("nan", "nan"),
                                        ("raise", "driver_error")])
def test_failsafe_triggers_go_neutral_within_the_limit(mode, cause):
    st = build(None, mission="paper_yaw", safety={"failsafe_action": "hold_depth", "depth_stale_s": 0.5})
    flaky = FlakyDriver(st.loop.driver, t_fail=5.0, mode=mode)
    st.loop.driver = flaky
    st.loop.arm()
    results = []
    st.loop.run(8.0, on_tick=results.append)
    failsafe_at = next(r.t_s for r in results if r.safety_state == SafetyState.FAILSAFE)
    limit = 0.5 + 0.05 if mode == "silent_depth" else 0.05
    assert 5.0 <= failsafe_at <= 5.0 + limit
    assert st.loop.supervisor.failsafe_causes[0].startswith(cause)
    # depth or driver lost: holding depth is impossible, so neutral; commands go neutral
    after = [r for r in results if r.t_s > failsafe_at]
    assert after and all(r.commands.is_neutral for r in after)
    st.close()


def test_failsafe_hold_depth_keeps_depth_when_the_cause_allows(tmp_path):
    st = build(None, mission="paper_northbound", safety={"failsafe_action": "hold_depth"})
    st.loop.arm()
    st.loop.start_mission(st.resolved.mission)
    st.loop.run(10.0)
    st.loop.supervisor.trip(st.loop.clock.now(), "driver_fault: leak")
    results = []
    st.loop.run(10.0, on_tick=results.append)
    assert all(r.safety_state == SafetyState.FAILSAFE for r in results)
    assert results[-1].state.depth_m == pytest.approx(1.0, abs=0.1)
    # no surge/sway force in a failsafe hold
    wrenches = np.array([r.commands.wrench for r in results])
    assert np.all(wrenches[:, 0] == 0.0) and np.all(wrenches[:, 1] == 0.0)
    assert np.any(wrenches[:, 2] != 0.0)
    st.close()


def test_estop_latches_and_stays_neutral():
    st = build(None)
    st.loop.arm()
    st.loop.run(1.0)
    st.loop.request(Request("estop"))
    results = []
    st.loop.arm()  # refused: latched
    st.loop.run(2.0, on_tick=results.append)
    assert all(r.safety_state == SafetyState.ESTOP for r in results)
    assert all(r.commands.is_neutral for r in results)
    st.close()


def test_a_driver_that_refuses_to_arm_leaves_the_station_disarmed_and_neutral():
    st = build(None)
    inner = st.loop.driver

    def refuse():
        raise DriverError("vehicle says no: leak")

    inner.arm = refuse
    st.loop.arm()
    results = []
    st.loop.run(2.0, on_tick=results.append)
    assert results[-1].safety_state == SafetyState.DISARMED
    assert "arm failed: vehicle says no" in st.loop.supervisor.cause
    assert all(r.commands.is_neutral for r in results)
    assert max(abs(c) for c in inner.sim.commands) == 0.0
    st.close()


class SlowArmDriver:
    """Wraps the sim driver; arm() takes as long as a real vehicle's acknowledgement."""

    def __init__(self, inner, arm_s, fail=False):
        self.inner, self.arm_s, self.fail = inner, arm_s, fail
        self.n_thrusters = inner.n_thrusters
        self.arm_calls = 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def arm(self):
        import time as _time

        self.arm_calls += 1
        _time.sleep(self.arm_s)
        if self.fail:
            raise DriverError("no COMMAND_ACK within 0.2 s")
        self.inner.arm()


def realtime_station():
    resolved = load_station("sim", mission="paper_yaw")
    return build_station(resolved, lockstep=False, log_path=None,
                         driver_overrides={"start_depth_m": 1.0})


def test_in_real_time_a_slow_arm_does_not_stall_the_ticks():
    st = realtime_station()
    slow = SlowArmDriver(st.loop.driver, arm_s=0.3)
    st.loop.driver = slow
    st.loop.arm()
    results = []
    st.loop.run(1.0, on_tick=results.append)
    armed_ticks = [r for r in results if r.safety_state == SafetyState.ARMED]
    assert len(armed_ticks) > 20  # the loop ticked on while the vehicle was acknowledging
    first_thrust = next(i for i, r in enumerate(results) if not r.commands.is_neutral)
    waited = results[first_thrust].t_s - armed_ticks[0].t_s
    assert 0.25 <= waited <= 0.6  # neutral until arm() returned
    assert max(r.lateness_s for r in armed_ticks) < 0.2  # no tick waited for the arm
    assert slow.arm_calls == 1
    st.close()


def test_in_real_time_a_failed_arm_disarms_with_the_cause():
    st = realtime_station()
    st.loop.driver = SlowArmDriver(st.loop.driver, arm_s=0.2, fail=True)
    st.loop.arm()
    results = []
    st.loop.run(1.0, on_tick=results.append)
    assert results[-1].safety_state == SafetyState.DISARMED
    assert "arm failed: no COMMAND_ACK" in st.loop.supervisor.cause
    assert all(r.commands.is_neutral for r in results)
    st.close()


def test_in_real_time_a_slow_disarm_does_not_stall_the_ticks_and_neutral_goes_first():
    from station.loop import Request

    class SlowDisarm(SlowArmDriver):
        def disarm(self):
            import time as _time

            self.disarm_started_after = list(self.written)
            _time.sleep(0.3)
            self.inner.disarm()

        def write(self, commands):
            self.written.append(commands.is_neutral)
            self.inner.write(commands)

    st = realtime_station()
    slow = SlowDisarm(st.loop.driver, arm_s=0.0)
    slow.written = []
    st.loop.driver = slow
    st.loop.arm()
    st.loop.run(0.6)
    st.loop.request(Request("disarm"))
    results = []
    st.loop.run(0.8, on_tick=results.append)
    assert slow.disarm_started_after[-1] is True  # the neutral command went out before disarm()
    assert len(results) >= 30  # ticks went on while the vehicle acknowledged the disarm
    assert max(r.lateness_s for r in results) < 0.2
    assert all(r.commands.is_neutral for r in results)
    assert not slow.inner.armed
    st.close()


def test_an_estop_does_not_wait_behind_an_arm_held_by_the_pre_arm_check():
    st = build(None)
    st.loop.tick()  # first tick: no sensor sample has arrived yet, so arming must wait
    st.loop.arm()
    first = st.loop.tick()
    assert first.safety_state == SafetyState.DISARMED  # the arm is held by the pre-arm check
    st.loop.request(Request("estop"))
    second = st.loop.tick()
    assert second.safety_state == SafetyState.ESTOP  # at once, and the arm is cancelled
    for _ in range(100):
        last = st.loop.tick()
    assert last.safety_state == SafetyState.ESTOP and last.commands.is_neutral
    st.close()
