"""A log the disk cannot take (docs/safety.md, "Logging, processes, inputs"), on real errors, not
mocks: /dev/full (ENOSPC at the first write) and a file-size limit (RLIMIT_FSIZE: EFBIG once the
file reaches it, as a small filesystem filling up would give ENOSPC).

- full at the start: the run does not start, nothing is armed, exit 1 naming the path and errno;
- full during the run: writing stops at the first error (one error, not one per message), control
  goes on to the end, thrust ends neutral, exit 1 naming the path and errno; arming afterwards is
  refused (the pre-arm check names the log)."""

from __future__ import annotations

import os
import queue
import resource
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from drivers.messages import ThrusterCommands
from station.config.station import load_station
from station.logging.writer import LogWriteError, RunLog
from station.loop import Request
from station.runtime import build_station
from station.safety import SafetyState

EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")
DEV_FULL = Path("/dev/full")
needs_dev_full = pytest.mark.skipif(not DEV_FULL.exists(), reason="no /dev/full on this system")


def limited(max_bytes: int):
    """preexec_fn: the child may write no file larger than ``max_bytes`` (EFBIG beyond)."""
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (max_bytes, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))
    return apply


def rov(*args: str, preexec=None, timeout: float = 180) -> subprocess.CompletedProcess[str]:
    return subprocess.run([EXE, *args], capture_output=True, text=True, timeout=timeout, preexec_fn=preexec)


@needs_dev_full
@pytest.mark.parametrize("command", [
    ["sim", "--mission", "paper_yaw", "--duration", "3", "--no-progress"],
    ["run", "--config", "sim", "--arm", "--duration", "3", "--no-panel"],
    ["motor-test", "--config", "sim", "--seconds", "0.2", "--pause", "0.1", "--settle", "0", "--yes"],
])
def test_a_full_disk_at_the_start_refuses_to_start_and_arms_nothing(command):
    out = rov(*command, "--out", str(DEV_FULL))
    assert out.returncode == 1, (out.stdout, out.stderr)
    assert ("rov-station: error: could not start: cannot write the run log: /dev/full: No space left on device "
            "(errno 28, ENOSPC); nothing was armed") in out.stderr
    assert "Traceback" not in out.stderr and "ticks" not in out.stdout
    assert stat.S_ISCHR(os.stat(DEV_FULL).st_mode)  # the device is still there: never removed as "a log"


def test_a_disk_that_fills_during_the_run_stops_the_log_once_and_control_goes_on(tmp_path):
    log = tmp_path / "run.mcap"
    limit = 96 * 1024
    out = rov("sim", "--mission", "paper_yaw", "--duration", "20", "--no-progress", "--out", str(log),
              preexec=limited(limit))
    assert out.returncode == 1, (out.stdout, out.stderr)
    assert "ticks 1000," in out.stdout  # every tick ran: control never waits for the log
    errors = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(errors) == 1, errors  # one message, not one per message that could not be written
    assert errors[0].startswith(f"rov-station: error: log {log}: writing stopped at the first write error: {log}: "
                                "File too large (errno 27, EFBIG)")
    assert "error logging message" not in out.stderr and "Traceback" not in out.stderr
    assert 0 < log.stat().st_size <= limit  # what was written before the error is kept
    rescued = tmp_path / "rescued.mcap"  # whole chunks before the error, if any (they are flushed on wall time)
    out = rov("recover", str(log), str(rescued))
    assert out.returncode in (0, 2) and "Traceback" not in out.stderr, out.stderr
    assert rescued.exists() == (out.returncode == 0)


def test_in_the_loop_a_full_disk_is_one_event_control_goes_on_and_thrust_ends_neutral(tmp_path):
    """The station in lockstep with its log under a 64 kB file-size limit (this process only,
    restored afterwards): the operator's feed gets one event naming the path and errno, every
    tick runs armed, the last command into the driver is neutral, and a new arm is refused."""
    resolved = load_station("sim", mission="paper_yaw")
    log = tmp_path / "run.mcap"
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, hard))
    try:
        st = build_station(resolved, lockstep=True, log_path=log, driver_overrides={"start_depth_m": 1.0})
        loop = st.loop
        feed = loop.feed.subscribe()
        sent: list[ThrusterCommands] = []
        inner_write = loop.driver.write

        def spy(commands: ThrusterCommands) -> None:
            sent.append(commands)
            inner_write(commands)

        loop.driver.write = spy  # type: ignore[method-assign]
        try:
            loop.run(1.0)
            loop.arm()
            loop.start_mission(resolved.mission)
            states = []
            loop.run(30.0, on_tick=lambda r: states.append(r.safety_state))
            assert st.log is not None and st.log.fatal_error is not None
            assert SafetyState.FAILSAFE not in states and SafetyState.DISARMED not in states[5:]  # flown on
            loop.request(Request("disarm"))
            loop.run(0.1)
            ticket = loop.arm()
            loop.run(resolved.config.safety.arm_wait_s + 0.5)  # the pre-arm check waits, then refuses
        finally:
            st.close()
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    texts = []
    while True:
        try:
            texts.append(feed.get_nowait().text)
        except queue.Empty:
            break
    told = [t for t in texts if t.startswith("log: ")]
    assert told == [f"log: {log}: File too large (errno 27, EFBIG); writing stopped, control goes on"], told
    assert not any(c.is_neutral for c in sent[60:1000])  # thrust went out after the failure
    assert sent[-1].is_neutral  # and the last command is neutral
    assert ticket.outcome is not None and ticket.outcome.status == "refused"
    assert "the run log cannot be written" in ticket.outcome.text and "EFBIG" in ticket.outcome.text
    assert st.log.errors == 1


@needs_dev_full
def test_the_run_log_itself_refuses_a_full_disk_at_start_and_keeps_the_device():
    with pytest.raises(LogWriteError) as err:
        RunLog(DEV_FULL, overwrite=True).start()
    assert err.value.errno == 28 and "/dev/full: No space left on device (errno 28, ENOSPC)" in str(err.value)
    assert stat.S_ISCHR(os.stat(DEV_FULL).st_mode)
