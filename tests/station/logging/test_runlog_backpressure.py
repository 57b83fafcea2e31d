"""wait_for_room: a producer with no deadline (lockstep) waits for the writer instead of dropping."""

from __future__ import annotations

from station.logging.reader import read_run
from station.logging.writer import RunLog

SCHEMA = {"title": "t.Msg", "type": "object", "properties": {"i": {"type": "integer"}}}


def test_a_waiting_producer_loses_nothing_and_a_hurried_one_counts_drops(tmp_path):
    waiting = RunLog(tmp_path / "wait.mcap", queue_size=64).start()
    ch = waiting.add_channel("/t", SCHEMA)
    for i in range(5000):
        assert waiting.wait_for_room()
        assert waiting.log(ch, i, {"i": i})
    waiting.close()
    assert waiting.dropped == 0
    assert [m["i"] for _, m in read_run(tmp_path / "wait.mcap").messages["/t"]] == list(range(5000))

    hurried = RunLog(tmp_path / "hurry.mcap", queue_size=64).start()
    ch = hurried.add_channel("/t", SCHEMA)
    for i in range(5000):
        hurried.log(ch, i, {"i": i})
    hurried.close()
    assert hurried.dropped > 0 and hurried.written + hurried.dropped == 5000


def test_wait_for_room_without_a_writer_thread_returns_at_once(tmp_path):
    log = RunLog(tmp_path / "never.mcap")
    assert log.wait_for_room() is False
    log.close()
