"""Issue 11: the Wu 2018 Heavy lost ~90 degrees of heading on paper_northbound in the 6-DOF
plant. Cause: the Munk moment -(E_v - E_u) u v (7.2 kg of added-mass difference), which the
paper's decoupled model leaves out; the nominal model now carries it (station.control.model)."""

from __future__ import annotations

import numpy as np
import pytest

import station.review.batch as batch_mod
from station.config.controller import load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.control.model import nominal_model
from station.review.batch import BatchSettings, nominal_case, run_batch
from station.review.evaluate import tracking_error


def _worst_heading_deg(monkeypatch: pytest.MonkeyPatch, coriolis: bool) -> float:
    monkeypatch.setattr(batch_mod, "nominal_model", lambda p: nominal_model(p, coriolis=coriolis))
    wu = load_vehicle("bluerov2_heavy_wu2018").to_params()
    settings = BatchSettings.from_station("sim")
    result = run_batch(load_mission("paper_northbound"), load_controller("smc"), [nominal_case(wu, seed=1)], settings, duration_s=14.0)
    e = tracking_error(result.reference.position, result.position.astype(float))
    return float(np.degrees(np.abs(e[:, 0, 3]).max()))


def test_munk_moment_in_the_model_keeps_the_heading(monkeypatch: pytest.MonkeyPatch) -> None:
    assert _worst_heading_deg(monkeypatch, coriolis=False) > 45.0  # the fault, reproduced
    assert _worst_heading_deg(monkeypatch, coriolis=True) < 15.0
