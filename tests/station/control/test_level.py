import math

import pytest

from station.control.level import LevelGains, level_moments


def test_pd_moments_oppose_roll_and_pitch_and_their_rates():
    g = LevelGains(roll_kp=6.0, roll_kd=2.0, pitch_kp=4.0, pitch_kd=1.0, moment_limit_n_m=15.0)
    k, m = level_moments(g, roll_rad=0.1, pitch_rad=-0.2, roll_rate_rad_s=0.5, pitch_rate_rad_s=0.0)
    assert k == pytest.approx(-6.0 * 0.1 - 2.0 * 0.5)  # -1.6 N m
    assert m == pytest.approx(4.0 * 0.2)  # +0.8 N m: nose-down pitch gets a nose-up moment


def test_moments_are_clipped_to_the_limit():
    g = LevelGains(moment_limit_n_m=2.0)
    assert level_moments(g, math.pi, -math.pi, 0.0, 0.0) == (-2.0, 2.0)


def test_batch_of_vehicles_gives_the_same_moments():
    import numpy as np

    g = LevelGains()
    roll = np.array([0.1, -0.3, 2.0])
    k, m = level_moments(g, roll, -roll, np.zeros(3), np.ones(3))
    for i in range(3):
        ki, mi = level_moments(g, float(roll[i]), float(-roll[i]), 0.0, 1.0)
        assert k[i] == pytest.approx(ki) and m[i] == pytest.approx(mi)
