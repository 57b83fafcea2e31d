"""The batch benchmark runs and reports every figure (no timing is asserted)."""

from __future__ import annotations

import math

import station.bench.batch as bench


def test_batch_bench_rows(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    loop, plant = bench._closed_loop_rate, bench._plant_rate
    # a few ticks and small batches exercise the code path; the figures are printed, never asserted
    monkeypatch.setattr(bench, "_closed_loop_rate", lambda n, ticks, settings: loop(min(n, 20), 5, settings))
    monkeypatch.setattr(bench, "_plant_rate", lambda n, ticks, settings: plant(20, 5, settings))
    rows = bench.run(quick=True)
    names = [r.name for r in rows]
    assert names[:3] == [
        "closed loop, 1 vehicle (6dof)",
        "closed loop, 100 vehicles (6dof)",
        "closed loop, 1,000 vehicles (6dof)",
    ]
    assert any(n.startswith("plant alone") for n in names)
    assert names[-1].startswith("Monte Carlo 1,000 x 60 s")
    assert all(r.section == "batch" and math.isfinite(r.value) and r.value > 0 for r in rows)
    assert "target" in rows[2].note and "x the 1-vehicle rate" in rows[1].note
