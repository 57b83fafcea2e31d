"""/vehicle/measurement carries the heading's own age (``heading_age_s``, from
Measurement.heading_time_s, which the sensor checks judge the heading on) beside the attitude's
(``attitude_age_s``: the older of the heading's and the yaw rate's arrivals on CAN), so that a
heading decision on a vehicle whose yaw rate comes in a slower frame can be read off the log.
A driver that gives the heading no time of its own (NaN: one message carries the attitude) logs
the attitude's age."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from station.logging.reader import read_run


def _run(tmp_path: Path, change=None):
    from station.config.station import load_station
    from station.runtime import build_station

    resolved = load_station("sim", mission="paper_yaw", controller="fsmc")
    st = build_station(resolved, lockstep=True, log_path=tmp_path / "run.mcap")
    if change is not None:
        read = st.loop.driver.read
        st.loop.driver.read = lambda now_s: change(read(now_s))
    st.loop.arm()
    st.loop.run(0.2)
    st.close()
    return [m for _, m in read_run(tmp_path / "run.mcap").messages["/vehicle/measurement"]]


def test_the_heading_age_is_its_own_times(tmp_path: Path):
    # the yaw rate's frame 0.07 s older than the heading's: the attitude's age is the older
    rows = _run(tmp_path, lambda m: dataclasses.replace(m, heading_time_s=m.attitude_time_s,
                                                       attitude_time_s=m.attitude_time_s - 0.07))
    seen = [m for m in rows if m["heading_age_s"] is not None]  # null (never) before the first sample
    assert len(seen) > 5
    assert all(m["attitude_age_s"] == pytest.approx(m["heading_age_s"] + 0.07) for m in seen)


def test_without_a_heading_time_it_is_the_attitudes_age(tmp_path: Path):
    rows = _run(tmp_path, lambda m: dataclasses.replace(m, heading_time_s=float("nan")))
    assert rows and all(m["heading_age_s"] == m["attitude_age_s"] for m in rows)
