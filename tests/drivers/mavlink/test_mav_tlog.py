"""Real ArduSub traffic (dive.tlog, ArduSub SITL) through the driver's receive path.

Each recorded frame goes, as its own datagram, through ``MavlinkLink.receive_datagram``, the
code the receive thread runs, stamped with its recorded receive time (s from the first frame)
as the station clock. Checkpoints come from dive.events.txt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
from pymavlink import mavutil

from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.store import VehicleStatus
from drivers.messages import Measurement


@dataclass
class Replay:
    link: MavlinkLink
    at: dict[float, tuple[Measurement, VehicleStatus]]
    last: dict[str, object]  # the last decoded message of each type, by pymavlink itself
    reference: dict[float, dict[str, object]]


CHECKPOINTS = (4.9, 7.9, 9.5, 11.0, 17.0, 20.0, 21.5, 27.0, 29.0, 33.0, 34.5, 37.0, 42.0, 43.0, 47.0)


def replay(path, **settings: object) -> Replay:
    link = MavlinkLink(MavlinkSettings(**settings), now=lambda: 0.0)
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    pending = list(CHECKPOINTS)
    at: dict[float, tuple[Measurement, VehicleStatus]] = {}
    reference: dict[float, dict[str, object]] = {}
    last: dict[str, object] = {}
    t0 = None
    while (msg := conn.recv_match()) is not None:
        t0 = msg._timestamp if t0 is None else t0
        t = msg._timestamp - t0
        while pending and t >= pending[0]:
            at[pending[0]] = (link.store.measurement(), link.store.status())
            reference[pending[0]] = dict(last)
            pending.pop(0)
        accepted = link.receive_datagram(bytes(msg.get_msgbuf()), None, t)
        assert accepted == (1 if link.settings.target_system == 1 else 0)
        last[msg.get_type()] = msg
    return Replay(link, at, last, reference)


@pytest.fixture(scope="module")
def dive(dive_tlog) -> Replay:
    return replay(dive_tlog)


def test_every_recorded_frame_is_accepted(dive: Replay) -> None:
    counters = dive.link.counter_snapshot()
    assert counters["rx_frames"] == counters["rx_datagrams"] == 6445
    assert counters["rx_dropped"] == 0
    assert not any(k.startswith("rx_bad") or k in ("rx_truncated", "rx_unknown_id") for k in counters)


def test_depth_heading_and_yaw_rate_are_the_recorded_values(dive: Replay) -> None:
    for t, (m, _) in dive.at.items():
        ref = dive.reference[t]
        if "GLOBAL_POSITION_INT" not in ref:
            continue
        assert m.depth_m == pytest.approx(-ref["GLOBAL_POSITION_INT"].relative_alt / 1000.0)
        att = ref["ATTITUDE"]
        assert m.heading_rad == pytest.approx(att.yaw) and -math.pi < m.heading_rad <= math.pi
        assert m.yaw_rate_rad_s == pytest.approx(att.yawspeed)
        assert (m.roll_rad, m.pitch_rad) == pytest.approx((att.roll, att.pitch))
        assert t - m.attitude_time_s < 0.2 and t - m.depth_time_s < 0.5  # ages from the receive times


def test_what_the_dive_did(dive: Replay) -> None:
    at = {t: m for t, (m, _) in dive.at.items()}
    # descent: MANUAL_CONTROL z=200 from 11.05 s to 17.07 s took it down about 2.9 m
    assert at[17.0].depth_m - at[11.0].depth_m == pytest.approx(2.9, abs=0.3)
    # ALT_HOLD from 20.07 s held depth through the turn and the run forward
    assert abs(at[33.0].depth_m - at[21.5].depth_m) < 0.1
    # yaw right at r=500 from 25.08 s: turning to starboard, about 0.55 rad/s
    assert at[27.0].yaw_rate_rad_s == pytest.approx(0.55, abs=0.15)
    turned = math.degrees((at[29.0].heading_rad - at[21.5].heading_rad) % (2 * math.pi))
    assert 90.0 < turned < 130.0
    # after the failsafe disarm (42.26 s) the positively buoyant vehicle rises
    assert at[47.0].depth_m < at[42.0].depth_m - 0.2


def test_armed_state_and_mode_follow_the_events(dive: Replay) -> None:
    def state(t: float) -> tuple[bool, str]:
        m, status = dive.at[t]
        assert m.armed == status.armed and m.mode == status.mode
        return m.armed, m.mode

    assert state(7.9) == (False, "MANUAL")  # arm requested at 8.02 s
    assert state(9.5) == (True, "MANUAL")
    assert state(20.0) == (True, "MANUAL")  # ALT_HOLD at 20.07 s
    assert state(21.5) == (True, "ALT_HOLD")
    assert state(33.0) == (True, "ALT_HOLD")  # STABILIZE at 33.12 s
    assert state(34.5) == (True, "STABILIZE")
    assert state(42.0) == (True, "STABILIZE")  # silent from 37.13 s: GCS failsafe at 42.26 s
    assert state(43.0) == (False, "STABILIZE")
    assert dive.at[43.0][1].system_status == 5  # MAV_STATE_CRITICAL: the failsafe is active


def test_statustext_events_and_battery(dive: Replay) -> None:
    events = dive.link.store.drain_events()
    texts = [text for _, _, text in events]
    assert "Arming motors" in texts and texts.count("Disarming motors") == 1
    lost = next(t for t, _, text in events if text == "MYGCS: heartbeat lost")
    disarmed = next(t for t, _, text in events if text == "Disarming motors")
    assert 42.0 < lost <= disarmed < 42.5
    levels = {text: level for _, level, text in events}
    assert levels["MYGCS: heartbeat lost"] == "warning" and levels["Arming motors"] == "info"
    assert dive.link.store.drain_events() == []  # drained
    status = dive.at[43.0][1]
    assert 11.5 < status.battery_v < 12.7
    assert len(status.servo_us) == 16 and status.servo_us[:8] == (1500,) * 8  # disarmed: neutral


def test_other_depth_sources_agree(dive_tlog, dive: Replay) -> None:
    hud = replay(dive_tlog, depth_source="vfr_hud")
    assert hud.at[33.0][0].depth_m == pytest.approx(-hud.reference[33.0]["VFR_HUD"].alt)
    assert hud.at[33.0][0].depth_m == pytest.approx(dive.at[33.0][0].depth_m, abs=0.05)
    baro = replay(dive_tlog, depth_source="scaled_pressure2", fluid_density_kg_m3=997.0)
    descent = baro.at[17.0][0].depth_m - baro.at[11.0][0].depth_m
    assert descent == pytest.approx(dive.at[17.0][0].depth_m - dive.at[11.0][0].depth_m, rel=0.2)


def test_wrong_target_system_ignores_the_whole_recording(dive_tlog) -> None:
    other = replay(dive_tlog, target_system=2)
    assert math.isnan(other.at[47.0][0].depth_m) and not other.at[47.0][0].armed
    assert other.link.counter_snapshot()["rx_other_system"] == 6445
