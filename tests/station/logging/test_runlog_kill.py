"""A writer process killed with SIGKILL loses at most about a second of its log."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from station.logging import RunLogError, read_run, recover

RATE_HZ = 1000
KILL_AFTER = 2000  # messages, about 2 s at 1 kHz

CHILD = r"""
import sys, time
from station.logging import RunLog

path, backend = sys.argv[1], sys.argv[2]
log = RunLog(path, backend=backend, flush_interval_s=0.5).start()
h = log.add_channel("/x", {"title": "test.X", "type": "object"})
period_s = 1.0 / RATE_HZ
t0 = time.monotonic()
i = 0
while True:
    msg = {"i": i, "depth_m": 1.2345678, "heading_rad": 0.5, "pad": "x" * 120}
    log.log(h, 1_000_000_000 + i * 1_000_000, msg)
    i += 1
    if i % 10 == 0:
        print(i, flush=True)
    delay = t0 + i * period_s - time.monotonic()
    if delay > 0:
        time.sleep(delay)
""".replace("RATE_HZ", str(RATE_HZ))


@pytest.mark.integration
@pytest.mark.timeout(60)
@pytest.mark.parametrize("backend", ["sdk", "mcap"])
def test_sigkill_after_two_seconds_keeps_all_but_the_last_second(tmp_path: Path, backend: str) -> None:
    path = tmp_path / "killed.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), backend],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    logged = 0
    try:
        assert child.stdout is not None
        for line in child.stdout:  # the child reports its count; no sleeping here
            logged = int(line)
            if logged >= KILL_AFTER:
                break
    finally:
        os.kill(child.pid, signal.SIGKILL)
        _, err = child.communicate()
    assert logged >= KILL_AFTER, f"child stopped early: {err}"

    with pytest.raises(RunLogError):
        read_run(path)  # no summary, no footer: a killed file is not readable as is
    out = tmp_path / "recovered.mcap"
    n = recover(path, out)
    got = [m["i"] for _, m in read_run(out).messages["/x"]]
    assert got == list(range(n))  # the recovered part is the complete beginning of the run
    print(f"{backend}: logged {logged}, recovered {n}")
    assert logged - RATE_HZ <= n <= logged + 50, f"logged {logged}, recovered {n}"
