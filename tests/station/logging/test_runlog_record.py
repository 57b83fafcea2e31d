"""RunLog.log_record: one fixed-layout record per tick, expanded into messages on the writer thread."""

from __future__ import annotations

from pathlib import Path

from station.logging.reader import read_run
from station.logging.writer import RunLog

SCHEMA = {"title": "test.Value", "type": "object", "properties": {"x": {"type": "number"}}}


def test_a_record_becomes_its_messages_in_order(tmp_path: Path) -> None:
    path = tmp_path / "r.mcap"
    with RunLog(path) as log:
        a, b = log.add_channel("/a", SCHEMA), log.add_channel("/b", SCHEMA)

        def expand(record):  # type: ignore[no-untyped-def]
            t, x = record
            return [(a, t, {"x": x}), (b, t, {"x": 2 * x}), (log.tf_handle, t, ((x, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0),
                                                                                "world", "base_link"))]

        for k in range(5):
            assert log.log_record(expand, (k * 1000, float(k)), 3)
    run = read_run(path)
    assert [m["x"] for _, m in run.messages["/a"]] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert [m["x"] for _, m in run.messages["/b"]] == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert len(run.messages["/tf"]) == 5 and log.written == 15 and log.errors == 0


def test_a_bad_record_is_counted_and_the_log_goes_on(tmp_path: Path) -> None:
    with RunLog(tmp_path / "r.mcap") as log:
        a = log.add_channel("/a", SCHEMA)
        log.log_record(lambda r: [(a, 0, {"x": 1 / r})], 0, 1)  # ZeroDivisionError on the writer thread
        log.log_record(lambda r: [(a, 1, {"x": r})], 2.0, 1)
    assert log.errors == 1 and log.written == 1 and "ZeroDivisionError" in (log.last_error or "")


def test_a_refused_record_counts_all_its_messages_as_dropped(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "r.mcap", queue_size=1)  # not started: nothing drains the queue
    a = log.add_channel("/a", SCHEMA)  # the channel's control item takes the one slot
    assert not log.log_record(lambda r: [(a, 0, {"x": r})], 1.0, 13)
    assert log.dropped == 13
    log.close()
