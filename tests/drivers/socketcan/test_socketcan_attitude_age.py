"""Roll and pitch in their own CAN frame count in the attitude's age: when that frame stops
coming, the attitude goes stale (and the station's staleness failsafe sees it) instead of the
last roll and pitch being held with the heading frame's fresh time."""

from __future__ import annotations

import math

import cantools
import pytest

from drivers.socketcan.measure import MeasurementReader
from drivers.socketcan.settings import SocketCanSettings
from drivers.socketcan.store import Latest

DBC = """VERSION ""
BS_:
BU_: TOP ROV
BO_ 16 SETPOINTS: 4 TOP
 SG_ Left : 0|16@1- (1,0) [-1000|1000] "" ROV
 SG_ Right : 16|16@1- (1,0) [-1000|1000] "" ROV
BO_ 17 BEAT: 1 TOP
 SG_ State : 0|8@1+ (1,0) [0|255] "" ROV
BO_ 18 ARMREQ: 2 TOP
 SG_ Req : 0|1@1+ (1,0) [0|1] "" ROV
 SG_ Tok : 8|8@1+ (1,0) [0|255] "" ROV
BO_ 19 ARMACK: 3 ROV
 SG_ On : 0|1@1+ (1,0) [0|1] "" TOP
 SG_ Res : 1|7@1+ (1,0) [0|127] "" TOP
 SG_ Tok : 8|8@1+ (1,0) [0|255] "" TOP
BO_ 32 NAV: 4 ROV
 SG_ DepthCm : 0|16@1+ (1,0) [0|30000] "cm" TOP
 SG_ HeadingDeg : 16|16@1+ (0.01,0) [0|359.99] "deg" TOP
BO_ 35 TILT: 4 ROV
 SG_ RollDeg : 0|16@1- (0.01,0) [-180|180] "deg" TOP
 SG_ PitchDeg : 16|16@1- (0.01,0) [-90|90] "deg" TOP
BO_ 33 STAT: 2 ROV
 SG_ On : 0|1@1+ (1,0) [0|1] "" TOP
"""


def _reader(tmp_path, *, tilt: bool) -> MeasurementReader:
    path = tmp_path / "tilt.dbc"
    path.write_text(DBC)
    settings = SocketCanSettings(
        interface="virtual", dbc=str(path),
        measurement={"depth_m": "NAV.DepthCm", "heading_rad": "NAV.HeadingDeg",
                     "roll_rad": "TILT.RollDeg" if tilt else None, "pitch_rad": "TILT.PitchDeg" if tilt else None,
                     "yaw_rate_rad_s": None, "dvl_velocity_m_s": None, "dvl_valid": None, "dvl_fom_m_s": None,
                     "altitude_m": None, "altitude_valid": None},
        status={"message": "STAT", "armed": "STAT.On", "battery_v": None, "faults": {}, "armed_faults": {}},
        commands={"thrusters": ["SETPOINTS.Left", "SETPOINTS.Right"], "heartbeat_state": "BEAT.State",
                  "arm_request": "ARMREQ.Req", "arm_token": "ARMREQ.Tok", "ack_token": "ARMACK.Tok",
                  "ack_armed": "ARMACK.On", "ack_result": "ARMACK.Res"},
    )
    return MeasurementReader(cantools.database.load_file(str(path)), settings)


def _nav(t: float) -> Latest:
    return Latest(t, {"DepthCm": 150.0, "HeadingDeg": 90.0}, 1)


def test_a_tilt_frame_that_stops_makes_the_attitude_stale(tmp_path):
    reader = _reader(tmp_path, tilt=True)
    tilt = Latest(10.0, {"RollDeg": 5.0, "PitchDeg": -3.0}, 1)
    fresh = reader.measurement({"NAV": _nav(10.0), "TILT": tilt})
    assert fresh.attitude_time_s == 10.0
    assert fresh.roll_rad == pytest.approx(math.radians(5.0))
    # two seconds on: the heading frame still arrives, the tilt frame has not since t = 10 s
    later = reader.measurement({"NAV": _nav(12.0), "TILT": tilt})
    assert later.heading_time_s == 12.0  # the heading is judged on its own frame
    assert later.attitude_time_s == 10.0  # before: 12.0, the held roll and pitch never aged
    assert later.ages_s(12.0)[1] == pytest.approx(2.0)


def test_a_mapped_tilt_frame_never_seen_leaves_the_attitude_unknown(tmp_path):
    reader = _reader(tmp_path, tilt=True)
    m = reader.measurement({"NAV": _nav(10.0)})
    assert math.isnan(m.attitude_time_s)  # before: 10.0 with roll and pitch silently 0
    assert m.ages_s(10.0)[1] == math.inf


def test_without_a_tilt_mapping_the_heading_frame_alone_times_the_attitude(tmp_path):
    reader = _reader(tmp_path, tilt=False)
    m = reader.measurement({"NAV": _nav(10.0)})
    assert m.attitude_time_s == 10.0
    assert m.roll_rad == 0.0 and m.pitch_rad == 0.0
