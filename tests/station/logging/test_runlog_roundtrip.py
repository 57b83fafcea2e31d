"""RunLog -> MCAP file -> read_run, on both backends."""

from __future__ import annotations

import contextlib
import functools
import math
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader

from station.logging import RunLog, RunLogError, read_run, recover
from station.logging.schemas import TOPICS, VIEWER_TOPICS, errors
from station.logging.writer import EVENT_RESERVE

Messages = Callable[[int], dict[str, dict[str, Any]]]
BACKENDS = ["sdk", "mcap"]
T0_NS = 1_700_000_000_000_000_000


def _write_short_run(path: Path, backend: str, sample: Messages, ticks: int = 40) -> RunLog:
    log = RunLog(path, backend=backend)
    with log:
        handles = {
            topic: log.add_channel(topic, schema)
            for topic, schema in TOPICS.items()
            if topic not in ("/tf", "/events")
        }
        log.add_metadata("run", {"vehicle": "bluerov2_heavy", "rate_hz": "50"})
        log.add_attachment("station.toml", "application/toml", b"rate_hz = 50\n", T0_NS)
        log.log_event(T0_NS, "info", "run started")
        for i in range(ticks):
            t = T0_NS + i * 20_000_000
            for topic, msg in sample(i).items():
                assert log.log(handles[topic], t, msg)
            log.log_tf(t, (0.1 * i, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0))
        log.log_event(T0_NS + ticks * 20_000_000, "warning", "failsafe: depth NaN")
    return log


@pytest.mark.parametrize("backend", BACKENDS)
def test_short_run_reads_back_complete_and_valid(tmp_path: Path, backend: str, sample: Messages) -> None:
    path = tmp_path / "run.mcap"
    log = _write_short_run(path, backend, sample)
    n_topics = len(sample(0))
    assert (log.written, log.dropped, log.errors, log.queued) == (40 * (n_topics + 1) + 2, 0, 0, 0)

    run = read_run(path)
    assert set(run.messages) == set(TOPICS)
    for topic, rows in run.messages.items():
        info = run.channels[topic]
        assert (info.message_encoding, info.schema_encoding) == ("json", "jsonschema")
        assert info.schema_name == TOPICS[topic]["title"]
        assert info.schema == VIEWER_TOPICS[topic]  # the viewer-safe form goes into the file
        times = [t for t, _ in rows]
        assert times == sorted(times) and len(set(times)) == len(times), topic
        for _, msg in rows:
            assert errors(topic, msg) == []
    assert len(run.messages["/vehicle/state"]) == 40
    assert len(run.messages["/tf"]) == 40
    assert [m["message"] for _, m in run.messages["/events"]] == ["run started", "failsafe: depth NaN"]
    assert run.metadata["run"] == {"vehicle": "bluerov2_heavy", "rate_hz": "50"}
    att = run.attachment("station.toml")
    assert (att.media_type, att.data, att.log_time_ns) == ("application/toml", b"rate_hz = 50\n", T0_NS)


@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_and_inf_are_null_in_the_file(tmp_path: Path, backend: str, sample: Messages) -> None:
    path = tmp_path / "run.mcap"
    _write_short_run(path, backend, sample, ticks=2)
    run = read_run(path)
    meas = run.messages["/vehicle/measurement"][0][1]
    assert meas["altitude_m"] is None and meas["dvl_age_s"] is None and meas["depth_m"] == 1.0
    assert run.messages["/control/axes"][0][1]["surge"]["u"] is None
    with path.open("rb") as f:
        raw = b"".join(m.data for _, _, m in make_reader(f).iter_messages())
    assert b"NaN" not in raw.replace(b"depth NaN", b"") and b"Infinity" not in raw


def test_series_gives_float_arrays_with_nan_for_null(tmp_path: Path, sample: Messages) -> None:
    path = tmp_path / "run.mcap"
    _write_short_run(path, "sdk", sample, ticks=5)
    run = read_run(path)
    t, depth_d = run.series("/control/reference", "depth.x_d")
    assert depth_d.tolist() == [2.0] * 5
    assert np.diff(t) == pytest.approx([0.02] * 4)
    _, cmd = run.series("/thrusters", "thrusters[3].command")
    assert cmd == pytest.approx([0.3] * 5)
    _, alt = run.series("/vehicle/measurement", "altitude_m")
    assert np.isnan(alt).all()
    with pytest.raises(KeyError, match="/nope"):
        run.series("/nope", "x")


def test_numpy_values_encode_on_the_writer_thread(tmp_path: Path) -> None:
    path = tmp_path / "np.mcap"
    with RunLog(path) as log:
        h = log.add_channel("/np", {"title": "test.Np", "type": "object"})
        log.log(
            h,
            1,
            {"f": np.float32(0.25), "i": np.int64(3), "b": np.bool_(False), "a": np.array([1.0, np.nan])},
        )
    assert read_run(path).messages["/np"] == [(1, {"f": 0.25, "i": 3, "b": False, "a": [1.0, None]})]


