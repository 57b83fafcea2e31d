"""SimVehicle generates its fused RK4 step in the constructor, for the one current case of
the run (Current.is_still is fixed): no code generation inside the first step, which is
tick 0 of a real-time run (sim/vehicle.py)."""

from __future__ import annotations

import pytest

from sim.vehicle import SimVehicle
from station.config.vehicle import load_vehicle
from vehicle.params import CurrentParams


@pytest.fixture(scope="module")
def params():
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.mark.parametrize("current", [CurrentParams(), CurrentParams(velocity_ned_m_s=(0.2, 0.0, 0.0))])
def test_stepping_generates_nothing(params, current, monkeypatch):
    v = SimVehicle(params, current=current)

    def refuse(*_args, **_kwargs):
        raise AssertionError("fused_rk4 called while stepping")

    monkeypatch.setattr("sim.vehicle.fused_rk4", refuse)
    v.set_commands([0.3] * params.n_thrusters)
    v.step(0.02)
    v.step(0.02)
    assert v.time_s == pytest.approx(0.04)


@pytest.mark.parametrize("still", [True, False])
def test_the_one_variant_is_the_runs_current_case(params, still, monkeypatch):
    asked = []
    import sim.vehicle as sv

    real = sv.fused_rk4
    monkeypatch.setattr(sv, "fused_rk4", lambda rhs, s: asked.append(s) or real(rhs, s))
    SimVehicle(params, current=CurrentParams() if still else CurrentParams(velocity_ned_m_s=(0.2, 0.0, 0.0)))
    assert asked == [still]
