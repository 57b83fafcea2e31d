"""The run log with its writer process (RunLog(process=True), the real-time station's log):
the same file as the in-process writer, a full disk answered as before, and a station killed
with SIGKILL leaves a complete file and no child behind."""

from __future__ import annotations

import hashlib
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from station.logging import read_run
from station.logging.process_backend import ProcessBackend
from station.logging.writer import PROCESS_SEND_BYTES, LogWriteError, RunLog
from tests.waiting import wait_until

DEV_FULL = Path("/dev/full")


def _write(path: Path, **options: object) -> RunLog:
    log = RunLog(path, flush_interval_s=1000.0, **options).start()  # no flush on wall time: same bytes
    handle = log.add_channel("/x", {"title": "test.X", "type": "object"})
    log.add_metadata("run", {"a": "b"})
    log.add_attachment("c.toml", "text/x-toml", b"x = 1", 5)
    for i in range(3000):
        log.log(handle, 1000 + i, {"i": i, "nan": float("nan"), "pad": "y" * (i % 40)})
        log.log_tf(1000 + i, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0))
        log.log_event(1000 + i, "info", f"event {i}")
        log.pump()
    log.close()
    return log


def test_the_file_is_byte_for_byte_the_in_process_writers(tmp_path: Path) -> None:
    here = _write(tmp_path / "here.mcap", synchronous=True)
    there = _write(tmp_path / "there.mcap", process=True)
    assert (there.written, there.errors, there.dropped) == (here.written, here.errors, here.dropped) == (9000, 0, 0)
    digest = [hashlib.sha256((tmp_path / n).read_bytes()).hexdigest() for n in ("here.mcap", "there.mcap")]
    assert digest[0] == digest[1]
    assert [m["i"] for _, m in read_run(tmp_path / "there.mcap").messages["/x"]] == list(range(3000))


def _children(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The pids of the writer processes started from now on."""
    pids: list[int] = []
    wait_ready = ProcessBackend._wait_ready

    def spy(self: ProcessBackend) -> None:
        pids.append(self.pid)
        wait_ready(self)

    monkeypatch.setattr(ProcessBackend, "_wait_ready", spy)
    return pids


def _gone(pid: int) -> bool:
    """No such process, or only its exit status left (a zombie: PID 1 reaps it, or not, in a container)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] == "Z"


@pytest.mark.skipif(not DEV_FULL.exists(), reason="no /dev/full on this system")
def test_a_full_disk_at_the_start_is_a_log_write_error_and_the_child_is_gone(monkeypatch: pytest.MonkeyPatch) -> None:
    pids = _children(monkeypatch)
    with pytest.raises(LogWriteError) as err:
        RunLog(DEV_FULL, overwrite=True, process=True).start()
    assert err.value.errno == 28 and "/dev/full: No space left on device (errno 28, ENOSPC)" in str(err.value)
    assert len(pids) == 1 and _gone(pids[0])  # reaped: not even a zombie


def test_a_file_that_exists_is_refused_in_the_caller(tmp_path: Path) -> None:
    (tmp_path / "x.mcap").write_bytes(b"keep")
    with pytest.raises(FileExistsError, match="file exists"):
        RunLog(tmp_path / "x.mcap", process=True).start()
    assert (tmp_path / "x.mcap").read_bytes() == b"keep"


def test_a_disk_that_fills_stops_the_writing_once_and_logging_goes_on_refusing(tmp_path: Path) -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, hard))  # inherited by the child at its fork
    try:
        log = RunLog(tmp_path / "run.mcap", process=True, flush_interval_s=0.01).start()
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    handle = log.add_channel("/x", {"title": "test.X", "type": "object"})
    i = 0

    def more() -> None:
        nonlocal i
        for _ in range(50):
            log.log(handle, 1000 + i, {"i": i, "pad": "z" * 200, "r": (i * 7919) % 10007})
            i += 1
        log.pump()

    assert wait_until(lambda: log.fatal_error is not None, 30.0, every=more), "the write error never reached the station"
    assert "File too large (errno 27, EFBIG)" in log.fatal_error
    dropped = log.dropped
    assert log.log(handle, 10**12, {"i": -1}) is False and log.dropped == dropped + 1
    log.close()
    assert log.errors == 1  # one error, not one per message


STATION = r"""
import sys
from pathlib import Path
from station.config.station import load_station
from station.logging.process_backend import ProcessBackend
from station.runtime import build_station

pids = []
wait_ready = ProcessBackend._wait_ready
def spy(self):
    pids.append(self.pid)
    wait_ready(self)
ProcessBackend._wait_ready = spy

resolved = load_station("sim", mission="paper_yaw", rate_hz=200.0)
st = build_station(resolved, lockstep=False, log_path=Path(sys.argv[1]))
print("writer", pids[0], flush=True)
st.loop.run(None, on_tick=lambda r: print("tick", r.tick, flush=True) if r.tick % 20 == 0 else None)
"""


@pytest.mark.integration
@pytest.mark.timeout(60)
def test_a_station_killed_with_sigkill_leaves_a_complete_file_and_no_writer(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    station = subprocess.Popen([sys.executable, "-c", STATION, str(path)], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, cwd=Path(__file__).parents[3])
    writer = 0
    ticks = 0
    try:
        assert station.stdout is not None
        for line in station.stdout:  # no sleeping: the station says how far it is
            word, number = line.split()
            if word == "writer":
                writer = int(number)
            elif int(number) >= 200:
                ticks = int(number)
                break
    finally:
        os.kill(station.pid, signal.SIGKILL)
        _, err = station.communicate()
    assert writer and ticks, err
    assert wait_until(lambda: _gone(writer), 10.0), f"writer process {writer} outlived the station"
    run = read_run(path)  # complete as it is: summary and footer, no recover needed
    loop = [m["tick"] for _, m in run.messages["/loop"]]
    # every tick the child got (all but the last PROCESS_SEND_BYTES at most: a tick is over
    # 2 kB of JSON, so at most 16 ticks, 80 ms at 200 Hz), in order
    assert loop == sorted(set(loop)) and ticks - loop[-1] <= PROCESS_SEND_BYTES // 2000, (ticks, loop[-1])
