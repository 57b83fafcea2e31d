"""The simulated vehicle against real ArduSub: the recorded dive's command script replayed.

dive.tlog (tests/data/ardusub-sitl, README there) is ArduSub SITL's traffic during
a scripted 47 s dive; dive.events.txt lists what the ground station did when. The same script
runs here against the simulated vehicle in virtual time (about 1 s of wall time). Compared:
default and requested stream rates (within 20 %), when arming, the mode changes and the GCS
failsafe disarm happen (same points), and the descent under MANUAL_CONTROL z=200 (same order:
within a factor of 2). The simulated vehicle runs like SITL: pilot-input failsafe off (SITL
compiles it out), positively buoyant hull (the Wu 2018 Heavy file, +2 N).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from pymavlink import mavutil

from drivers.mavlink.wire import mavlink
from sim.ardusub.failsafe import FailsafeSettings
from sim.ardusub.settings import ArduSubSettings

DATA = Path(__file__).resolve().parents[2] / "data" / "ardusub-sitl"  # the recorded dive (README there)

STREAMED = ("ATTITUDE", "VFR_HUD", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS", "SERVO_OUTPUT_RAW",
            "SCALED_PRESSURE", "SCALED_PRESSURE2", "RC_CHANNELS", "SYSTEM_TIME", "HEARTBEAT")
REQUESTED = {"ATTITUDE": 20.0, "GLOBAL_POSITION_INT": 10.0, "SCALED_PRESSURE2": 10.0, "SERVO_OUTPUT_RAW": 10.0}


def events() -> list[tuple[float, str]]:
    out = []
    for line in (DATA / "dive.events.txt").read_text().splitlines():
        time_text, _, what = line.strip().partition(" s ")
        out.append((float(time_text), what.strip()))
    return out


def event_time(prefix: str) -> float:
    return next(t for t, what in events() if what.startswith(prefix))


class Trace:
    """Messages with their receive time (s from the first), from the recording or the sim."""

    def __init__(self, stamped: list[tuple[float, mavlink.MAVLink_message]]) -> None:
        self.stamped = stamped

    def rates(self, start: float, end: float) -> dict[str, float]:
        """Mean rate of each stream from the spacing of its messages in [start, end) (robust to
        where the window edges fall between two messages)."""
        times: dict[str, list[float]] = {name: [] for name in STREAMED}
        for t, m in self.stamped:
            if start <= t < end and m.get_type() in times:
                times[m.get_type()].append(t)
        return {name: (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 else 0.0 for name, ts in times.items()}

    def text_time(self, text: str) -> float:
        return next(t for t, m in self.stamped if m.get_type() == "STATUSTEXT" and m.text == text)

    def mode_time(self, custom_mode: int) -> float:
        return next(t for t, m in self.stamped if m.get_type() == "HEARTBEAT" and m.custom_mode == custom_mode)

    def armed_time(self) -> float:
        return next(t for t, m in self.stamped if m.get_type() == "HEARTBEAT" and m.base_mode & 128)

    def depth_at(self, when: float) -> float:
        return next(-m.relative_alt / 1000.0 for t, m in self.stamped if m.get_type() == "GLOBAL_POSITION_INT" and t >= when)

    def heading_at(self, when: float) -> float:
        return next(m.hdg / 100.0 for t, m in self.stamped if m.get_type() == "GLOBAL_POSITION_INT" and t >= when)


@pytest.fixture(scope="module")
def recorded() -> Trace:
    conn = mavutil.mavlink_connection(str(DATA / "dive.tlog"), dialect="ardupilotmega")
    stamped, t0 = [], None
    while (msg := conn.recv_match()) is not None:
        t0 = msg._timestamp if t0 is None else t0
        stamped.append((msg._timestamp - t0, msg))
    return Trace(stamped)


@pytest.fixture(scope="module")
def simulated(make_gcs, heavy_wu) -> Trace:
    """dive.events.txt replayed against the simulated vehicle, in virtual time."""
    gcs = make_gcs(heavy_wu, ArduSubSettings(failsafe=FailsafeSettings(pilot_input=0)), depth_m=0.4)
    mav = gcs.mav
    stick = {"x": 0, "y": 0, "z": 500, "r": 0}

    def pilot() -> None:
        gcs.send(mav.manual_control_encode(1, stick["x"], stick["y"], stick["z"], stick["r"], 0))

    def until(t_s: float, each=None) -> None:
        gcs.run(t_s - gcs.vehicle.time_s, each)

    def mode(number: int) -> None:
        gcs.command(mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)

    until(event_time("requested ATTITUDE"))
    for name, rate in REQUESTED.items():
        gcs.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, getattr(mavlink, f"MAVLINK_MSG_ID_{name}"), 1e6 / rate)
    until(event_time("arm requested"))
    gcs.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    until(event_time("MANUAL"), pilot)
    mode(19)
    until(event_time("descend"), pilot)
    stick["z"] = 200
    until(event_time("neutral"), pilot)
    stick["z"] = 500
    until(event_time("ALT_HOLD"), pilot)
    mode(2)
    until(event_time("yaw right"), pilot)
    stick["r"] = 500
    until(event_time("forward"), pilot)
    stick.update(r=0, x=600)
    until(event_time("STABILIZE"), pilot)
    stick.update(x=0, y=300)
    mode(0)
    until(event_time("ground station silent"), pilot)
    gcs.send(mav.heartbeat_encode(6, 8, 0, 0, 4, 3))  # its last heartbeat, as it falls silent
    gcs.heartbeat_period_s = None
    until(event_time("end"))
    return Trace(gcs.received)


def test_default_stream_rates_match_ardusub(recorded: Trace, simulated: Trace) -> None:
    real = recorded.rates(2.0, 5.0)  # after ArduSub's boot, before the interval requests
    sim = simulated.rates(2.0, 5.0)
    for name in STREAMED:
        assert sim[name] == pytest.approx(real[name], rel=0.2), name


def test_requested_stream_rates_match_ardusub(recorded: Trace, simulated: Trace) -> None:
    real = recorded.rates(6.0, 36.0)
    sim = simulated.rates(6.0, 36.0)
    for name in STREAMED:
        assert sim[name] == pytest.approx(real[name], rel=0.2), name
    for name, rate in REQUESTED.items():
        assert sim[name] == pytest.approx(rate, rel=0.05)


def test_arm_modes_and_failsafe_disarm_at_the_same_points(recorded: Trace, simulated: Trace) -> None:
    assert simulated.text_time("Arming motors") == pytest.approx(recorded.text_time("Arming motors"), abs=0.2)
    assert simulated.armed_time() == pytest.approx(recorded.armed_time(), abs=1.1)  # heartbeats come at 1 Hz
    for number in (2, 0):  # ALT_HOLD, STABILIZE: ArduPilot sends a heartbeat at once on a mode change
        assert simulated.mode_time(number) == pytest.approx(recorded.mode_time(number), abs=0.2)
    silent = event_time("ground station silent")
    real_disarm = recorded.text_time("Disarming motors")
    sim_disarm = simulated.text_time("Disarming motors")
    assert 5.0 <= real_disarm - silent + 0.1 and real_disarm - silent <= 5.3  # what the firmware did
    assert sim_disarm == pytest.approx(real_disarm, abs=0.3)
    assert simulated.text_time("MYGCS: heartbeat lost") == pytest.approx(recorded.text_time("MYGCS: heartbeat lost"), abs=0.3)


def test_descent_under_the_same_manual_control_is_of_the_same_order(recorded: Trace, simulated: Trace) -> None:
    start, end = event_time("descend"), event_time("neutral")
    real = recorded.depth_at(end) - recorded.depth_at(start)
    sim = simulated.depth_at(end) - simulated.depth_at(start)
    assert real == pytest.approx(2.9, abs=0.3)  # the README's figure: the recording is what we think
    assert 0.5 < sim / real < 2.0


def test_holds_behave_alike(recorded: Trace, simulated: Trace) -> None:
    hold, yaw, fwd, stab = (event_time(p) for p in ("ALT_HOLD", "yaw right", "forward", "STABILIZE"))
    for trace in (recorded, simulated):  # ALT_HOLD keeps depth through the turn and the run forward
        assert abs(trace.depth_at(stab) - trace.depth_at(hold + 1.0)) < 0.15
    real_turn = (recorded.heading_at(fwd) - recorded.heading_at(yaw)) % 360.0
    sim_turn = (simulated.heading_at(fwd) - simulated.heading_at(yaw)) % 360.0
    assert 0.5 < sim_turn / real_turn < 2.0
