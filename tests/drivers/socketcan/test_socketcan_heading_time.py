"""The CAN heading is checked on its own frame's arrival and stamp (drivers/socketcan/measure.py,
Measurement.heading_time_s), not on the older of the heading frame's and the yaw-rate frame's.

Before, with the heading in a 50 Hz frame and the yaw rate in a 10 Hz one, both the heading's
receive time (attitude_time_s) and its sample time were the yaw-rate frame's for five heading
samples in a row: the sample clock took each repeated stamp as a stuck clock and fell back to
the receive time, which had not moved either, so a 4 deg step of a 200 deg/s turn was judged
over 0.00 s and rejected, and a burst of heading frames was judged on its receive times again.
Taking only the heading frame's stamp (and keeping the older arrival) made it worse: the clock
re-anchored onto the stuck arrival on every sample. attitude_time_s keeps the older arrival:
the attitude's age covers both frames."""

from __future__ import annotations

import math

import cantools
import pytest

from drivers.socketcan.measure import MeasurementReader
from drivers.socketcan.settings import SocketCanSettings
from drivers.socketcan.store import Latest
from station.estimator import Estimator

DBC = """VERSION ""
NS_ :
BS_:
BU_: TOP ROV
BO_ 16 SETPOINTS: 4 TOP
 SG_ Left : 0|16@1+ (1,0) [1100|1900] "us" ROV
 SG_ Right : 16|16@1+ (1,0) [1100|1900] "us" ROV
BO_ 17 BEAT: 1 TOP
 SG_ State : 0|1@1+ (1,0) [0|1] "" ROV
BO_ 18 ARMREQ: 2 TOP
 SG_ Req : 0|1@1+ (1,0) [0|1] "" ROV
 SG_ Tok : 8|8@1+ (1,0) [0|255] "" ROV
BO_ 19 ARMACK: 2 ROV
 SG_ On : 0|1@1+ (1,0) [0|1] "" TOP
 SG_ Res : 1|3@1+ (1,0) [0|7] "" TOP
 SG_ Tok : 8|8@1+ (1,0) [0|255] "" TOP
BO_ 32 NAV: 4 ROV
 SG_ DepthCm : 0|16@1+ (1,0) [0|30000] "cm" TOP
 SG_ HeadingDeg : 16|16@1+ (0.01,0) [0|359.99] "deg" TOP
BO_ 34 GYRO: 2 ROV
 SG_ YawRate : 0|16@1- (0.01,0) [-300|300] "deg/s" TOP
BO_ 33 STAT: 2 ROV
 SG_ On : 0|1@1+ (1,0) [0|1] "" TOP
"""

RATE_DEG_S = 200.0  # the turn
HEADING_DT_S, GYRO_DT_S = 0.02, 0.1  # a 50 Hz heading frame, a 10 Hz yaw-rate frame
T0, STAMP0 = 100.0, 5000.0  # the station clock's and the bus's at the first frame


@pytest.fixture
def reader(tmp_path) -> MeasurementReader:
    path = tmp_path / "gyro.dbc"
    path.write_text(DBC)
    settings = SocketCanSettings(
        interface="virtual", dbc=str(path),
        measurement={"depth_m": "NAV.DepthCm", "heading_rad": "NAV.HeadingDeg", "roll_rad": None,
                     "pitch_rad": None, "yaw_rate_rad_s": "GYRO.YawRate", "dvl_velocity_m_s": None,
                     "dvl_valid": None, "dvl_fom_m_s": None, "altitude_m": None, "altitude_valid": None},
        status={"message": "STAT", "armed": "STAT.On", "battery_v": None, "faults": {}, "armed_faults": {}},
        commands={"thrusters": ["SETPOINTS.Left", "SETPOINTS.Right"], "heartbeat_state": "BEAT.State",
                  "arm_request": "ARMREQ.Req", "arm_token": "ARMREQ.Tok", "ack_token": "ARMACK.Tok",
                  "ack_armed": "ARMACK.On", "ack_result": "ARMACK.Res"},
    )
    return MeasurementReader(cantools.database.load_file(str(path)), settings)


def _turn(reader: MeasurementReader, n: int = 300, step_at: int | None = None, late: float = 0.0):
    """A driven 200 deg/s turn, read once per heading frame: (ticks with causes, events, the
    measurements). ``step_at``: from that frame on the compass reads 90 deg more (a real jump);
    ``late``: every odd heading frame arrives that much later (s) with its stamp unchanged, so
    that it and the next one arrive ``HEADING_DT_S - late`` apart (a burst)."""
    est = Estimator()
    est.driven, est.wrench = True, (0.0, 0.0, 0.0, 0.0, 0.0, 20.0)
    caused, events, seen = 0, [], []
    for k in range(n):
        arrival = T0 + HEADING_DT_S * k + (late if k % 2 else 0.0)
        heading = RATE_DEG_S * HEADING_DT_S * k + (90.0 if step_at is not None and k >= step_at else 0.0)
        nav = Latest(arrival, {"DepthCm": 150.0, "HeadingDeg": heading % 360.0}, k + 1, STAMP0 + HEADING_DT_S * k)
        g = int(k * HEADING_DT_S / GYRO_DT_S + 1e-9)
        gyro = Latest(T0 + GYRO_DT_S * g, {"YawRate": RATE_DEG_S}, g + 1, STAMP0 + GYRO_DT_S * g)
        m = reader.measurement({"NAV": nav, "GYRO": gyro})
        seen.append(m)
        state = est.update(m, arrival)
        caused += bool(state.sensor_causes)
        events += [text for _, _, text in est.drain_events()]
    return caused, events, seen


def test_a_fast_turn_with_a_slower_yaw_rate_frame_is_not_a_heading_jump(reader):
    caused, events, _ = _turn(reader)
    assert caused == 0, events[:3]
    assert not [e for e in events if "rejected" in e], events[:3]  # before: "a step of 4 deg in 0.00 s"


def test_a_burst_of_heading_frames_is_judged_on_their_stamps(reader):
    # every odd frame 19 ms late: it and the next arrive 1 ms apart, 4 deg apart by their stamps
    caused, events, _ = _turn(reader, late=0.019)
    assert caused == 0, events[:3]
    assert not [e for e in events if "rejected" in e], events[:3]


def test_a_real_90_deg_jump_in_that_turn_is_still_rejected(reader):
    caused, events, _ = _turn(reader, step_at=150)
    assert caused > 0
    assert any(e.startswith("heading sample rejected") for e in events)
    assert not [e for e in events if " in 0.00 s" in e], events[:3]


def test_the_heading_time_is_its_own_frames_and_the_attitude_time_the_older(reader):
    _, _, seen = _turn(reader, n=10)
    for k, m in enumerate(seen):
        g = int(k * HEADING_DT_S / GYRO_DT_S + 1e-9)
        assert m.heading_time_s == T0 + HEADING_DT_S * k  # the heading frame's own arrival
        assert m.attitude_sample_s == STAMP0 + HEADING_DT_S * k  # and its own stamp
        assert m.attitude_time_s == min(m.heading_time_s, T0 + GYRO_DT_S * g)  # the age covers both frames
        assert m.yaw_rate_rad_s == pytest.approx(math.radians(RATE_DEG_S))