def test_full_queue_drops_and_counts_without_blocking(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "full.mcap", queue_size=10)
    h = log.add_channel("/x", {"title": "test.X", "type": "object"})
    # not started: nothing drains, so the queue fills (channel records ride outside the bound)
    results = [log.log(h, i, {"i": i}) for i in range(25)]
    queued_messages = results.count(True)
    assert results[queued_messages:] == [False] * (25 - queued_messages)
    assert log.dropped == 25 - queued_messages and log.queued == 10
    # an event still fits in the reserve above the bound, a tf does not
    assert log.log_event(0, "error", "failsafe") is True
    assert log.log_tf(0, (0, 0, 0), (0, 0, 0, 1)) is False
    log.start()
    log.close()
    run = read_run(tmp_path / "full.mcap")
    assert [m["i"] for _, m in run.messages["/x"]] == list(range(queued_messages))
    assert [m["message"] for _, m in run.messages["/events"]] == ["failsafe"]
    assert EVENT_RESERVE > 0


def test_slow_writer_thread_makes_log_drop_not_wait(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "slow.mcap", queue_size=5)
    h = log.add_channel("/x", {"title": "test.X", "type": "object"})
    log.start()
    release = threading.Event()
    entered = threading.Event()

    def stall(backend: object) -> None:
        entered.set()
        release.wait()

    log._control(stall)  # test hook: park the writer thread inside a control item
    assert entered.wait(5.0)
    outcomes = [log.log(h, i, {"i": i}) for i in range(50)]
    assert outcomes.count(True) == 5 and log.dropped == 45
    release.set()
    log.close()
    assert [m["i"] for _, m in read_run(log.path).messages["/x"]] == [0, 1, 2, 3, 4]


def test_close_is_idempotent_and_log_after_close_is_refused(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "c.mcap").start()
    h = log.add_channel("/x", {"title": "test.X", "type": "object"})
    assert log.log(h, 5, {"a": 1})
    log.close()
    size = log.path.stat().st_size
    log.close()
    assert log.path.stat().st_size == size
    assert log.log(h, 6, {"a": 2}) is False and log.dropped == 1
    with pytest.raises(RuntimeError, match="closed"):
        log.add_channel("/y", {"title": "test.Y", "type": "object"})
    with pytest.raises(RuntimeError, match="closed"):
        log.start()
    assert len(read_run(log.path).messages["/x"]) == 1


def test_close_without_start_still_writes_the_file(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "nostart.mcap")
    h = log.add_channel("/x", {"title": "test.X", "type": "object"})
    log.log(h, 1, {"a": 1})
    log.close()
    assert read_run(log.path).messages["/x"] == [(1, {"a": 1})]


def test_close_from_a_signal_handler_path(tmp_path: Path) -> None:
    """close() may run while the interrupted code is between log() calls: no lock to deadlock on."""
    import signal

    log = RunLog(tmp_path / "sig.mcap").start()
    h = log.add_channel("/x", {"title": "test.X", "type": "object"})
    previous = signal.signal(signal.SIGUSR1, lambda *_: log.close())
    try:
        for i in range(100):
            log.log(h, i, {"i": i})
            if i == 50:
                signal.raise_signal(signal.SIGUSR1)
    finally:
        signal.signal(signal.SIGUSR1, previous)
    assert [m["i"] for _, m in read_run(log.path).messages["/x"]] == list(range(51))
    assert log.dropped == 49


def test_bad_messages_are_counted_not_fatal(tmp_path: Path) -> None:
    with RunLog(tmp_path / "bad.mcap") as log:
        h = log.add_channel("/x", {"title": "test.X", "type": "object"})
        log.log(h, 1, {"ok": 1})
        log.log(h, 2, {"bad": object()})
        log.log(99, 3, {"ok": 2})
        log.log(h, 4, {"ok": 3})
        log.log_tf(5, (math.nan, 0.0, 0.0), (0, 0, 0, 1))
    assert log.errors == 3 and log.written == 2
    assert "/tf" in (log.last_error or "")
    assert [m for _, m in read_run(log.path).messages["/x"]] == [{"ok": 1}, {"ok": 3}]


def test_decreasing_log_time_is_counted(tmp_path: Path) -> None:
    with RunLog(tmp_path / "ooo.mcap") as log:
        h = log.add_channel("/x", {"title": "test.X", "type": "object"})
        for t in (10, 20, 15, 30):
            log.log(h, t, {"t": t})
    assert log.out_of_order == 1 and log.written == 4


def test_existing_file_is_refused_unless_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    path.write_bytes(b"old")
    for backend in BACKENDS:
        with pytest.raises(FileExistsError, match=r"run\.mcap.*overwrite=True"):
            RunLog(path, backend=backend).start()
    with RunLog(path, overwrite=True):
        pass
    run = read_run(path)
    assert run.on("/tf") == [] and run.on("/events") == []


def test_parent_folders_are_created(tmp_path: Path) -> None:
    with RunLog(tmp_path / "runs" / "2024" / "a.mcap") as log:
        pass
    assert log.path.exists()


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"queue_size": 0}, "queue_size = 0"),
        ({"flush_interval_s": math.nan}, "flush_interval_s = nan"),
        ({"backend": "rosbag"}, "backend = 'rosbag': expected one of sdk, mcap"),
        ({"compression": "gzip"}, "compression = 'gzip'"),
        ({"chunk_size": 10}, "chunk_size = 10"),
    ],
)
def test_bad_settings_are_named(tmp_path: Path, kwargs: dict[str, Any], needle: str) -> None:
    with pytest.raises(ValueError, match=needle.replace("(", r"\(")):
        RunLog(tmp_path / "x.mcap", **kwargs)


