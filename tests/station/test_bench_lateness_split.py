"""The lateness split of the 500 Hz bench row (station/bench/loop.py::LatenessSplit) takes
apart what it says it does (figures are not asserted)."""

from __future__ import annotations

from pathlib import Path

import pytest

from station.bench.loop import LatenessSplit
from station.clock import RealClock


@pytest.mark.skipif(not Path("/proc/self/schedstat").exists(), reason="no schedstat on this kernel")
def test_each_sleep_is_split_and_a_sleep_begun_late_counts_nothing_of_its_past() -> None:
    clock = RealClock()
    split = LatenessSplit(clock)
    try:
        assert split.available
        clock.sleep_until(clock.now() + 0.001)
        clock.sleep_until(clock.now() - 0.5)  # half a second late before it began: the tick before's
    finally:
        split.close()
    assert len(split.rest_s) == 2 and all(r >= 0.0 for r in split.rest_s)
    assert split.rest_s[1] < 0.1  # not the 0.5 s that passed before the call
