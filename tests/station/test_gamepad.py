"""The gamepad through pygame's joystick API (SDL's dummy video driver, synthesised joystick
events posted to pygame's queue) flying the simulator in lockstep: MANUAL, the depth and
heading holds, the buttons, and input loss as a failsafe."""

import math
import os

import numpy as np
import pytest

from station.config.base import ConfigError
from station.config.station import load_station
from station.gamepad.input import InputEvent, RecordedSource
from station.gamepad.mapping import load_gamepad
from station.gamepad.pilot import Gamepad, reachable_forces, shape_axis
from station.runtime import build_station
from station.safety import SafetyState

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
pygame = pytest.importorskip("pygame", reason="pygame (the [gamepad] extra) reads the joystick")

XBOX = load_gamepad("xbox")
B = XBOX.buttons
A = XBOX.axes


def post(kind, **fields):
    pygame.event.post(pygame.event.Event(kind, instance_id=0, joy=0, **fields))


def press(button):
    post(pygame.JOYBUTTONDOWN, button=button)
    post(pygame.JOYBUTTONUP, button=button)


def stick(axis, value):
    post(pygame.JOYAXISMOTION, axis=axis, value=value)


@pytest.fixture
def flying():
    from station.gamepad.input import PygameSource

    source = PygameSource(0, require_device=False)
    pygame.event.clear()
    resolved = load_station("sim", mission="depth_step")
    st = build_station(resolved, lockstep=True, log_path=None, driver_overrides={"start_depth_m": 1.0})
    pad = Gamepad(XBOX, st.loop.submit, source)
    loop = st.loop

    def run(seconds):
        results = []
        for _ in range(int(round(seconds / loop.period_s))):
            loop.manual_input = pad.process(source.poll(), loop.clock.now())
            results.append(loop.tick())
        return results

    yield st, pad, run
    st.close()
    source.close()


def test_sticks_fly_manual_with_depth_and_heading_held(flying):
    st, pad, run = flying
    loop = st.loop
    press(B.arm)
    run(1.0)
    assert loop.supervisor.state == SafetyState.ARMED and loop.vehicle_armed
    assert loop.arbiter.holder == "gamepad"
    press(B.manual)
    run(0.5)
    assert loop.supervisor.state == SafetyState.MANUAL
    start = loop.last_result.state
    # deadman held, right stick up: forward; depth and heading held by the FSMC
    post(pygame.JOYBUTTONDOWN, button=B.deadman)
    stick(A.surge.axis, -1.0)
    results = run(8.0)
    end = loop.last_result.state
    assert end.north_m - start.north_m > 1.0  # surged forward (heading 0: north)
    assert abs(end.depth_m - start.depth_m) < 0.15
    assert abs(math.remainder(end.heading_rad - start.heading_rad, 2 * math.pi)) < math.radians(5)
    reach = reachable_forces(loop.allocator.allocate)
    surge = [r.commands.wrench[0] for r in results[-50:]]
    expected = shape_axis(1.0, XBOX.deadzone, XBOX.expo) * pad.gain * XBOX.max_fraction * reach[0]
    assert np.allclose(surge, expected, rtol=1e-6)
    assert all(r.reference.position[2] == pytest.approx(start.depth_m, abs=0.05) for r in results[-10:])
    # left stick down with depth hold: the depth setpoint moves down, the vehicle follows
    stick(A.surge.axis, 0.0)
    stick(A.heave.axis, 1.0)
    run(3.0)
    stick(A.heave.axis, 0.0)
    run(4.0)
    assert loop.shaper.target[2] > start.depth_m + 0.3
    assert loop.last_result.state.depth_m > start.depth_m + 0.25
    # release the deadman: the sticks count for nothing
    post(pygame.JOYBUTTONUP, button=B.deadman)
    stick(A.sway.axis, 1.0)
    results = run(0.5)
    assert all(r.commands.wrench[1] == 0.0 for r in results[-5:])
    # gain steps and the hold toggles are logged outcomes; hold leaves MANUAL
    press(B.gain_up)
    press(B.depth_hold)
    run(0.2)
    assert pad.gain == 0.75 and not pad.depth_hold
    press(B.hold)
    run(0.2)
    assert loop.supervisor.state == SafetyState.HOLD


