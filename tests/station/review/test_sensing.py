"""Vectorised sensors and estimator of the batch: rates, latency, DVL loss, and the same
estimator rules as station.estimator.Estimator."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drivers.messages import Measurement
from station.estimator import Estimator, EstimatorSettings
from station.review.sensing import BatchSensing, due_ticks
from vehicle.params import DvlParams, SensorSuiteParams

RATE = 50.0
DT = 1.0 / RATE


def trajectory(steps: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(steps, n, 6) eta and nu of vehicles moving and turning, diving from 0.1 m."""
    t = np.arange(steps)[:, None] * DT
    phase = np.arange(n)[None, :] * 0.3
    eta = np.zeros((steps, n, 6))
    nu = np.zeros((steps, n, 6))
    eta[..., 0] = 0.2 * t + 0.1 * np.sin(t + phase)
    eta[..., 1] = 0.05 * np.cos(0.5 * t + phase)
    eta[..., 2] = 0.1 + 0.05 * t
    eta[..., 3] = 0.02 * np.sin(2 * t)
    eta[..., 4] = 0.03 * np.cos(1.5 * t)
    eta[..., 5] = np.angle(np.exp(1j * (0.4 * t + phase)))
    nu[..., 0] = 0.2 + 0.1 * np.cos(t + phase)
    nu[..., 1] = -0.02 * np.sin(0.5 * t)
    nu[..., 2] = 0.05
    nu[..., 5] = 0.4
    return eta, nu


def test_due_ticks() -> None:
    assert due_ticks(50.0, 50.0, 5).all()
    assert due_ticks(100.0, 50.0, 5).all()
    np.testing.assert_array_equal(np.flatnonzero(due_ticks(10.0, 50.0, 21)), [0, 5, 10, 15, 20])
    assert due_ticks(20.0, 50.0, 500).sum() == 200


def test_noise_free_depth_arrives_with_its_latency() -> None:
    sensors = SensorSuiteParams()
    steps = 60
    eta, nu = trajectory(steps, 2)
    sense = BatchSensing(sensors, EstimatorSettings(), [1, 2], rate_hz=RATE, steps=steps, start_eta=eta[0], noise=False)
    lag = math.ceil(sensors.depth.latency_s * RATE - 1e-9)
    due = due_ticks(sensors.depth.rate_hz, RATE, steps)
    seen = [sense.update(k, eta[k], nu[k])[0][:, 2].copy() for k in range(steps)]
    for k in range(lag, steps):
        last = max(j for j in range(k - lag + 1) if due[j])
        np.testing.assert_allclose(seen[k], eta[last, :, 2])


def test_estimator_rules_match_the_station_estimator() -> None:
    """The batch's vectorised estimator and station.estimator.Estimator, fed the same
    measurements, agree on every output the controller and leveller use."""
    sensors = dataclasses.replace(SensorSuiteParams(), dvl=dataclasses.replace(DvlParams(), min_depth_m=0.3))
    settings = EstimatorSettings()
    steps, n = 700, 3
    eta, nu = trajectory(steps, n)
    sense = BatchSensing(sensors, settings, [4, 5, 6], rate_hz=RATE, steps=steps, start_eta=eta[0])
    scalar = [Estimator(settings, start_north_m=eta[0, i, 0], start_east_m=eta[0, i, 1]) for i in range(n)]
    dvl_lost = dvl_seen = 0
    for k in range(steps):
        position, velocity, attitude = sense.update(k, eta[k], nu[k])
        now = k * DT
        for i in range(n):
            m = Measurement(
                depth_m=float(sense.depth[i]),
                depth_time_s=float(sense.depth_time[i]),
                heading_rad=float(sense.heading[i]),
                roll_rad=float(sense.roll[i]),
                pitch_rad=float(sense.pitch[i]),
                yaw_rate_rad_s=float(sense.yaw_rate[i]),
                attitude_time_s=float(sense.ahrs_time[i]),
                dvl_velocity_m_s=tuple(float(x) for x in sense.dvl_uvw[i]),
                dvl_valid=bool(sense.dvl_valid[i]),
                dvl_time_s=float(sense.dvl_time[i]),
            )
            state = scalar[i].update(m, now)
            expected_pos = (state.north_m, state.east_m, state.depth_m, state.heading_rad)
            expected_vel = (state.u_m_s, state.v_m_s, state.w_m_s, state.r_rad_s)
            if k > 0:  # the batch takes its sensors as warm at t = 0
                np.testing.assert_allclose(position[i], expected_pos, atol=1e-9, err_msg=f"tick {k} row {i}")
                np.testing.assert_allclose(velocity[i], expected_vel, atol=1e-9, err_msg=f"tick {k} row {i}")
                np.testing.assert_allclose(attitude[i, 2:], (state.roll_rate_rad_s, state.pitch_rate_rad_s), atol=1e-9)
            dvl_lost += state.dvl_stale
            dvl_seen += not state.dvl_stale
    assert dvl_lost > 0 and dvl_seen > 0  # both branches (surface, burst gaps) were exercised


