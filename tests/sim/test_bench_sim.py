"""The simulator benchmark's building blocks measure what they claim (figures are not asserted)."""

from __future__ import annotations

import numpy as np

from station.bench import BenchRow
from station.bench.sim import batch_rate, real_time_factor, reference_step_us, single_step_costs
from vehicle.params import VehicleParams


def test_building_blocks_return_positive_figures(heavy: VehicleParams) -> None:
    costs = single_step_costs(heavy, "6dof", 40)
    assert costs.shape == (40,) and np.all(costs > 0)
    assert reference_step_us(heavy, 5) > 0
    assert real_time_factor(heavy, "4dof", 0.01, 10) > 0
    assert batch_rate(heavy, "4dof", 3, 2) > 0


def test_run_reports_every_figure_with_its_unit(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import station.bench.sim as bench

    monkeypatch.setattr(bench, "single_step_costs", lambda p, m, steps: np.full(steps, 20.0))
    monkeypatch.setattr(bench, "reference_step_us", lambda p, steps: 400.0)
    monkeypatch.setattr(bench, "real_time_factor", lambda p, m, dt, ticks: 300.0)
    monkeypatch.setattr(bench, "batch_rate", lambda p, m, size, ticks: 1e4 * size)
    rows = bench.run(quick=True)
    assert all(isinstance(r, BenchRow) and r.section == "sim" for r in rows)
    names = {r.name: r for r in rows}
    assert names["one vehicle physics step p50 (6dof)"].value == 20.0
    assert "20.0x faster" in names["one vehicle physics step p99 (6dof)"].note
    assert names["batch 1000 vehicles (4dof)"].unit == "vehicle-steps/s"
    assert "200.0x one SimVehicle" in names["batch 1000 vehicles (6dof)"].note  # 1e7 / (1e6 / 20 us)
    assert len(rows) == 4 + 6 + 6
