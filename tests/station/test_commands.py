"""One command path: every request gets its real outcome, with its source, in a lockstep sim."""

import math

import pytest

from drivers.messages import DriverError, Health
from station.config.station import load_station
from station.logging.reader import read_run
from station.operator.commands import ControlArbiter, Request, check_targets
from station.runtime import build_station
from station.safety import SafetyState


def build(tmp_path=None, **station):
    resolved = load_station("sim", mission="paper_yaw", **station)
    log = None if tmp_path is None else tmp_path / "run.mcap"
    return build_station(resolved, lockstep=True, log_path=log, driver_overrides={"start_depth_m": 1.0})


class SilentDriver:
    """Wraps the sim driver; from ``t_fail`` on the vehicle is silent: frozen samples, link
    lost after 1 s and heartbeat lost after 3.5 s (a MAVLink driver's defaults), arm and
    disarm never acknowledged."""

    def __init__(self, inner, t_fail):
        self.inner, self.t_fail = inner, t_fail
        self.n_thrusters = inner.n_thrusters
        self.frozen = None
        self.now_s = -math.inf

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def silent(self):
        return self.now_s >= self.t_fail

    def read(self, now_s):
        self.now_s = now_s
        if self.frozen is None or not self.silent():
            self.frozen = self.inner.read(now_s)
        return self.frozen

    def health(self, now_s):
        age = now_s - self.t_fail
        if age < 1.0:
            return self.inner.health(now_s)
        faults = ("link_lost", "heartbeat_lost") if age > 3.5 else ("link_lost",)
        return Health(ok=False, link_age_s=age, faults=faults)

    def arm(self):
        if self.silent():
            raise DriverError("link lost: no COMMAND_ACK")
        self.inner.arm()

    def disarm(self):
        if self.silent():
            raise DriverError("link lost: no COMMAND_ACK within 1.0 s")
        self.inner.disarm()


def run_until(loop, ticket, max_s=10.0):
    for _ in range(int(max_s / loop.period_s)):
        loop.tick()
        if ticket.outcome is not None:
            return ticket.outcome
    raise AssertionError(f"no outcome for {ticket.request.label} within {max_s} s")


def feed_lines(q):
    out = []
    while not q.empty():
        out.append(q.get())
    return out


def test_arm_is_answered_with_the_vehicles_acknowledgement():
    st = build()
    ticket = st.loop.submit(Request("arm", source="console"))
    outcome = run_until(st.loop, ticket)
    assert outcome.status == "acked" and "vehicle armed" in outcome.text
    assert st.loop.driver.armed
    again = run_until(st.loop, st.loop.submit(Request("arm", source="console")))
    assert again.status == "accepted" and "already armed" in again.text
    st.close()


def test_refusals_say_why():
    st = build()
    loop = st.loop
    hold = run_until(loop, loop.submit(Request("hold", source="console")))
    assert hold.status == "refused" and "arm first" in hold.text
    sp = run_until(loop, loop.submit(Request("setpoint", targets=(None, None, 2.0, None), source="console")))
    assert sp.status == "refused" and "DISARMED" in sp.text
    reset = run_until(loop, loop.submit(Request("reset_estop", source="console")))
    assert reset.status == "refused" and "no emergency stop" in reset.text
    clear = run_until(loop, loop.submit(Request("clear_failsafe", source="console")))
    assert clear.status == "refused" and "not in failsafe" in clear.text
    assert run_until(loop, loop.submit(Request("estop", source="console"))).status == "accepted"
    arm = run_until(loop, loop.submit(Request("arm", source="console")))
    assert arm.status == "refused" and "emergency stop is latched" in arm.text
    st.close()


@pytest.mark.parametrize("targets,fragment", [
    ((1e9, None, None, None), "north 1e+09 m: expected within"),
    ((None, -2e4, None, None), "east"),
    ((None, None, 301.0, None), "depth 301 m: expected 0 to 300 m"),
    ((None, None, None, math.inf), "heading inf: expected a finite number"),
    ((None, None, None, None), "no target"),
])
def test_absurd_setpoints_are_refused_with_the_reason(targets, fragment):
    assert fragment in check_targets(targets)
    st = build()
    run_until(st.loop, st.loop.arm())
    outcome = run_until(st.loop, st.loop.submit(Request("setpoint", targets=targets, source="console")))
    assert outcome.status == "refused" and fragment in outcome.text
    st.close()