def test_dvl_loss_near_the_surface_and_in_the_burst_gap() -> None:
    sensors = SensorSuiteParams()
    steps = 560  # past the 10 s periodic-cycling gap
    eta, nu = trajectory(steps, 1)
    sense = BatchSensing(sensors, EstimatorSettings(), [0], rate_hz=RATE, steps=steps, start_eta=eta[0])
    valid = []
    for k in range(steps):
        sense.update(k, eta[k], nu[k])
        valid.append(bool(sense.dvl_valid[0]))
    valid_a = np.array(valid)
    t = np.arange(steps) * DT
    assert not valid_a[(t > 0.2) & (t < 0.5)].any()  # depth 0.11..0.12 m < min_depth 0.15 m
    assert not valid_a[(t > 9.85) & (t < 10.0)].any()  # the burst gap before t = 10 s
    assert valid_a[(t > 5.0) & (t < 9.0)].mean() > 0.9


def test_bad_batch_shape_of_seeds_and_state() -> None:
    with pytest.raises(ValueError):
        BatchSensing(SensorSuiteParams(), EstimatorSettings(), [1, 2], rate_hz=RATE, steps=5, start_eta=np.zeros((3, 6)))


def test_body_to_horizontal_matches_the_station_estimator_and_the_rotation() -> None:
    """The vectorised rotation equals station.estimator's, and both undo R^T of a NED velocity
    (so a pitched descent adds nothing to north and east)."""
    from station.estimator import body_to_horizontal as scalar
    from station.review.sensing import body_to_horizontal

    rng = np.random.default_rng(4)
    n = 50
    roll, pitch = rng.uniform(-0.6, 0.6, n), rng.uniform(-0.6, 0.6, n)
    heading = rng.uniform(-math.pi, math.pi, n)
    ned = rng.normal(0.0, 0.5, (n, 3))
    uvw = np.empty_like(ned)
    for i in range(n):
        cf, sf, ct, st = math.cos(roll[i]), math.sin(roll[i]), math.cos(pitch[i]), math.sin(pitch[i])
        cp, sp = math.cos(heading[i]), math.sin(heading[i])
        r = np.array([[cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                      [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                      [-st, ct * sf, ct * cf]])
        uvw[i] = r.T @ ned[i]
    north, east = body_to_horizontal(uvw[:, 0], uvw[:, 1], uvw[:, 2], roll, pitch, heading)
    np.testing.assert_allclose(north, ned[:, 0], atol=1e-12)
    np.testing.assert_allclose(east, ned[:, 1], atol=1e-12)
    for i in range(n):
        assert scalar(*uvw[i], roll[i], pitch[i], heading[i]) == pytest.approx((north[i], east[i]), abs=1e-12)
    # a non-finite roll or pitch counts as level: the heading alone
    level = body_to_horizontal(uvw[:, 0], uvw[:, 1], uvw[:, 2], np.full(n, np.nan), np.zeros(n), heading)
    np.testing.assert_allclose(level[0], np.cos(heading) * uvw[:, 0] - np.sin(heading) * uvw[:, 1], atol=1e-12)
    assert scalar(1.0, 0.0, 0.5, math.nan, math.nan, 0.0) == (1.0, 0.0)
