"""A real-time station keeps its start-up's objects out of the collector's full collections
(gc.freeze, station/runtime.py::freeze_startup) while it runs, and gives them back at close."""

from __future__ import annotations

import gc
from pathlib import Path

from station.config.station import load_station
from station.runtime import build_station


def test_a_real_time_station_freezes_its_start_up_for_the_collector_until_it_closes(tmp_path: Path) -> None:
    resolved = load_station("sim", mission="paper_yaw")
    st = build_station(resolved, lockstep=False, log_path=tmp_path / "rt.mcap")
    try:
        assert st.gc_frozen and gc.get_freeze_count() > 10_000  # the station's own objects among them
    finally:
        st.close()
    assert not st.gc_frozen and gc.get_freeze_count() == 0
    st = build_station(resolved, lockstep=True, log_path=tmp_path / "ls.mcap")
    try:
        assert not st.gc_frozen and gc.get_freeze_count() == 0  # lockstep: nothing to gain, nothing frozen
    finally:
        st.close()
