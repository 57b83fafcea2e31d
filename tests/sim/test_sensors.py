"""Sensor models: rates, latency, noise and bias statistics, dropouts, DVL validity rules,
determinism from the seed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim.sensors import AttitudeSample, DepthSample, DvlSample, wrap_angle
from sim.vehicle import SimVehicle
from vehicle.params import VehicleParams


def with_sensors(params: VehicleParams, **changes: dict[str, float]) -> VehicleParams:
    s = params.sensors
    return dataclasses.replace(
        params,
        sensors=dataclasses.replace(
            s, **{k: dataclasses.replace(getattr(s, k), **v) for k, v in changes.items()}
        ),
    )


def collect(v: SimVehicle, t_end: float, dt: float = 0.02) -> list[object]:
    out: list[object] = []
    for _ in range(round(t_end / dt)):
        v.step(dt)
        out.extend(v.poll_sensors())
    return out


def of(kind: type, samples: list[object]) -> list:  # type: ignore[type-arg]
    return [s for s in samples if isinstance(s, kind)]


@pytest.mark.parametrize("dt", [0.02, 0.013])
def test_rates_count_samples_over_ten_seconds(heavy_neutral: VehicleParams, dt: float) -> None:
    p = heavy_neutral
    v = SimVehicle(p, initial_eta=[0, 0, 2.0, 0, 0, 0])
    samples = collect(v, 10.2, dt)
    in_window = [s for s in samples if s.time_s <= 10.0 + 1e-9]  # type: ignore[attr-defined]
    assert len(of(DepthSample, in_window)) == round(10 * p.sensors.depth.rate_hz)
    assert len(of(AttitudeSample, in_window)) == round(10 * p.sensors.ahrs.rate_hz)
    assert len(of(DvlSample, in_window)) == round(10 * p.sensors.dvl.rate_hz)  # invalid reports still come
    stamps = np.array([s.time_s for s in of(DepthSample, in_window)])
    np.testing.assert_allclose(stamps, np.arange(1, len(stamps) + 1) / p.sensors.depth.rate_hz, atol=1e-9)


def test_latency_delays_availability(heavy_neutral: VehicleParams) -> None:
    p = with_sensors(
        heavy_neutral, depth={"latency_s": 0.05}, ahrs={"latency_s": 0.012}, dvl={"latency_s": 0.03}
    )
    v = SimVehicle(p, physics_dt_s=0.001, initial_eta=[0, 0, 2.0, 0, 0, 0])
    delays: dict[type, list[float]] = {DepthSample: [], AttitudeSample: [], DvlSample: []}
    for _ in range(1000):
        v.step(0.001)
        for s in v.poll_sensors():
            delays[type(s)].append(v.time_s - s.time_s)
    for kind, latency in ((DepthSample, 0.05), (AttitudeSample, 0.012), (DvlSample, 0.03)):
        d = np.array(delays[kind])
        assert len(d) > 5
        assert d.min() >= latency - 1e-9
        assert d.max() < latency + 0.001 + 1e-9


def test_poll_returns_oldest_first_and_each_sample_once(heavy_neutral: VehicleParams) -> None:
    v = SimVehicle(heavy_neutral, initial_eta=[0, 0, 2.0, 0, 0, 0])
    v.step(1.0)
    first = v.poll_sensors()
    times = [s.time_s for s in first]  # type: ignore[attr-defined]
    assert times == sorted(times)
    assert v.poll_sensors() == []


def test_noise_and_bias_statistics(heavy_neutral: VehicleParams) -> None:
    p = with_sensors(
        heavy_neutral,
        depth={"noise_sd_m": 0.004, "bias_m": 0.1},
        ahrs={"heading_noise_sd_rad": 0.02, "heading_bias_rad": 0.05, "yaw_rate_noise_sd_rad_s": 0.003},
        dvl={"noise_sd_m_s": 0.002, "bias_m_s": 0.01, "dropout_probability": 0.0, "burst_length_s": 0.0},
    )
    v = SimVehicle(p, seed=3, model="4dof", physics_dt_s=0.05, initial_eta=[0, 0, 2.0, 0, 0, 0.4])  # at rest
    samples = collect(v, 60.0, dt=0.1)
    depth = np.array([s.depth_m for s in of(DepthSample, samples)])
    head = np.array([s.heading_rad for s in of(AttitudeSample, samples)])
    rate = np.array([s.yaw_rate_rad_s for s in of(AttitudeSample, samples)])
    dvl = np.array([s.velocity_m_s for s in of(DvlSample, samples)])
    for values, mean, sd in (
        (depth, 2.1, 0.004),
        (head, 0.45, 0.02),
        (rate, 0.0, 0.003),
        (dvl[:, 0], 0.01, 0.002),
    ):
        n = len(values)
        assert n > 500
        assert values.mean() == pytest.approx(mean, abs=4 * sd / math.sqrt(n))
        assert values.std() == pytest.approx(sd, rel=0.1)


def test_dvl_invalid_at_the_surface_and_near_the_bottom(heavy_neutral: VehicleParams) -> None:
    p = with_sensors(heavy_neutral, dvl={"dropout_probability": 0.0, "burst_length_s": 0.0})
    dvl = p.sensors.dvl
    for depth, valid in ((0.05, False), (1.0, True), (dvl.water_depth_m - 0.01, False)):
        v = SimVehicle(p, initial_eta=[0, 0, depth, 0, 0, 0])
        reports = of(DvlSample, collect(v, 2.0))
        assert reports and all(r.valid is valid for r in reports)
        if valid:
            assert all(r.altitude_m == pytest.approx(dvl.water_depth_m - depth, abs=0.05) for r in reports)
            assert all(r.fom_m_s == dvl.noise_sd_m_s for r in reports)
        else:
            assert all(math.isnan(r.velocity_m_s[0]) and math.isnan(r.altitude_m) for r in reports)


def test_dvl_periodic_cycling_loses_the_last_reports_of_each_period(heavy_neutral: VehicleParams) -> None:
    p = with_sensors(
        heavy_neutral,
        dvl={"dropout_probability": 0.0, "rate_hz": 10.0, "burst_period_s": 10.0, "burst_length_s": 0.2},
    )
    v = SimVehicle(p, model="4dof", physics_dt_s=0.05, initial_eta=[0, 0, 1.0, 0, 0, 0])  # at rest
    reports = of(DvlSample, collect(v, 30.1, dt=0.1))
    lost = [round(r.time_s, 6) for r in reports if not r.valid]
    assert lost == [9.8, 9.9, 19.8, 19.9, 29.8, 29.9]


def test_random_dropouts_have_their_probability(heavy_neutral: VehicleParams) -> None:
    p = with_sensors(
        heavy_neutral,
        depth={"dropout_probability": 0.2},
        dvl={"dropout_probability": 0.1, "burst_length_s": 0.0},
    )
    v = SimVehicle(p, seed=11, model="4dof", physics_dt_s=0.05, initial_eta=[0, 0, 1.0, 0, 0, 0])  # at rest
    samples = collect(v, 100.0, dt=0.1)
    n_depth = len(of(DepthSample, samples))
    expected = 0.8 * 100 * p.sensors.depth.rate_hz
    assert abs(n_depth - expected) < 4 * math.sqrt(expected * 0.2)
    reports = of(DvlSample, samples)
    invalid = sum(not r.valid for r in reports) / len(reports)
    assert invalid == pytest.approx(0.1, abs=4 * math.sqrt(0.1 * 0.9 / len(reports)))


def test_heading_sample_wraps(heavy_neutral: VehicleParams) -> None:
    p = with_sensors(heavy_neutral, ahrs={"heading_noise_sd_rad": 0.05})
    v = SimVehicle(p, initial_eta=[0, 0, 2.0, 0, 0, math.pi - 0.01])
    heads = np.array([s.heading_rad for s in of(AttitudeSample, collect(v, 4.0))])
    assert np.all((heads > -math.pi) & (heads <= math.pi))
    assert (heads < 0).any() and (heads > 0).any()  # noise crosses the wrap both ways


def test_same_seed_same_samples_other_seed_other_samples(heavy: VehicleParams) -> None:
    def record(seed: int) -> list[object]:
        v = SimVehicle(heavy, seed=seed, initial_eta=[0, 0, 1.0, 0, 0, 0])
        v.set_commands([0.2, 0.2, -0.2, -0.2, 0.1, -0.1, -0.1, 0.1])
        return collect(v, 3.0)

    a, b, c = record(5), record(5), record(6)
    assert a == b
    assert a != c
    assert [s.time_s for s in a] == [s.time_s for s in c]  # same instants, other noise


@pytest.mark.parametrize(
    ("angle", "wrapped"),
    [(math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi), (4.0, 4.0 - 2 * math.pi), (-0.5, -0.5)],
)
def test_wrap_angle(angle: float, wrapped: float) -> None:
    assert wrap_angle(angle) == pytest.approx(wrapped)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e6, 1e6))
def test_wrap_angle_is_in_range_and_a_whole_number_of_turns_away(angle: float) -> None:
    w = wrap_angle(angle)
    assert -math.pi < w <= math.pi
    turns = (angle - w) / (2 * math.pi)
    assert turns == pytest.approx(round(turns), abs=1e-6)
