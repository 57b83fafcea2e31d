"""Logs flown in the simulator by a vehicle the fitter is not told about (issue 12).

The hidden vehicle: the shipped bluerov2_heavy with damping x0.6, added mass x1.3 and
weight minus buoyancy of the other sign (1 N buoyant instead of 1 N heavy). The station
flies configs/missions/identify.toml with a PID without model feed-forward (it does not
cancel the file's drag, so it stays stable on a vehicle unlike the file; see docs/identify.md),
frozen in excitation_pid.toml so that re-tuning the shipped gains does not move the logs.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sim.params import VehicleParams
from station.config.vehicle import load_vehicle
from station.identify.record import record_sim_log
from station.logging.reader import read_run
from tests.shared_run import made_once

EXCITATION_PID = Path(__file__).with_name("excitation_pid.toml")


def hidden_vehicle() -> VehicleParams:
    p = load_vehicle("bluerov2_heavy").to_params()
    return dataclasses.replace(
        p,
        added_mass=tuple(a * 1.3 for a in p.added_mass),
        linear_damping=tuple(d * 0.6 for d in p.linear_damping),
        quadratic_damping=tuple(d * 0.6 for d in p.quadratic_damping),
        buoyancy_n=p.weight_n + (p.weight_n - p.buoyancy_n),
    )


SPEEDS = (0.0, 0.1)


def _record(folder: Path) -> None:
    for speed in SPEEDS:
        path = folder / f"hidden_{speed:g}.mcap"
        record_sim_log(path, true_vehicle=hidden_vehicle(), controller=str(EXCITATION_PID),
                       current_ned_m_s=(0.6 * speed, 0.8 * speed, 0.0), seed=3)
        run = read_run(path, topics=("/safety", "/events"))
        states = {m["state"] for _, m in run.on("/safety")}
        # the whole mission flown: no failsafe cut the excitation short
        assert "FAILSAFE" not in states, [m.get("message") for _, m in run.on("/events")]


@pytest.fixture(scope="session")
def hidden_logs(tmp_path_factory: pytest.TempPathFactory) -> dict[float, Path]:
    """current speed (m/s) -> log of the identification mission (flown once per test run)."""
    folder = made_once(tmp_path_factory, "identify-logs", _record)
    return {speed: folder / f"hidden_{speed:g}.mcap" for speed in SPEEDS}


@pytest.fixture(scope="session")
def identified(tmp_path_factory: pytest.TempPathFactory, hidden_logs: dict[float, Path]) -> Path:
    """``rov-station identify`` of the still-water log against the shipped Heavy, in one process
    (once per test run): G.toml beside its identify.md."""
    from .test_cli import rov

    def identify(folder: Path) -> None:
        res = rov("identify", str(hidden_logs[0.0]), "--vehicle", "bluerov2_heavy", "--out", str(folder / "G.toml"))
        assert res.returncode == 0, res.stderr

    return made_once(tmp_path_factory, "identify-G", identify) / "G.toml"
