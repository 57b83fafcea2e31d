"""Benchmarks of the simulator (docs/design.md section 7). Prints figures, never asserts.

- one vehicle, one physics step (RK4 at the default 5 ms, thrusters, sensors), p50 and p99,
  6-DOF and 4-DOF; baseline in the same run: the same RK4 step on the matrix-form reference
  :func:`sim.rigid_body.derivative` (numpy on 6-element arrays), reported as a ratio;
- one vehicle, plant alone at 50 Hz control (set commands, step 20 ms, poll the sensors):
  real-time factor at physics steps of 5 ms (SimVehicle's default), 10 ms (the sim
  driver's default) and 20 ms (one RK4 step per tick). The target (docs/design.md section 7), >= 500x real
  time, is for the whole station with control and logging, so the plant has to leave
  room for those;
- batch: vehicle-steps (physics steps) per second at 1, 100 and 1,000 vehicles, 6-DOF and
  4-DOF, against one SimVehicle stepped in a loop in the same run (ratio). Target >= 1e6
  for 1,000 vehicles.

Runnable as ``python -m station.bench.sim [--quick]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sim.batch import BatchPlant, perturbed
from sim.integrate import rk4_step
from sim.rigid_body import RigidBody, derivative
from sim.vehicle import PlantModel, SimVehicle
from station.bench import BenchRow, print_table
from station.config.vehicle import load_vehicle
from vehicle.params import VehicleParams

SECTION = "sim"
VEHICLE = "bluerov2_heavy"
CONTROL_DT_S = 0.02  # 50 Hz
PHYSICS_DT_S = 0.005


def _commands(k: int, n: int) -> np.ndarray:
    """A varying, realistic command pattern so the lag and the curve do work every step."""
    return 0.5 * np.sin(0.03 * k + np.arange(n))


def single_step_costs(params: VehicleParams, model: PlantModel, steps: int) -> np.ndarray:
    """Wall time (us) of each SimVehicle.step(physics_dt) call."""
    vehicle = SimVehicle(params, model=model, physics_dt_s=PHYSICS_DT_S, initial_eta=[0, 0, 2.0, 0, 0, 0])
    costs = np.empty(steps)
    clock = time.perf_counter_ns
    for k in range(steps):
        if k % 4 == 0:
            vehicle.set_commands(_commands(k, params.n_thrusters))
        t0 = clock()
        vehicle.step(PHYSICS_DT_S)
        costs[k] = (clock() - t0) * 1e-3
        if k % 4 == 3:
            vehicle.poll_sensors()
    return costs


def reference_step_us(params: VehicleParams, steps: int) -> float:
    """Mean wall time (us) of one RK4 step on the matrix-form numpy reference, one vehicle."""
    body = RigidBody.from_params(params)
    tau = params.allocation_array() @ np.full(params.n_thrusters, 5.0)
    y = np.zeros(12)
    y[2] = 2.0

    def f(_t: float, s: np.ndarray) -> np.ndarray:
        eta_dot, nu_dot = derivative(body, s[:6], s[6:], tau)
        return np.concatenate((eta_dot, nu_dot))

    t0 = time.perf_counter()
    for _ in range(steps):
        y = rk4_step(f, 0.0, y, PHYSICS_DT_S)
    return (time.perf_counter() - t0) / steps * 1e6


def real_time_factor(params: VehicleParams, model: PlantModel, physics_dt_s: float, ticks: int) -> float:
    vehicle = SimVehicle(params, model=model, physics_dt_s=physics_dt_s, initial_eta=[0, 0, 2.0, 0, 0, 0])
    n = params.n_thrusters
    commands = [_commands(k, n) for k in range(ticks)]
    t0 = time.perf_counter()
    for k in range(ticks):
        vehicle.set_commands(commands[k])
        vehicle.step(CONTROL_DT_S)
        vehicle.poll_sensors()
    return ticks * CONTROL_DT_S / (time.perf_counter() - t0)


def batch_rate(params: VehicleParams, model: PlantModel, size: int, ticks: int) -> float:
    """Vehicle-steps (physics steps) per second of a BatchPlant of ``size`` perturbed vehicles."""
    rng = np.random.default_rng(0)
    plant = BatchPlant(
        [perturbed(params, rng, 0.2) for _ in range(size)],
        model=model,
        physics_dt_s=PHYSICS_DT_S,
        initial_eta=[0, 0, 2.0, 0, 0, 0],
    )
    substeps = round(CONTROL_DT_S / PHYSICS_DT_S)
    commands = np.tile(_commands(0, params.n_thrusters), (size, 1))
    plant.set_commands(commands)
    plant.step(CONTROL_DT_S)  # warm the caches
    t0 = time.perf_counter()
    for k in range(ticks):
        plant.set_commands(np.roll(commands, k, axis=1))
        plant.step(CONTROL_DT_S)
    return size * substeps * ticks / (time.perf_counter() - t0)


def run(quick: bool = False) -> list[BenchRow]:
    params = load_vehicle(VEHICLE).to_params()
    rows: list[BenchRow] = []
    steps = 2_000 if quick else 20_000
    reference_us = reference_step_us(params, steps // 10)
    single_rate: dict[str, float] = {}
    models: tuple[PlantModel, ...] = ("6dof", "4dof")
    for model in models:
        costs = single_step_costs(params, model, steps)
        p50, p99 = np.percentile(costs, [50, 99])
        single_rate[model] = 1e6 / costs.mean()
        rows.append(
            BenchRow(
                SECTION,
                f"one vehicle physics step p50 ({model})",
                p50,
                "us",
                "RK4 5 ms + thrusters + sensors",
            )
        )
        note = (
            f"matrix-form numpy reference {reference_us:.0f} us: {reference_us / p50:.1f}x faster"
            if model == "6dof"
            else ""
        )
        rows.append(BenchRow(SECTION, f"one vehicle physics step p99 ({model})", p99, "us", note))
    ticks = 500 if quick else 5_000
    for model in models:
        for physics_dt in (PHYSICS_DT_S, 0.01, 0.02):
            rtf = real_time_factor(params, model, physics_dt, ticks)
            rows.append(
                BenchRow(
                    SECTION,
                    f"plant alone at 50 Hz, physics {physics_dt * 1e3:.0f} ms ({model})",
                    rtf,
                    "x real time",
                    "station target >= 500x includes control and logging",
                )
            )
    for model in models:
        for size in (1, 100, 1_000):
            batch_ticks = max(5, (20 if quick else 200) // max(1, size // 100))
            rate = batch_rate(params, model, size, batch_ticks)
            ratio = rate / single_rate[model]
            note = f"{ratio:.1f}x one SimVehicle in a loop"
            if size == 1_000:
                note += "; target >= 1e6"
            rows.append(BenchRow(SECTION, f"batch {size} vehicles ({model})", rate, "vehicle-steps/s", note))
    return rows


if __name__ == "__main__":
    print_table(run(quick="--quick" in sys.argv[1:]), title="simulator benchmarks")