def test_bad_channels_metadata_and_attachments(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "x.mcap")
    with pytest.raises(ValueError, match="already registered"):
        log.add_channel("/tf", {"title": "t", "type": "object"})
    with pytest.raises(ValueError, match=r"type.*object"):
        log.add_channel("/a", {"title": "t", "type": "array"})
    with pytest.raises(ValueError, match="non-empty"):
        log.add_channel("", {"title": "t", "type": "object"})
    with pytest.raises(TypeError, match="strings"):
        log.add_metadata("run", {"rate_hz": 50})  # type: ignore[dict-item]
    with pytest.raises(TypeError, match="bytes"):
        log.add_attachment("a.toml", "text/plain", "text", 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="event level"):
        log.log_event(0, "loud", "x")
    log.close()


def test_reading_a_truncated_or_foreign_file_is_a_clear_error(tmp_path: Path, sample: Messages) -> None:
    path = tmp_path / "run.mcap"
    _write_short_run(path, "sdk", sample, ticks=3)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[:-40])
    with pytest.raises(RunLogError, match=r"cut\.mcap.*recover"):
        read_run(cut)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(RunLogError, match=r"junk\.mcap"):
        recover(junk, tmp_path / "out.mcap")
    with pytest.raises(RunLogError, match="different output"):
        recover(path, path)


@pytest.mark.parametrize("backend", BACKENDS)
def test_recover_of_a_complete_file_keeps_everything(tmp_path: Path, backend: str, sample: Messages) -> None:
    path = tmp_path / "run.mcap"
    _write_short_run(path, backend, sample, ticks=10)
    out = tmp_path / "recovered.mcap"
    n = recover(path, out)
    original, copy = read_run(path), read_run(out)
    assert n == sum(len(rows) for rows in original.messages.values())
    assert copy.messages == original.messages
    assert copy.metadata == original.metadata
    assert copy.attachments == original.attachments


@pytest.mark.parametrize("backend", BACKENDS)
def test_recover_of_a_cut_file_keeps_the_flushed_chunks(tmp_path: Path, backend: str) -> None:
    path = tmp_path / "run.mcap"
    log = RunLog(path, backend=backend, chunk_size=4096).start()
    h = log.add_channel("/x", {"title": "test.X", "type": "object"})
    for i in range(2000):
        log.log(h, i, {"i": i, "pad": "x" * 40})
    log.close()
    data = path.read_bytes()
    for fraction in (0.3, 0.7):
        cut = tmp_path / f"cut{fraction}.mcap"
        cut.write_bytes(data[: int(len(data) * fraction)])
        out = tmp_path / f"out{fraction}.mcap"
        n = recover(cut, out)
        got = [m["i"] for _, m in read_run(out).messages["/x"]]
        assert got == list(range(n))  # a prefix, nothing invented, nothing reordered
        assert 0 < n < 2000


def test_recover_of_a_file_killed_before_its_first_chunk(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    with RunLog(path) as log:
        log.log_event(1, "info", "x")
    data = path.read_bytes()
    header_end = 8 + 9 + int.from_bytes(data[9:17], "little")  # magic, opcode + length, body
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:header_end] + b"\x06" + b"\xff" * 8)  # the SDK's unfinished-chunk placeholder
    out = tmp_path / "out.mcap"
    assert recover(cut, out) == 0
    assert read_run(out).messages == {}


@functools.cache
def _sample_file() -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.mcap"
        with RunLog(path, chunk_size=2048) as log:
            h = log.add_channel("/x", {"title": "test.X", "type": "object"})
            log.add_metadata("run", {"a": "b"})
            for i in range(300):
                log.log(h, i, {"i": i, "v": 0.5 * i})
            log.add_attachment("a.txt", "text/plain", b"abc", 5)
        return path.read_bytes()


@settings(max_examples=40, deadline=None)
@given(
    cut=st.floats(0.0, 1.0), flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=4)
)
def test_damaged_files_never_crash_the_reader_or_recover(cut: float, flips: list[tuple[float, int]]) -> None:
    """Bytes on disk are untrusted: a cut or damaged file gives RunLogError or a recovered file."""
    sample = _sample_file()
    data = bytearray(sample[: int(len(sample) * cut)])
    for where, value in flips:
        if data:
            data[min(len(data) - 1, int(where * len(data)))] = value
    with tempfile.TemporaryDirectory() as tmp:
        damaged, out = Path(tmp) / "damaged.mcap", Path(tmp) / "out.mcap"
        damaged.write_bytes(bytes(data))
        with contextlib.suppress(RunLogError):
            read_run(damaged)
        try:
            n = recover(damaged, out)
        except RunLogError:
            return
        assert n >= 0
        read_run(out)  # what recover writes is always a complete file
