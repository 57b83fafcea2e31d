"""/vehicle/measurement carries each signal's sample time (``*_sample_s``): a heading_jump
decided on the sender's clock (station/sensor_checks.py, "Two clocks") can be replayed from
the log. Unstamped (the sim drivers: NaN) is null, as every unknown number in the log."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from station.logging.reader import read_run
from station.logging.schemas import TOPICS


def _run(tmp_path: Path, stamp=None):
    from station.config.station import load_station
    from station.runtime import build_station

    resolved = load_station("sim", mission="paper_yaw", controller="fsmc")
    st = build_station(resolved, lockstep=True, log_path=tmp_path / "run.mcap")
    if stamp is not None:  # the driver's Measurement as a stamping sender would give it
        read = st.loop.driver.read
        st.loop.driver.read = lambda now_s: dataclasses.replace(read(now_s), **stamp(now_s))
    st.loop.arm()
    st.loop.run(0.2)
    st.close()
    return [m for _, m in read_run(tmp_path / "run.mcap").messages["/vehicle/measurement"]]


def test_the_schema_names_the_sample_times():
    props = TOPICS["/vehicle/measurement"]["properties"]
    for name in ("depth_sample_s", "attitude_sample_s", "dvl_sample_s"):
        assert props[name] == {"type": ["number", "null"]}


def test_unstamped_samples_are_logged_as_null(tmp_path: Path):
    rows = _run(tmp_path)
    assert rows and all(m["attitude_sample_s"] is None and m["depth_sample_s"] is None
                        and m["dvl_sample_s"] is None for m in rows)


def test_stamped_samples_are_logged_as_sent(tmp_path: Path):
    rows = _run(tmp_path, lambda now_s: {"attitude_sample_s": 1000.0 + now_s, "depth_sample_s": 7.25})
    assert rows and all(m["depth_sample_s"] == 7.25 for m in rows)
    stamps = [m["attitude_sample_s"] for m in rows]
    assert all(s >= 1000.0 for s in stamps) and stamps == sorted(stamps) and len(set(stamps)) > 1
