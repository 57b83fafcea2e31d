"""Done-when 2 of issue 12: the recorded ArduSub dive (tests/data/ardusub-sitl/dive.tlog)
through the MAVLink telemetry log importer: read, and then refused with reasons that name
what is missing or does not fit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from station.config.vehicle import load_vehicle
from station.identify.data import IdentDataError
from station.identify.tlog import from_tlog

from .test_cli import rov

DIVE = Path(__file__).resolve().parents[1] / "data" / "ardusub-sitl" / "dive.tlog"
NAMES = [t.name for t in load_vehicle("bluerov2_heavy").thrusters]


def test_dive_is_read_on_its_own_clock():
    log = from_tlog(DIVE, NAMES)
    assert log.n_thrusters == 8
    assert len(log.commands) > 300 and len(log.attitude) > 700 and len(log.depth) > 300
    assert len(log.dvl) == 0 and any("no body velocity" in n for n in log.notes)
    # the descent: about 2.9 m in 6 s (README), commands away from neutral while armed
    assert np.nanmax(log.depth.values) == pytest.approx(3.3, abs=0.3)
    assert np.abs(log.commands.values).max() > 0.1
    assert np.all(np.diff(log.commands.t_s) > 0)


def test_dive_is_refused_naming_what_is_missing(tmp_path):
    out = tmp_path / "G.toml"
    res = rov("identify", str(DIVE), "--vehicle", "bluerov2_heavy", "--out", str(out))
    assert res.returncode == 1, res.stderr
    assert not out.exists()
    assert "not written" in res.stderr
    assert "surge: no body velocity" in res.stderr and "sway: no body velocity" in res.stderr
    assert "heave:" in res.stderr and "yaw:" in res.stderr


def test_a_log_without_motor_outputs_is_refused(tmp_path):
    from pymavlink.dialects.v20 import ardupilotmega as mav

    path = tmp_path / "no_servo.tlog"
    link = mav.MAVLink(None, srcSystem=1, srcComponent=1)
    with path.open("wb") as f:
        for i in range(5):
            msg = link.manual_control_encode(1, 0, 0, 500, 0, 0)
            f.write(int((1.7e9 + i) * 1e6).to_bytes(8, "big") + msg.pack(link))
    with pytest.raises(IdentDataError, match="no SERVO_OUTPUT_RAW.*MANUAL_CONTROL is only the pilot's request"):
        from_tlog(path, NAMES)


def test_a_file_that_is_not_a_tlog_is_refused(tmp_path):
    path = tmp_path / "junk.tlog"
    path.write_bytes(b"\x00" * 64)
    with pytest.raises(IdentDataError, match="junk.tlog"):
        from_tlog(path, NAMES)
