"""build_station leaves nothing open when it fails after the log started: the TickLogger,
the run metadata or the ControlLoop raising closed neither the driver (thrusters not sent
neutral, a link left open) nor the log (an MCAP without its footer, a writer thread left
running). Now the driver is closed, the log finished and kept, and the error goes on."""

from __future__ import annotations

from pathlib import Path

import pytest

from drivers.sim_driver import SimDriver
from station.config.station import load_station
from station.logging.reader import read_run
from station.logging.writer import RunLog
from station.runtime import build_station


class Boom(RuntimeError):
    pass


def _raise(*_args, **_kwargs):
    raise Boom("failed on purpose")


@pytest.mark.parametrize("where", ["TickLogger", "_write_run_metadata", "ControlLoop"])
@pytest.mark.parametrize("lockstep", [True, False])
def test_a_failure_after_the_log_started_closes_the_driver_and_the_log(where, lockstep, tmp_path: Path, monkeypatch):
    closed = {"driver": 0, "log": 0}
    driver_close, log_close = SimDriver.close, RunLog.close

    def count_driver(self):
        closed["driver"] += 1
        driver_close(self)

    def count_log(self):
        closed["log"] += 1
        log_close(self)

    monkeypatch.setattr(SimDriver, "close", count_driver)
    monkeypatch.setattr(RunLog, "close", count_log)
    monkeypatch.setattr(f"station.runtime.{where}", _raise)
    path = tmp_path / "run.mcap"
    with pytest.raises(Boom):
        build_station(load_station("sim", mission="paper_yaw", controller="fsmc"), lockstep=lockstep, log_path=path)
    assert closed == {"driver": 1, "log": 1}
    assert path.is_file()
    read_run(path)  # a finished file: its summary and footer were written
