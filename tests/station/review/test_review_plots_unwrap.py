import numpy as np

from station.review.plots import _unwrap


def test_unwrap_keeps_the_samples_after_a_leading_nan():
    angle = np.array([np.nan, 3.1, -3.1, -3.0])
    out = _unwrap(angle)
    assert np.isnan(out[0])
    assert np.allclose(out[1:], [3.1, 2 * np.pi - 3.1, 2 * np.pi - 3.0])
