"""BatchSensing(compiled=True) (station.review.sensing_numba) gives the numpy form's bits.

Vehicles diving through the DVL's minimum depth and climbing out of its range, turning
across the heading wrap, with every sensor noisy, biased, late and dropping samples, the DVL
in and out of its cycling gap and stale long enough for the velocity to decay; a NaN roll on
one vehicle. Each tick's position, velocity and attitude equal to the last bit, noise on and
off.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sim import batch_kernel
from station.estimator import EstimatorSettings
from station.review.sensing import BatchSensing
from vehicle.params import AhrsParams, DepthSensorParams, DvlParams, SensorSuiteParams

pytestmark = pytest.mark.skipif(not batch_kernel.AVAILABLE, reason="numba is not installed")

RATE, N, STEPS = 50.0, 12, 700

SENSORS = SensorSuiteParams(
    depth=DepthSensorParams(rate_hz=20.0, noise_sd_m=0.01, bias_m=0.02, latency_s=0.06, dropout_probability=0.1),
    ahrs=AhrsParams(rate_hz=25.0, heading_noise_sd_rad=0.02, heading_bias_rad=0.01, yaw_rate_noise_sd_rad_s=0.01,
                    latency_s=0.02, dropout_probability=0.1, attitude_noise_sd_rad=0.01, yaw_rate_bias_rad_s=0.003),
    dvl=DvlParams(rate_hz=8.0, noise_sd_m_s=0.01, bias_m_s=0.005, latency_s=0.1, dropout_probability=0.2,
                  burst_period_s=4.0, burst_length_s=1.5, water_depth_m=4.0, max_altitude_m=3.5),
)


def states(k: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    t = k / RATE
    phase = np.arange(N) * 0.5
    eta = np.zeros((N, 6))
    eta[:, 0] = 0.3 * t + np.sin(t + phase)
    eta[:, 1] = np.cos(0.7 * t + phase)
    eta[:, 2] = 0.3 + 1.2 * np.sin(0.4 * t + phase)  # above the DVL's minimum depth and out of its range
    eta[:, 3] = 0.1 * np.sin(2.0 * t + phase)
    eta[:, 4] = 0.1 * np.cos(1.5 * t + phase)
    eta[:, 5] = np.pi - np.mod(np.pi - (3.0 + 0.8 * t + phase), 2.0 * np.pi)  # across the wrap
    eta[3, 3] = np.nan  # a failed roll: dead reckoning takes the vehicle as level
    nu = rng.normal(0.0, 0.3, (N, 6))
    return eta, nu


@pytest.mark.parametrize("noise", [True, False])
def test_the_compiled_sensing_gives_the_numpy_bits(noise: bool) -> None:
    settings = dataclasses.replace(EstimatorSettings(), dvl_stale_s=0.3)
    pair = [
        BatchSensing(SENSORS, settings, list(range(100, 100 + N)), rate_hz=RATE, steps=STEPS,
                     start_eta=np.array([0.0, 0.0, 0.5, 0.0, 0.0, 0.2]), noise=noise, compiled=compiled)
        for compiled in (False, True)
    ]
    rng = np.random.default_rng(1)
    for k in range(STEPS):
        eta, nu = states(k, rng)
        want, got = pair[0].update(k, eta, nu), pair[1].update(k, eta, nu)
        for name, a, b in zip(("position", "velocity", "attitude"), got, want, strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"{name} at tick {k}")
    numpy_form = pair[0]
    # teeth: the DVL was lost and regained, samples were dropped, the velocity decayed
    assert np.any(numpy_form.dvl_valid) and not np.all(numpy_form.dvl_valid) or not noise
    assert np.ptp(numpy_form.north) > 0.2 and np.all(np.isfinite(numpy_form.north))  # dead reckoned
