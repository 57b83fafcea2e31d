"""The logger benchmark's building blocks measure what they claim (figures are not asserted)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from station.bench.logging import burst, paced, synchronous, typical_message
from station.logging import read_run
from station.logging.encoding import encode_json


def test_typical_message_is_about_200_bytes_and_has_an_unknown() -> None:
    msg = typical_message(0)
    assert 200 <= len(encode_json(msg)) <= 320
    assert any(isinstance(v, float) and math.isnan(v) for v in msg.values())


@pytest.mark.parametrize("backend", ["sdk", "mcap"])
def test_burst_and_paced_write_every_message(tmp_path: Path, backend: str) -> None:
    b = burst(backend, tmp_path, 500)
    assert b["written"] == 500 and b["errors"] == 0 and b["msg_s"] > 0
    assert len(read_run(tmp_path / f"burst-{backend}.mcap").messages["/vehicle/state"]) == 500
    p = paced(backend, tmp_path, 0.02)
    assert p["written"] + p["dropped"] == 20 * 50
    assert 0 < p["p50_us"] <= p["p99_us"]
    assert synchronous(backend, tmp_path, 100) > 0


def test_gil_hold_writes_its_messages_and_stops_its_counting_thread(tmp_path: Path) -> None:
    import threading

    from station.bench.logging import gil_hold

    g = gil_hold("sdk", tmp_path, 2000)
    assert g["count"] >= 0 and g["max_us"] >= 0.0
    assert not any(t.name == "gil-counter" for t in threading.enumerate())
    assert len(read_run(tmp_path / "gil-sdk.mcap").messages["/vehicle/state"]) == 2000
