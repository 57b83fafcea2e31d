"""Benchmarks of the control core (docs/design.md section 7). Prints figures, never asserts.

- one vehicle, one step: FSMC on 4 axes + 8-thruster allocation + inverse curve + PWM, p50 and
  p99 over many steps with varying states (target, docs/design.md section 7: the whole tick p99 <= 200 us);
  the controller alone beside it;
- batch: the same chain over 1,000 vehicles as one array, vehicle-steps per second
  (target >= 1e6);
- fuzzy adapter, time per evaluation, against a straightforward per-rule Python
  implementation of the same rule base measured in the same run (the baseline: scikit-fuzzy
  is not a dependency; a per-rule loop over floats is faster than scikit-fuzzy's control
  system simulation, so the ratio here understates the ratio to scikit-fuzzy). Target >= 30x.

Runnable as ``python -m station.bench.control [--quick]``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from station.allocation import Allocator
from station.bench import BenchRow, print_table
from station.config.controller import load_controller
from station.config.vehicle import load_vehicle
from station.control import make_controller, nominal_model
from station.control.fuzzy import INPUT_CENTRES, RULE_CENTRES, adapt_gain
from station.control.types import AxisReference, AxisState
from station.thruster_map import ThrusterMap

SECTION = "control"
VEHICLE = "bluerov2_heavy"


CENTRES: list[float] = INPUT_CENTRES.tolist()
TABLE: list[list[float]] = RULE_CENTRES.tolist()


def reference_adapt_gain(e_norm: float, de_norm: float) -> float:
    """The baseline: the same rule base evaluated rule by rule with Python floats."""
    centres, table = CENTRES, TABLE
    e = min(max(e_norm, -1.0), 1.0)
    de = min(max(de_norm, -1.0), 1.0)
    numerator = 0.0
    denominator = 0.0
    for i, ce in enumerate(centres):
        mu_e = max(0.0, 1.0 - abs(e - ce) / 0.5)
        for j, cde in enumerate(centres):
            weight = mu_e * max(0.0, 1.0 - abs(de - cde) / 0.5)  # product inference
            numerator += weight * table[i][j]
            denominator += weight
    return numerator / denominator  # centre average


class Chain:
    """controller -> wrench -> allocation -> thruster map -> PWM, as the loop runs it."""

    def __init__(self, controller_name: str = "fsmc") -> None:
        params = load_vehicle(VEHICLE).to_params()
        self.controller = make_controller(load_controller(controller_name), nominal_model(params))
        self.thruster_map = ThrusterMap(params.thrust_curve, [t.reversed for t in params.thrusters])
        f_min, f_max = self.thruster_map.thrust_limits()
        self.allocator = Allocator(params.allocation_array(), f_min, f_max, priority=(("z", "n"), ("x", "y")))

    def step(self, state: AxisState, ref: AxisReference, dt_s: float) -> np.ndarray:
        out = self.controller.update(state, ref, dt_s)
        force = out.force
        tau = np.zeros(force.shape[:-1] + (6,))
        tau[..., [0, 1, 2, 5]] = force
        allocation = self.allocator.allocate(tau)
        return self.thruster_map.pwm_us(self.thruster_map.normalised(allocation.thrust_n))


def _states(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[AxisState, AxisReference]:
    position = rng.normal(scale=[2.0, 2.0, 1.0, 1.5], size=shape + (4,))
    velocity = rng.normal(scale=[0.3, 0.3, 0.2, 0.5], size=shape + (4,))
    ref = AxisReference(
        rng.normal(scale=[2.0, 2.0, 1.0, 1.5], size=shape + (4,)),
        rng.normal(scale=0.1, size=shape + (4,)),
        rng.normal(scale=0.05, size=shape + (4,)),
    )
    return AxisState(position, velocity), ref


def _per_call_us(function: Callable[[int], object], count: int) -> np.ndarray:
    """Time ``function(i)`` for i in range(count), microseconds per call."""
    times = np.empty(count)
    clock = time.perf_counter_ns
    for i in range(count):
        t0 = clock()
        function(i)
        times[i] = clock() - t0
    return times / 1000.0


def _one_vehicle(rows: list[BenchRow], steps: int) -> None:
    rng = np.random.default_rng(0)
    states, refs = _states(rng, (steps,))
    for name in ("fsmc", "smc", "pid"):
        chain = Chain(name)
        per_step = [
            (AxisState(states.position[i], states.velocity[i]),
             AxisReference(refs.position[i], refs.velocity[i], refs.acceleration[i]))
            for i in range(steps)
        ]  # fmt: skip
        _per_call_us(lambda i: chain.step(*per_step[i], 0.02), min(steps, 500))  # warm up
        chain_us = _per_call_us(lambda i: chain.step(*per_step[i], 0.02), steps)
        law_us = _per_call_us(lambda i: chain.controller.update(*per_step[i], 0.02), steps)
        label = name.upper()
        note = "target (whole tick) p99 <= 200 us" if name == "fsmc" else ""
        rows.append(BenchRow(SECTION, f"{label}+alloc+map 1 vehicle p50", float(np.percentile(chain_us, 50)), "us"))
        rows.append(BenchRow(SECTION, f"{label}+alloc+map 1 vehicle p99", float(np.percentile(chain_us, 99)), "us", note))
        rows.append(BenchRow(SECTION, f"{label} law alone 1 vehicle p50", float(np.percentile(law_us, 50)), "us"))


def _batch(rows: list[BenchRow], vehicles: int, steps: int) -> None:
    rng = np.random.default_rng(1)
    chain = Chain("fsmc")
    state, ref = _states(rng, (vehicles,))
    chain.step(state, ref, 0.02)
    t0 = time.perf_counter()
    for _ in range(steps):
        chain.step(state, ref, 0.02)
    chain_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(steps):
        chain.controller.update(state, ref, 0.02)
    law_s = time.perf_counter() - t0
    rows.append(BenchRow(SECTION, f"FSMC+alloc+map batch of {vehicles}", vehicles * steps / chain_s,
                         "vehicle-steps/s", "target >= 1e6"))  # fmt: skip
    rows.append(BenchRow(SECTION, f"FSMC law alone batch of {vehicles}", vehicles * steps / law_s, "vehicle-steps/s"))


def _fuzzy(rows: list[BenchRow], evaluations: int) -> None:
    rng = np.random.default_rng(2)
    e = rng.uniform(-1.5, 1.5, size=evaluations)
    de = rng.uniform(-1.5, 1.5, size=evaluations)
    e_list, de_list = e.tolist(), de.tolist()
    t0 = time.perf_counter()
    baseline = [reference_adapt_gain(a, b) for a, b in zip(e_list, de_list, strict=True)]
    baseline_us = (time.perf_counter() - t0) / evaluations * 1e6
    agreement = float(np.max(np.abs(np.array(baseline) - adapt_gain(e, de))))

    batch = e.reshape(-1, 4)
    batch_de = de.reshape(-1, 4)
    repeats = 20
    t0 = time.perf_counter()
    for _ in range(repeats):
        adapt_gain(batch, batch_de)
    batch_us = (time.perf_counter() - t0) / (repeats * evaluations) * 1e6

    four = _per_call_us(lambda i: adapt_gain(batch[i % len(batch)], batch_de[i % len(batch)]), 5000)
    four_us = float(np.percentile(four, 50)) / 4

    rows.append(BenchRow(SECTION, "fuzzy baseline: per-rule Python", baseline_us, "us/eval",
                         f"same rule base; max |diff| to ours {agreement:.1e}"))  # fmt: skip
    rows.append(BenchRow(SECTION, f"fuzzy adapter, {evaluations} evals per call", batch_us, "us/eval"))
    rows.append(BenchRow(SECTION, "fuzzy speed-up vs baseline (batch)", baseline_us / batch_us, "x", "target >= 30x"))
    rows.append(BenchRow(SECTION, "fuzzy adapter, 4 evals per call (1 vehicle)", four_us, "us/eval"))
    rows.append(BenchRow(SECTION, "fuzzy speed-up vs baseline (1 vehicle)", baseline_us / four_us, "x"))


def run(quick: bool = False) -> list[BenchRow]:
    rows: list[BenchRow] = []
    _one_vehicle(rows, 2_000 if quick else 20_000)
    _batch(rows, 1_000, 50 if quick else 500)
    _fuzzy(rows, 4_000 if quick else 40_000)
    return rows


if __name__ == "__main__":
    print_table(run(quick="--quick" in sys.argv[1:]), title="control benchmarks")
