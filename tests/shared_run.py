"""Expensive fixture data made once per test run, shared by the pytest-xdist workers.

``made_once(tmp_path_factory, name, make)``: the folder ``name`` under the run's common
temporary directory, filled by ``make(folder)`` in the first worker that asks; the others wait
on a file lock (bounded by the test timeout) and read what it made. Without xdist it is just a
folder of the session's temporary directory.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Callable
from pathlib import Path

import pytest


def made_once(tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[Path], None]) -> Path:
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # popen-gwN's parent: one per run, common to the workers
    folder = base / f"shared-{name}"
    done = base / f"shared-{name}.done"
    with open(base / f"shared-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not done.exists():
                folder.mkdir(exist_ok=True)
                make(folder)
                done.write_text("ok")
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return folder
