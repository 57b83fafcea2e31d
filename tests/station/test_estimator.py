import dataclasses
import math

import pytest

from drivers.messages import Measurement
from station.estimator import Estimator, EstimatorSettings


def meas(t, heading=0.0, dvl=(0.0, 0.0, 0.0), valid=True, depth=1.0):
    return Measurement(depth_m=depth, depth_time_s=t, heading_rad=heading, yaw_rate_rad_s=0.0,
                       attitude_time_s=t, dvl_velocity_m_s=dvl, dvl_valid=valid, dvl_time_s=t)


def test_dead_reckoning_rotates_body_velocity_by_heading():
    est = Estimator()
    dt = 0.02
    # heading 90 deg (east), moving forward at 0.5 m/s for 10 s -> 5 m east, 0 north
    for k in range(501):
        s = est.update(meas(k * dt, heading=math.pi / 2, dvl=(0.5, 0.0, 0.0)), k * dt)
    assert s.east_m == pytest.approx(5.0, abs=1e-6)
    assert s.north_m == pytest.approx(0.0, abs=1e-6)
    assert s.heave_source == "dvl"


def test_heave_falls_back_to_filtered_depth_derivative_when_dvl_invalid():
    est = Estimator(EstimatorSettings(depth_rate_cutoff_hz=2.0))
    dt = 0.02
    for k in range(500):
        t = k * dt
        s = est.update(meas(t, valid=False, dvl=(math.nan,) * 3, depth=0.2 * t), t)
    assert s.heave_source == "depth"
    assert s.dvl_stale
    assert s.w_m_s == pytest.approx(0.2, rel=1e-3)


def test_staleness_flags_follow_ages():
    est = Estimator(EstimatorSettings(depth_stale_s=0.5, attitude_stale_s=0.5, dvl_stale_s=1.0))
    m = meas(0.0)
    assert not est.update(m, 0.4).depth_stale
    s = est.update(m, 0.6)
    assert s.depth_stale and s.heading_stale and not s.dvl_stale
    assert s.depth_age_s == pytest.approx(0.6)
    assert est.update(m, 1.1).dvl_stale


def test_never_seen_signals_are_stale_and_not_finite():
    s = Estimator().update(Measurement(), 0.0)
    assert s.depth_stale and s.heading_stale and s.dvl_stale
    assert math.isinf(s.depth_age_s)
    assert not s.is_finite()


def test_roll_and_pitch_rates_from_differenced_attitude():
    est = Estimator(EstimatorSettings(attitude_rate_cutoff_hz=5.0))
    dt = 0.02
    for k in range(200):
        t = k * dt
        m = Measurement(depth_m=1.0, depth_time_s=t, heading_rad=0.0, yaw_rate_rad_s=0.0,
                        roll_rad=0.1 * t, pitch_rad=-0.05 * t, attitude_time_s=t)
        s = est.update(m, t)
    assert s.roll_rate_rad_s == pytest.approx(0.1, rel=1e-3)
    assert s.pitch_rate_rad_s == pytest.approx(-0.05, rel=1e-3)
    assert s.roll_rad == pytest.approx(0.1 * 199 * dt)


def test_a_dropped_dvl_report_holds_the_last_velocity_until_it_is_stale():
    est = Estimator(EstimatorSettings(dvl_stale_s=1.0))
    dt = 0.02
    for k in range(100):  # 2 s moving north at 0.5 m/s
        t = k * dt
        s = est.update(meas(t, dvl=(0.5, 0.0, 0.0)), t)
    north = s.north_m
    for k in range(100, 110):  # 0.2 s of reports without bottom lock
        t = k * dt
        s = est.update(meas(t, dvl=(math.nan,) * 3, valid=False), t)
        assert not s.dvl_stale and s.u_m_s == 0.5 and s.heave_source == "dvl"
    assert s.north_m == pytest.approx(north + 0.5 * 0.2, abs=1e-9)
    assert s.dvl_age_s == pytest.approx(0.2, abs=1e-9)  # since the last valid report at 1.98 s
    for k in range(110, 160):  # a long loss: stale after 1 s, velocity decays
        t = k * dt
        s = est.update(meas(t, dvl=(math.nan,) * 3, valid=False), t)
    assert s.dvl_stale and s.u_m_s < 0.5 and s.heave_source == "depth"


def _body_of(ned, roll, pitch, heading):
    """A NED velocity seen in the body frame (R^T v, ZYX Euler angles)."""
    import numpy as np

    cf, sf, ct, st, cp, sp = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(heading), math.sin(heading))
    r = np.array([[cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
                  [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
                  [-st, ct * sf, ct * cf]])
    return tuple(float(x) for x in r.T @ np.asarray(ned, dtype=float))


def test_dead_reckoning_uses_roll_and_pitch():
    """A pitched and rolled vehicle descending straight down: the DVL sees part of the descent
    as body u and v; rotated by the full attitude it stays put (by the heading alone it drifted
    0.3 m/s x sin(15 deg) = 7.8 cm/s)."""
    roll, pitch, heading = math.radians(8.0), math.radians(-15.0), math.radians(30.0)
    body = _body_of((0.0, 0.0, 0.3), roll, pitch, heading)
    assert abs(body[0]) > 0.07  # the descent shows in the body's surge
    est = Estimator()
    dt = 0.02
    for k in range(501):
        m = meas(k * dt, heading=heading, dvl=body)
        m = dataclasses.replace(m, roll_rad=roll, pitch_rad=pitch)
        s = est.update(m, k * dt)
    assert s.north_m == pytest.approx(0.0, abs=1e-9)
    assert s.east_m == pytest.approx(0.0, abs=1e-9)
    # forward at 0.5 m/s through the water along the heading, pitched: 5 m along the heading in 10 s
    est = Estimator()
    ned = (0.5 * math.cos(heading), 0.5 * math.sin(heading), 0.0)
    body = _body_of(ned, roll, pitch, heading)
    for k in range(501):
        m = meas(k * dt, heading=heading, dvl=body)
        m = dataclasses.replace(m, roll_rad=roll, pitch_rad=pitch)
        s = est.update(m, k * dt)
    assert s.north_m == pytest.approx(5.0 * math.cos(heading), abs=1e-9)
    assert s.east_m == pytest.approx(5.0 * math.sin(heading), abs=1e-9)
