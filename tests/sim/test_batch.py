"""BatchPlant: the same trajectories as SimVehicle, per-vehicle parameters, vectorised
sensor readings, and the parameter perturbation helper."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sim.batch import BatchPlant, perturbed
from sim.vehicle import SimVehicle
from vehicle.params import CurrentParams, VehicleParams


def commands_at(k: int, n: int, offset: float) -> np.ndarray:
    return 0.6 * np.sin(0.05 * k + offset + np.arange(n))


@pytest.mark.parametrize("model", ["6dof", "4dof"])
def test_batch_equals_single_vehicles(wu: VehicleParams, model: str) -> None:
    rng = np.random.default_rng(2)
    vehicles = [wu] + [perturbed(wu, rng, 0.3) for _ in range(3)]
    currents = np.array([[0.0, 0.0, 0.0], [0.2, -0.1, 0.0], [0.0, 0.3, 0.05], [-0.1, 0.0, 0.0]])
    eta0 = np.array(
        [[0, 0, 1.0, 0, 0, 3.0], [1, 2, 0.05, 0, 0, -3.0], [0, 0, 2.0, 0, 0, 0.5], [0, 0, 3.0, 0, 0, 0]]
    )
    batch = BatchPlant(vehicles, currents_ned_m_s=currents, model=model, initial_eta=eta0)
    singles = [
        SimVehicle(p, model=model, current=CurrentParams(velocity_ned_m_s=tuple(c)), initial_eta=e)
        for p, c, e in zip(vehicles, currents, eta0)
    ]
    for k in range(100):
        cmd = np.stack([commands_at(k, 8, i) for i in range(4)])
        batch.set_commands(cmd)
        batch.step(0.02)
        for i, v in enumerate(singles):
            v.set_commands(cmd[i])
            v.step(0.02)
    assert batch.time_s == pytest.approx(singles[0].time_s)
    for i, v in enumerate(singles):
        np.testing.assert_allclose(batch.eta[i], v.eta, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(batch.nu[i], v.nu, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(batch.thrust_n[i], v.thrust_n, rtol=1e-12)
    # the vehicles really differ: the same commands gave different motions
    assert np.abs(batch.eta[0] - batch.eta[2]).max() > 0.05


def test_perturbed_scales_within_the_fraction(heavy: VehicleParams) -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = perturbed(heavy, rng, 0.2)
        assert 0.8 * heavy.mass_kg <= p.mass_kg <= 1.2 * heavy.mass_kg
        for new, old in (
            (p.added_mass, heavy.added_mass),
            (p.linear_damping, heavy.linear_damping),
            (p.quadratic_damping, heavy.quadratic_damping),
        ):
            ratio = np.divide(new, old, out=np.ones(6), where=np.array(old) != 0)
            assert np.all((ratio >= 0.8) & (ratio <= 1.2))
        assert (p.weight_n, p.buoyancy_n, p.inertia_kg_m2, p.thrusters) == (
            heavy.weight_n,
            heavy.buoyancy_n,
            heavy.inertia_kg_m2,
            heavy.thrusters,
        )
    assert perturbed(heavy, rng, 0.0) == heavy
    assert len({perturbed(heavy, rng, 0.2).mass_kg for _ in range(5)}) == 5


@pytest.mark.parametrize("fraction", [-0.1, 1.0, math.nan])
def test_perturbed_rejects_bad_fraction(heavy: VehicleParams, fraction: float) -> None:
    with pytest.raises(ValueError, match="fraction"):
        perturbed(heavy, np.random.default_rng(0), fraction)


def test_layout_must_match(heavy: VehicleParams) -> None:
    other = load_standard()
    with pytest.raises(ValueError, match=r"params_list\[1\]"):
        BatchPlant([heavy, other])
    with pytest.raises(ValueError, match="empty"):
        BatchPlant([])


def load_standard() -> VehicleParams:
    from station.config.vehicle import load_vehicle

    return load_vehicle("bluerov2").to_params()


def test_measure_without_noise_is_the_truth_sampled_and_held(heavy_neutral: VehicleParams) -> None:
    heavy = heavy_neutral  # neutral: the depths stay put
    n = 5
    eta0 = np.zeros((n, 6))
    eta0[:, 2] = [0.05, 1.0, 2.0, 3.0, 3.99]
    eta0[:, 5] = np.linspace(-3, 3, n)
    plant = BatchPlant([heavy] * n, initial_eta=eta0, initial_nu=[0.1, 0, 0, 0, 0, 0.2])
    rate = heavy.sensors.depth.rate_hz
    updates, last = 0, None
    for _ in range(50):
        m = plant.measure(noise=False)
        if last is None or m["depth_time_s"] != last:
            updates += 1
            last = m["depth_time_s"]
            np.testing.assert_allclose(m["depth_m"], plant.eta[:, 2])
            np.testing.assert_allclose(m["heading_rad"], plant.eta[:, 5])
        plant.step(0.02)
    assert updates == round(50 * 0.02 * rate)  # 1 s of calls at the depth rate
    m = plant.measure(noise=False)
    assert m["dvl_velocity_m_s"].shape == (n, 3)
    np.testing.assert_array_equal(m["dvl_valid"], [False, True, True, True, False])  # surface, bottom
    assert np.isnan(m["dvl_velocity_m_s"][0]).all() and np.isnan(m["altitude_m"][4])
    np.testing.assert_allclose(
        m["altitude_m"][1:4], heavy.sensors.dvl.water_depth_m - plant.eta[1:4, 2], atol=1e-9
    )


def test_measure_noise_statistics_across_vehicles(heavy: VehicleParams) -> None:
    n = 2000
    s = heavy.sensors
    quiet = dataclasses.replace(
        heavy,
        sensors=dataclasses.replace(
            s, dvl=dataclasses.replace(s.dvl, dropout_probability=0.0, burst_length_s=0.0)
        ),
    )
    plant = BatchPlant([quiet] * n, initial_eta=[0, 0, 2.0, 0, 0, 1.0])
    m = plant.measure(np.random.default_rng(9), noise=True)
    assert (m["depth_m"] - 2.0).std() == pytest.approx(s.depth.noise_sd_m, rel=0.1)
    assert (m["heading_rad"] - 1.0).std() == pytest.approx(s.ahrs.heading_noise_sd_rad, rel=0.1)
    assert m["dvl_velocity_m_s"][:, 0].std() == pytest.approx(s.dvl.noise_sd_m_s, rel=0.1)
    assert m["dvl_valid"].all()
    again = BatchPlant([quiet] * n, initial_eta=[0, 0, 2.0, 0, 0, 1.0]).measure(
        np.random.default_rng(9), noise=True
    )
    np.testing.assert_array_equal(m["depth_m"], again["depth_m"])