def test_unplugging_the_pad_in_manual_is_a_failsafe_and_estop_button_wins(flying):
    st, pad, run = flying
    loop = st.loop
    press(B.arm)
    press(B.manual)
    run(1.0)
    assert loop.supervisor.state == SafetyState.MANUAL
    post(pygame.JOYDEVICEREMOVED)
    run(0.1)
    assert loop.supervisor.state == SafetyState.FAILSAFE
    assert any(c.startswith("gamepad_lost: gamepad unplugged") for c in loop.supervisor.failsafe_causes)
    clear = loop.submit(__import__("station.operator.commands", fromlist=["Request"]).Request(
        "clear_failsafe", source="gamepad"))
    run(0.1)
    assert clear.outcome.status == "refused" and "gamepad_lost" in clear.outcome.text
    press(B.estop)
    run(0.1)
    assert loop.supervisor.state == SafetyState.ESTOP and loop.last_result.commands.is_neutral


def test_no_input_events_for_the_timeout_in_manual_is_a_failsafe():
    resolved = load_station("sim", mission="depth_step")
    st = build_station(resolved, lockstep=True, log_path=None, driver_overrides={"start_depth_m": 1.0})
    loop = st.loop
    mapping = XBOX.model_copy(update={"input_timeout_s": 2.0})
    source = RecordedSource([[InputEvent("button_down", B.arm), InputEvent("button_up", B.arm)], [],
                             [InputEvent("button_down", B.manual), InputEvent("button_up", B.manual)]])
    pad = Gamepad(mapping, loop.submit, source)
    states = []
    for _ in range(200):  # 4 s at 50 Hz
        loop.manual_input = pad.process(source.poll(), loop.clock.now())
        states.append((loop.clock.now(), loop.tick().safety_state))
    manual_at = next(t for t, s in states if s == SafetyState.MANUAL)
    failsafe_at = next(t for t, s in states if s == SafetyState.FAILSAFE)
    assert 1.9 <= failsafe_at - manual_at <= 2.2
    assert any("no input event" in c for c in loop.supervisor.failsafe_causes)
    st.close()


def test_manual_without_a_gamepad_is_refused():
    from station.operator.commands import Request

    resolved = load_station("sim", mission="depth_step")
    st = build_station(resolved, lockstep=True, log_path=None, driver_overrides={"start_depth_m": 1.0})
    st.loop.arm()
    st.loop.run(0.5)
    ticket = st.loop.submit(Request("manual", source="console"))
    st.loop.tick()
    assert ticket.outcome.status == "refused" and "--gamepad" in ticket.outcome.text
    st.close()


def test_shaping_deadzone_and_expo():
    assert shape_axis(0.05, 0.08, 0.4) == 0.0
    assert shape_axis(1.0, 0.08, 0.4) == pytest.approx(1.0)
    assert shape_axis(-1.0, 0.08, 0.4) == pytest.approx(-1.0)
    assert shape_axis(0.54, 0.08, 0.0) == pytest.approx(0.5)
    assert 0 < shape_axis(0.54, 0.08, 1.0) < 0.2  # cubic: gentle near the centre
    assert shape_axis(float("nan"), 0.1, 0.5) == 0.0 and shape_axis(7.0, 0.1, 0.5) == 1.0


@pytest.mark.parametrize("name", ["xbox", "playstation", "logitech_f310"])
def test_shipped_maps_load_with_their_source(name):
    m = load_gamepad(name)
    assert m.source and m.name
    assert len(set(m.buttons.model_dump().values())) == len(m.buttons.model_dump())


def test_a_map_with_one_button_in_two_roles_is_refused(tmp_path):
    text = (load_gamepad("xbox").model_dump_json())
    import json

    data = json.loads(text)
    data["buttons"]["arm"] = data["buttons"]["estop"]
    bad = tmp_path / "bad.toml"
    lines = [f'name = "{data["name"]}"', f'source = "{data["source"]}"', "[axes]"]
    lines += [f"{k} = {{ axis = {v['axis']}, invert = {str(v['invert']).lower()} }}" for k, v in data["axes"].items()]
    lines += ["[buttons]"] + [f"{k} = {v}" for k, v in data["buttons"].items()]
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigError, match="both"):
        load_gamepad(bad)


def test_no_pad_at_the_index_is_said_plainly(tmp_path):
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    exe = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy"}
    probe = subprocess.run([exe, "gamepad", "--index", "99", "--seconds", "1"], capture_output=True, text=True,
                           timeout=120, env=env)
    assert probe.returncode == 1 and "--index 99: no gamepad at index 99" in probe.stderr
    run = subprocess.run([exe, "run", "--config", "sim", "--gamepad", "99", "--duration", "1", "--no-console",
                          "--out", str(tmp_path / "run.mcap")], capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 1 and "--gamepad 99: no gamepad at index 99" in run.stderr
    sim = subprocess.run([exe, "sim", "--gamepad", "0", "--duration", "1", "--no-progress"], capture_output=True,
                         text=True, timeout=120, env=env)
    assert sim.returncode == 2 and "add --realtime" in sim.stderr
