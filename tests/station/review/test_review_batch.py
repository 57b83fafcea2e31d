"""The vectorised Monte Carlo runner: a vehicle gives the same run alone or in a batch."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import station.review.batch as batch_mod
from station.config.controller import load_controller
from station.config.mission import load_mission
from station.config.vehicle import load_vehicle
from station.control import AxisOutput
from station.review.batch import (
    BatchSettings,
    VehicleCase,
    monte_carlo_cases,
    nominal_case,
    run_batch,
)

DURATION_S = 7.0  # covers the north step at 5 s


@pytest.fixture(scope="module")
def vehicle():  # type: ignore[no-untyped-def]
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.fixture(scope="module")
def mission():  # type: ignore[no-untyped-def]
    return load_mission("paper_northbound")


SETTINGS = BatchSettings(plant="4dof", physics_dt_s=0.01)


@pytest.mark.parametrize("kind", ["fsmc", "pid"])
def test_one_vehicle_alone_equals_its_row_in_a_batch(vehicle, mission, kind: str) -> None:  # type: ignore[no-untyped-def]
    cases = monte_carlo_cases(vehicle, 3, perturb=0.3, current_m_s=0.2, seed=11)
    config = load_controller(kind)
    together = run_batch(mission, config, cases, SETTINGS, nominal=vehicle, duration_s=DURATION_S)
    alone = run_batch(mission, config, [cases[1]], SETTINGS, nominal=vehicle, duration_s=DURATION_S)
    assert together.size == 3 and alone.size == 1
    for name in ("position", "estimate", "s", "k", "force", "commands"):
        np.testing.assert_allclose(getattr(alone, name)[:, 0], getattr(together, name)[:, 1], rtol=1e-5, atol=1e-6, err_msg=name)
    np.testing.assert_array_equal(alone.saturated[:, 0], together.saturated[:, 1])
    # the rows really differ (different vehicles, currents and noise), so the check has teeth
    assert np.abs(together.position[:, 0] - together.position[:, 1]).max() > 1e-4
    # and the vehicle moved north after the step
    assert together.position[-1, 1, 0] > 0.3


def test_monte_carlo_cases_are_reproducible_and_bounded(vehicle) -> None:  # type: ignore[no-untyped-def]
    a = monte_carlo_cases(vehicle, 50, perturb=0.3, current_m_s=0.2, seed=4)
    b = monte_carlo_cases(vehicle, 50, perturb=0.3, current_m_s=0.2, seed=4)
    c = monte_carlo_cases(vehicle, 50, perturb=0.3, current_m_s=0.2, seed=5)
    assert a == b
    assert a != c
    ratio = np.array([case.params.mass_kg / vehicle.mass_kg for case in a])
    assert ratio.min() >= 0.7 and ratio.max() <= 1.3 and ratio.std() > 0.05
    damping = np.array(
        [
            np.divide(
                case.params.quadratic_damping,
                vehicle.quadratic_damping,
                out=np.ones(6),
                where=np.asarray(vehicle.quadratic_damping) != 0,
            )
            for case in a
        ]
    )
    assert damping.min() >= 0.7 - 1e-12 and damping.max() <= 1.3 + 1e-12
    speeds = np.array([math.hypot(*case.current_ned_m_s[:2]) for case in a])
    assert speeds.max() <= 0.2 and speeds.max() > 0.1
    assert len({case.noise_seed for case in a}) == 50
    with pytest.raises(ValueError, match="runs = 0"):
        monte_carlo_cases(vehicle, 0, perturb=0.3, current_m_s=0.0, seed=0)


def test_per_row_controllers_equal_separate_batches(vehicle, mission) -> None:  # type: ignore[no-untyped-def]
    case = nominal_case(vehicle, seed=3)
    fsmc, smc = load_controller("fsmc"), load_controller("smc")
    mixed = run_batch(mission, [fsmc, smc], [case, case], SETTINGS, duration_s=DURATION_S)
    for row, config in enumerate((fsmc, smc)):
        single = run_batch(mission, config, [case], SETTINGS, duration_s=DURATION_S)
        np.testing.assert_allclose(mixed.force[:, row], single.force[:, 0], rtol=1e-5, atol=1e-6)
    assert not np.allclose(mixed.k[:, 0], mixed.k[:, 1])
    with pytest.raises(ValueError, match="one per vehicle"):
        run_batch(mission, [fsmc, smc], [case, case, case], SETTINGS, duration_s=1.0)
    blocks = run_batch(mission, [fsmc, smc], [case, case, case, case], SETTINGS, duration_s=DURATION_S)
    np.testing.assert_allclose(blocks.force[:, 1], mixed.force[:, 0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(blocks.force[:, 2], mixed.force[:, 1], rtol=1e-5, atol=1e-6)


def test_non_finite_output_latches_neutral_and_counts_a_failsafe(vehicle, mission, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    real = batch_mod.make_controller

    class PoisonRow:
        def __init__(self, inner: object) -> None:
            self.inner = inner
            self.ticks = 0

        def update(self, state, ref, dt_s):  # type: ignore[no-untyped-def]
            out = self.inner.update(state, ref, dt_s)  # type: ignore[attr-defined]
            self.ticks += 1
            force = out.force.copy()
            if self.ticks == 20:
                force[1, 2] = np.nan
            return dataclasses.replace(out, force=force) if isinstance(out, AxisOutput) else out

    monkeypatch.setattr(batch_mod, "make_controller", lambda c, m: PoisonRow(real(c, m)))
    cases = [nominal_case(vehicle, seed=1), nominal_case(vehicle, seed=2)]
    result = run_batch(mission, load_controller("smc"), cases, SETTINGS, duration_s=2.0)
    np.testing.assert_array_equal(result.failsafe_events, [0.0, 1.0])
    assert np.all(result.force[19:, 1] == 0.0) and np.all(result.commands[19:, 1] == 0.0)
    assert np.any(result.force[19:, 0] != 0.0)


def test_signals_judge_true_position(vehicle, mission) -> None:  # type: ignore[no-untyped-def]
    result = run_batch(mission, load_controller("fsmc"), [VehicleCase(vehicle)], SETTINGS, duration_s=1.0)
    sig = result.signals()
    assert sig.position is result.position
    assert sig.reference.shape == (50, 4)
    assert result.t_s[1] - result.t_s[0] == pytest.approx(0.02)


def test_measurement_latency_delays_what_the_controller_sees_per_row(vehicle, mission) -> None:  # type: ignore[no-untyped-def]
    config = load_controller("fsmc")
    base = nominal_case(vehicle)
    late = dataclasses.replace(base, latency_s=0.1)  # 5 ticks at 50 Hz
    both = run_batch(mission, config, [base, late], SETTINGS, nominal=vehicle, duration_s=DURATION_S)
    alone = run_batch(mission, config, [base], SETTINGS, nominal=vehicle, duration_s=DURATION_S)
    # the row without latency is untouched by its neighbour's
    np.testing.assert_allclose(both.position[:, 0], alone.position[:, 0], rtol=1e-6, atol=1e-7)
    # the late row is flown on a 5-tick-old estimate, so it moves differently after the step
    assert np.abs(both.position[:, 1, 0] - both.position[:, 0, 0]).max() > 1e-3


def test_measurement_delay_line() -> None:
    delay = batch_mod.MeasurementDelay([0.0, 0.04, 1.0], rate_hz=50.0)  # 0, 2 and 50 ticks
    seen = [delay(k, np.full((3, 1), float(k)))[0][:, 0] for k in range(6)]
    np.testing.assert_array_equal(seen[5], [5.0, 3.0, 0.0])
    np.testing.assert_array_equal(seen[1], [1.0, 0.0, 0.0])
    x = np.ones((3, 2))
    assert batch_mod.MeasurementDelay([0.0, 0.0, 0.0], 50.0)(0, x)[0] is x
    with pytest.raises(ValueError, match="latency"):
        batch_mod.MeasurementDelay([-0.1], 50.0)


def test_the_allocator_treats_each_row_alone_to_the_last_bit(vehicle) -> None:  # type: ignore[no-untyped-def]
    """A feasible wrench gets the same thrusts whether or not another row of its batch
    saturates, and whatever the batch's size (before: one saturated row sent every row down
    the group-by-group path, and a BLAS product's last bit depended on the shape)."""
    from station.runtime import thruster_chain

    _, allocator = thruster_chain(vehicle)
    tau = np.random.default_rng(3).normal(size=(37, 6)) * 5.0
    tau[::4] *= 100.0  # every fourth wrench beyond the thrusters
    together = allocator.allocate(tau)
    assert together.scale.min() < 1.0 and together.scale.max() == 1.0  # both kinds in the batch
    for i in range(tau.shape[0]):
        alone = allocator.allocate(tau[i : i + 1])
        for name in ("thrust_n", "achieved", "saturated", "scale"):
            assert np.array_equal(getattr(alone, name)[0], getattr(together, name)[i]), (i, name)



