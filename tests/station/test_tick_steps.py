"""The tick as a sequence of named steps: the same seeded run logs the same messages as the
tick it replaced (tests/station/loop_oracle.py), and the thrust gate decides neutral alone."""

from __future__ import annotations

import importlib.util
import itertools
from pathlib import Path
from typing import Any

import pytest

from station.config.station import load_station
from station.logging.reader import read_run
from station.runtime import build_station

ORACLE = Path(__file__).with_name("loop_oracle.py")
FAULTS: dict[str, Any] = {
    "seed": 3,
    "fault": [
        {"kind": "stale", "signal": "depth", "start_s": 15.5, "duration_s": 1.0},  # failsafe: neutral
        {"kind": "write_error", "start_s": 9.0, "duration_s": 0.3, "probability": 1.0},
        {"kind": "read_error", "start_s": 11.0, "duration_s": 0.1, "probability": 1.0},
        {"kind": "nan", "signal": "heading", "start_s": 13.0, "duration_s": 0.5},
    ],
}


def _oracle_class() -> type:
    spec = importlib.util.spec_from_file_location("loop_oracle", ORACLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.OracleLoop


def _fly(tmp: Path, name: str, loop_class: type | None, monkeypatch: pytest.MonkeyPatch) -> dict[str, list]:
    """A seeded lockstep run with requests and faults that visit every gate; its log."""
    calls = itertools.count()
    clock = [0.0]

    def perf_counter() -> float:
        """compute_s from a counter, so /loop and the overrun flags are reproducible: ticks
        150-190 (two calls a tick) take 50 ms each, longer than their period."""
        clock[0] += 0.05 if 300 <= next(calls) < 380 else 1e-4
        return clock[0]

    monkeypatch.setattr("station.loop.time.perf_counter", perf_counter)
    resolved = load_station("sim", mission="paper_yaw", vehicle="bluerov2_heavy", controller="fsmc", faults=FAULTS)
    assert resolved.mission is not None
    start = resolved.mission.start
    station = build_station(resolved, lockstep=True, log_path=tmp / f"{name}.mcap",
                            driver_overrides={"start_depth_m": start.depth_m, "start_heading_deg": start.heading_deg})
    loop = station.loop
    if loop_class is not None:
        loop.__class__ = loop_class
    loop.arm()
    loop.start_mission(resolved.mission)
    # e-stop; overruns (failsafe holding depth: horizontal forces off); write and read errors
    # (failsafe neutral); a NaN heading; a stale depth; arming, clearing and disarming between
    script = {100: "estop", 115: "reset_estop", 120: "arm", 230: "clear_failsafe", 240: "arm",
              620: "clear_failsafe", 630: "arm", 760: "clear_failsafe", 770: "arm", 850: "disarm", 860: "arm"}
    from station.loop import Request

    for k in range(900):
        if k in script:
            loop.request(Request(script[k]))
        loop.tick()
    station.close()
    run = read_run(tmp / f"{name}.mcap")
    t0 = min(rows[0][0] for rows in run.messages.values() if rows)  # log times start at the wall clock
    return {topic: [(t - t0, _relative(m, t0)) for t, m in rows] for topic, rows in run.messages.items()}


def _relative(node: Any, t0: int) -> Any:
    """The message with its embedded ``timestamp`` {sec, nsec} made relative to ``t0`` (ns)."""
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            if k == "timestamp" and isinstance(v, dict) and set(v) == {"sec", "nsec"}:
                out[k] = v["sec"] * 1_000_000_000 + v["nsec"] - t0
            else:
                out[k] = _relative(v, t0)
        return out
    if isinstance(node, list):
        return [_relative(v, t0) for v in node]
    return node


def test_the_step_tick_logs_what_the_old_tick_logged(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    new = _fly(tmp_path, "steps", None, monkeypatch)
    old = _fly(tmp_path, "oracle", _oracle_class(), monkeypatch)
    assert set(new) == set(old)
    for topic in sorted(old):
        assert len(new[topic]) == len(old[topic]), topic
        for (t_new, m_new), (t_old, m_old) in zip(new[topic], old[topic]):
            assert (t_new, m_new) == (t_old, m_old), topic
    # the run visited what it was meant to: failsafe, e-stop, neutral on errors, thrust
    states = {m["state"] for _, m in old["/safety"]}
    assert {"FAILSAFE", "ESTOP", "ARMED", "MISSION", "DISARMED"} <= states, states
    holding = [m for (_, s), (_, m) in zip(old["/safety"], old["/control/wrench"]) if s["state"] == "FAILSAFE" and s["armed"]]
    assert holding and all(m["requested"]["X"] == 0.0 == m["requested"]["Y"] for m in holding)
    assert any(m["requested"]["Z"] != 0.0 for m in holding)  # ... but depth is held
    pwm = {p for _, m in old["/thrusters"] for p in (t["pwm_us"] for t in m["thrusters"])}
    assert len(pwm) > 10  # thrust was commanded, not only neutral
    texts = " ".join(m["message"] for _, m in old["/events"])
    assert "write" in texts and "read" in texts


# -- the steps alone -----------------------------------------------------------------------

@pytest.fixture
def loop():  # type: ignore[no-untyped-def]
    resolved = load_station("sim", vehicle="bluerov2_heavy", controller="fsmc")
    station = build_station(resolved, lockstep=True, driver_overrides={"start_depth_m": 2.0})
    for _ in range(10):  # fresh sensors: a finite state
        station.loop.tick()
    yield station.loop
    station.close()


def _actuation(loop, commands=None):  # type: ignore[no-untyped-def]
    import numpy as np

    from station.loop import Actuation

    n = loop.n_thrusters
    return Actuation(None, np.full(6, 3.0), np.full(6, 2.0), np.full(n, 5.0), np.ones(n, dtype=bool), 0.5, commands)


def _forward(loop):  # type: ignore[no-untyped-def]
    from drivers.messages import ThrusterCommands

    n = loop.n_thrusters
    return ThrusterCommands(normalised=(0.2,) * n, pwm_us=(1580,) * n, wrench=(1.0, 0, 0, 0, 0, 0), time_s=1.0)


def test_the_gate_sends_neutral_and_no_thrust_while_disarmed(loop) -> None:  # type: ignore[no-untyped-def]
    gated = loop._thrust_gate(1.0, _actuation(loop, _forward(loop)))
    assert set(gated.commands.pwm_us) == {1500} and gated.commands.time_s == 1.0
    assert not gated.thrust_n.any() and not gated.tau.any() and not gated.saturated.any()


def test_the_gate_arms_the_driver_first_and_holds_neutral_when_it_refuses(loop, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    def refuse() -> None:
        raise RuntimeError("vehicle refused")

    monkeypatch.setattr(loop.driver, "arm", refuse)
    loop.supervisor.arm(1.0)
    gated = loop._thrust_gate(1.0, _actuation(loop, _forward(loop)))
    assert set(gated.commands.pwm_us) == {1500}
    assert list(gated.thrust_n) == [5.0] * loop.n_thrusters  # what would have gone out, for the log
    assert not loop.supervisor.armed  # the refusal disarmed the station


def test_the_gate_passes_thrust_when_armed_and_neutral_when_nothing_was_computed(loop) -> None:  # type: ignore[no-untyped-def]
    loop.supervisor.arm(1.0)
    forward = _forward(loop)
    assert loop._thrust_gate(1.0, _actuation(loop, forward)).commands is forward
    assert loop._thrust_gate(1.0, _actuation(loop, None)).commands is loop._neutral


def test_control_drops_horizontal_force_in_a_failsafe_that_holds_depth(loop) -> None:  # type: ignore[no-untyped-def]
    import numpy as np

    from station.control.types import AxisReference
    from station.safety import SafetyState

    state = loop.last_result.state
    target = np.array(state.position) + np.array([2.0, -1.0, 0.5, 0.3])
    ref = AxisReference(target, np.zeros(4), np.zeros(4))
    loop.supervisor.arm(1.0)
    armed = loop._control(1.0, state, ref)
    assert armed.tau[0] != 0.0 and armed.tau[1] != 0.0 and armed.commands is not None
    loop.supervisor.trip(1.0, "overrun: test")
    assert loop.supervisor.state == SafetyState.FAILSAFE and loop.supervisor.armed
    holding = loop._control(1.0, state, ref)
    assert holding.tau[0] == 0.0 and holding.tau[1] == 0.0 and holding.tau[2] != 0.0


def test_read_turns_a_throwing_driver_into_a_failsafe_cause(loop, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from drivers.messages import Measurement

    def broken(_t: float) -> Measurement:
        raise OSError("cable cut")

    monkeypatch.setattr(loop.driver, "read", broken)
    loop._begin_causes()
    measurement, health = loop._read(2.0)
    assert measurement == Measurement() and health is None
    assert loop._tick_causes == ["driver_error: read: cable cut"]
