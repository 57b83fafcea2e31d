import math

import numpy as np
import pytest

from station.telemetry import world_pose


def rotation(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def test_world_frame_is_z_up_with_the_vehicle_below_the_surface():
    translation, q = world_pose(1.0, 2.0, 3.0, 0.0, 0.0, 0.0)
    assert translation == (1.0, -2.0, -3.0)  # north stays x, east is -y, depth is -z
    # level and facing north: body x (forward) along world x, body z (down) along world -z
    r = rotation(q)
    assert r @ [1, 0, 0] == pytest.approx([1, 0, 0])
    assert r @ [0, 0, 1] == pytest.approx([0, 0, -1])


def test_heading_east_points_the_nose_along_world_minus_y():
    _, q = world_pose(0, 0, 0, 0.0, 0.0, math.pi / 2)
    assert rotation(q) @ [1, 0, 0] == pytest.approx([0, -1, 0], abs=1e-12)
    assert np.linalg.norm(q) == pytest.approx(1.0)