def test_the_batch_plant_steps_each_vehicle_alone_to_the_last_bit(vehicle) -> None:  # type: ignore[no-untyped-def]
    """sim.batch.BatchPlant under random commands: any slice of the vehicles, flown as its own
    batch, ends in the same float64 state as in the whole batch (before: the BLAS product of
    thrust and allocation matrix gave the last row of a batch other bits)."""
    from sim.batch import BatchPlant
    from station.review.ensemble import EnsembleSpread, ensemble_cases

    cases = ensemble_cases(vehicle, 40, EnsembleSpread(), seed=1)
    commands = np.random.default_rng(12).uniform(-0.6, 0.6, (100, 40, vehicle.n_thrusters))

    def fly(rows: list[int]) -> np.ndarray:
        chosen = [cases[i] for i in rows]
        plant = BatchPlant(
            [c.params for c in chosen],
            currents_ned_m_s=np.array([c.current_ned_m_s for c in chosen]),
            physics_dt_s=0.01,
            model="6dof",
            initial_eta=np.array([0.0, 0.0, 1.0, 0.05, -0.05, 0.3]),
        )
        for k in range(commands.shape[0]):
            plant.set_commands(commands[k, rows])
            plant.step(0.02)
        return np.concatenate((plant.eta, plant.nu), axis=-1)

    whole = fly(list(range(40)))
    assert np.abs(whole[:, 0] - whole[0, 0]).max() > 1e-3  # the vehicles really differ
    for a, b in ((0, 7), (1, 12), (25, 36), (30, 31), (39, 40)):
        assert np.array_equal(fly(list(range(a, b))), whole[a:b]), (a, b)