def test_link_lost_every_cause_printed_clear_refused_and_disarm_not_acknowledged():
    st = build(safety={"failsafe_action": "neutral"})
    loop = st.loop
    feed = loop.feed.subscribe()
    run_until(loop, loop.submit(Request("arm", source="console")))
    loop.driver = SilentDriver(loop.driver, t_fail=loop.clock.now() + 0.5)
    loop.run(5.0)
    assert loop.supervisor.state == SafetyState.FAILSAFE
    texts = [i.text for i in feed_lines(feed)]
    assert any("ARMED -> FAILSAFE (depth_stale" in t for t in texts), texts
    for cause in ("heading_stale", "link_lost"):
        assert any(t.startswith(f"new cause: {cause}") for t in texts), (cause, texts)
    for fault in ("link_lost", "heartbeat_lost"):
        assert f"driver fault: {fault}" in texts, (fault, texts)
    assert any("driver disarm failed: link lost" in t for t in texts), texts  # neutral failsafe disarms
    clear = run_until(loop, loop.submit(Request("clear_failsafe", source="console")))
    assert clear.status == "refused" and "cause remains" in clear.text and "link_lost" in clear.text
    assert loop.supervisor.state == SafetyState.FAILSAFE
    arm = run_until(loop, loop.submit(Request("arm", source="console")))
    assert arm.status == "refused" and "in failsafe" in arm.text
    disarm = run_until(loop, loop.submit(Request("disarm", source="console")))
    assert disarm.status == "no_ack" and "not acknowledged: link lost" in disarm.text
    st.close()


def test_arm_with_the_link_lost_is_refused_after_the_pre_arm_wait():
    st = build()
    loop = st.loop
    loop.run(0.5)
    loop.driver = SilentDriver(loop.driver, t_fail=loop.clock.now())
    loop.run(1.0)
    ticket = loop.submit(Request("arm", source="console"))
    outcome = run_until(loop, ticket, max_s=loop.arm_timeout_s + 1.0)
    assert outcome.status == "refused" and "pre-arm" in outcome.text
    assert loop.supervisor.state == SafetyState.DISARMED
    st.close()


def test_a_failed_vehicle_arm_is_answered_no_ack_with_the_drivers_reason():
    st = build()

    def refuse():
        raise DriverError("vehicle says no: leak")

    st.loop.driver.arm = refuse
    outcome = run_until(st.loop, st.loop.arm("console"))
    assert outcome.status == "no_ack" and "vehicle says no: leak" in outcome.text
    assert st.loop.supervisor.state == SafetyState.DISARMED
    st.close()


def test_one_source_holds_control_takeover_is_explicit_and_estop_always_wins(tmp_path):
    st = build(tmp_path)
    loop = st.loop
    run_until(loop, loop.submit(Request("arm", source="console")))
    assert loop.arbiter.holder == "console"
    other = run_until(loop, loop.submit(Request("hold", source="live")))
    assert other.status == "refused" and "held by console" in other.text
    assert loop.supervisor.state == SafetyState.ARMED
    took = run_until(loop, loop.submit(Request("take", source="live")))
    assert took.ok and loop.arbiter.holder == "live"
    assert run_until(loop, loop.submit(Request("hold", source="live"))).ok
    back = run_until(loop, loop.submit(Request("disarm", source="console")))
    assert back.status == "refused" and "held by live" in back.text
    # an e-stop from a source without control is applied in the same tick, ahead of nothing
    # but never refused; what the holder sends after it is refused by the latched state
    before = loop.submit(Request("setpoint", targets=(None, None, 2.0, None), source="live"))
    stop = loop.submit(Request("estop", source="gamepad"))
    after = loop.submit(Request("setpoint", targets=(None, None, 2.0, None), source="live"))
    loop.tick()
    assert before.outcome.ok
    assert stop.outcome.ok and loop.supervisor.state == SafetyState.ESTOP
    assert after.outcome.status == "refused" and "ESTOP" in after.outcome.text
    assert loop.last_result.commands.is_neutral
    assert loop.arbiter.holder == "live"  # an e-stop does not take control
    st.close()
    texts = [m["message"] for _, m in read_run(tmp_path / "run.mcap").messages["/events"]]
    assert "control: nobody -> console (first command)" in texts
    assert "control: console -> live (take)" in texts
    assert any(t.startswith("live: refused: setpoint:") for t in texts)
    assert any(t.startswith("gamepad: accepted: estop:") for t in texts)
    assert any(t.startswith("console: refused: disarm: control is held by live") for t in texts)
    assert any(t.startswith("console: acked: arm:") for t in texts)


def test_arbiter_rules():
    a = ControlArbiter()
    assert a.decide("console", "arm") is None and a.holder == "console"
    assert "held by console" in a.decide("gamepad", "arm")
    assert a.decide("gamepad", "estop") is None and a.holder == "console"
    assert a.decide("script", "hold") is None and a.holder == "console"
    assert "does not hold" in a.decide("gamepad", "release")
    assert a.decide("gamepad", "take") is None and a.holder == "gamepad"
    assert a.decide("gamepad", "release") is None and a.holder is None
    assert a.drain() == ["control: nobody -> console (first command)", "control: console -> gamepad (take)",
                         "control: gamepad -> nobody (release)"]
