"""RunLog(synchronous=True): no writer thread, the producer writes with pump() (a lockstep run:
station/runtime.py); the same file contents, flushed on the same interval, the same disk-full
handling (tests/station/test_disk_full.py flies lockstep, hence this mode)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

from station.config.station import load_station
from station.logging.reader import read_run, recover
from station.logging.writer import DRAIN_BATCH, RunLog
from station.runtime import build_station

SCHEMA = {"title": "test.Value", "type": "object", "properties": {"x": {"type": "number"}}}


def _fill(log: RunLog, n: int, pump: bool) -> None:
    a = log.add_channel("/a", SCHEMA)

    def expand(record):  # type: ignore[no-untyped-def]
        t, x = record
        return [(a, t, {"x": x}), (log.tf_handle, t, ((x, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "world", "base_link"))]

    for k in range(n):
        log.log_record(expand, (k * 1000, float(k)), 2)
        log.log(a, k * 1000 + 1, {"x": -float(k)})
        if k % 7 == 0:
            log.log_event(k * 1000 + 2, "info", f"event {k}")
        if pump:
            log.pump()


def test_the_same_messages_as_the_threaded_log_and_no_thread(tmp_path: Path) -> None:
    before = set(threading.enumerate())
    with RunLog(tmp_path / "sync.mcap", synchronous=True) as log:
        assert set(threading.enumerate()) == before  # no writer thread
        _fill(log, 200, pump=True)
        assert len(log._queue) < DRAIN_BATCH + 4  # written as it goes, a batch at a time
    with RunLog(tmp_path / "thread.mcap") as threaded:
        _fill(threaded, 200, pump=True)  # pump does nothing on a threaded log
    sync, thread = read_run(tmp_path / "sync.mcap"), read_run(tmp_path / "thread.mcap")
    assert sync.messages == thread.messages
    assert log.written == threaded.written == 200 * 3 + 29 and log.errors == threaded.errors == 0


def test_pump_flushes_on_the_interval_so_a_killed_run_keeps_its_chunks(tmp_path: Path) -> None:
    path = tmp_path / "open.mcap"
    log = RunLog(path, synchronous=True, flush_interval_s=0.05).start()
    try:
        _fill(log, 100, pump=True)
        time.sleep(0.06)
        log.pump()  # the interval has passed: what is queued is written and the chunk finished
        n = recover(path, tmp_path / "rescued.mcap")  # the file as a SIGKILL would leave it
        assert n == 100 * 3 + 15
    finally:
        log.close()


def test_not_with_a_mirror(tmp_path: Path) -> None:
    class Mirror:
        def add_channel(self, topic, schema):  # type: ignore[no-untyped-def]
            return 0

        def write(self, channel, log_time_ns, data):  # type: ignore[no-untyped-def]
            pass

    with pytest.raises(ValueError, match="synchronous"):
        RunLog(tmp_path / "m.mcap", synchronous=True, mirror=Mirror())


def test_a_lockstep_station_writes_its_log_itself_and_real_time_has_a_writer_process(tmp_path: Path) -> None:
    resolved = load_station("sim", mission="paper_yaw")
    for lockstep in (True, False):
        st = build_station(resolved, lockstep=lockstep, log_path=tmp_path / f"{lockstep}.mcap")
        try:
            assert st.log is not None
            assert st.log._synchronous and st.log._thread is None
            assert st.log._process is not lockstep
            st.loop.run(0.5)
        finally:
            st.close()
        run = read_run(tmp_path / f"{lockstep}.mcap")
        assert len(run.messages["/loop"]) >= (25 if lockstep else 10)

