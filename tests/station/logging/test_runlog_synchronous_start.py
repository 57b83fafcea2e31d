"""RunLog(synchronous=True).start() twice (start(), then ``with log:``) is one start, as for the
threaded log: the second call neither re-opens the file (FileExistsError, the run log marked
failed and never finished) nor, with overwrite, truncates it and leaks the first handle."""

from __future__ import annotations

from pathlib import Path

import pytest

from station.logging.reader import read_run
from station.logging.writer import RunLog

SCHEMA = {"title": "test.Value", "type": "object", "properties": {"x": {"type": "number"}}}


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_second_start_of_a_synchronous_log_is_a_no_op(tmp_path: Path, overwrite: bool) -> None:
    path = tmp_path / "twice.mcap"
    log = RunLog(path, synchronous=True, overwrite=overwrite).start()
    backend = log._backend
    a = log.add_channel("/a", SCHEMA)
    log.log(a, 1, {"x": 1.0})
    with log:  # __enter__ starts it again
        assert log._backend is backend
        log.log(a, 2, {"x": 2.0})
        log.pump()
    run = read_run(path)  # complete: summary and footer written
    assert [m["x"] for _, m in run.messages["/a"]] == [1.0, 2.0]
