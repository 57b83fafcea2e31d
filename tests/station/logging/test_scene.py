"""The 3D view's frames and model: z-up world with the surface at z = 0, the vehicle below it,
a levelled frame turned by the heading for the camera, a box and a forward arrow at base_link."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from station.logging.foxglove_messages import VEHICLE_BOX_M, level_rotation, vehicle_model
from station.logging.reader import read_run
from station.logging.schemas import errors


def _rotate(q: tuple[float, float, float, float], v: tuple[float, float, float]) -> np.ndarray:
    x, y, z, w = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    return r @ np.array(v)


@pytest.mark.parametrize(("heading_deg", "forward_world"), [(0, (1, 0, 0)), (90, (0, -1, 0)), (180, (-1, 0, 0)), (270, (0, 1, 0))])
def test_level_frame_points_along_the_heading_with_z_up(heading_deg: float, forward_world: tuple[int, int, int]) -> None:
    # world: x north, y west, z up; heading 90 deg = east = world -y
    q = level_rotation(math.radians(heading_deg))
    assert _rotate(q, (1, 0, 0)) == pytest.approx(np.array(forward_world, float), abs=1e-12)
    assert _rotate(q, (0, 0, 1)) == pytest.approx(np.array([0.0, 0.0, 1.0]), abs=1e-12)


def test_vehicle_model_is_a_hull_box_and_forward_arrow_at_base_link() -> None:
    msg = vehicle_model(2_500_000_000)
    assert errors("/vehicle/model", msg) == []
    (entity,) = msg["entities"]
    assert entity["frame_id"] == "base_link" and entity["frame_locked"] is True
    assert entity["lifetime"] == {"sec": 0, "nsec": 0} and entity["timestamp"] == {"sec": 2, "nsec": 500_000_000}
    (cube,) = entity["cubes"]
    assert tuple(cube["size"].values()) == VEHICLE_BOX_M
    (arrow,) = entity["arrows"]
    assert arrow["pose"]["orientation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}, "identity arrow points along +x (forward)"


def test_a_sim_run_has_the_vehicle_below_the_surface_and_the_levelled_frame(tmp_path: Path) -> None:
    from station.config.station import load_station
    from station.runtime import build_station

    resolved = load_station("sim", mission="paper_yaw", controller="fsmc")
    overrides = {"start_depth_m": 2.0, "start_heading_deg": 90.0}
    st = build_station(resolved, lockstep=True, log_path=tmp_path / "run.mcap", driver_overrides=overrides)
    st.loop.arm()
    st.loop.run(2.5)
    st.close()
    run = read_run(tmp_path / "run.mcap")
    by_child: dict[str, list[dict]] = {}
    for _, m in run.messages["/tf"]:
        assert m["parent_frame_id"] == "world"
        by_child.setdefault(m["child_frame_id"], []).append(m)
    assert set(by_child) == {"base_link", "base_level"}
    assert len(by_child["base_link"]) == len(by_child["base_level"])
    last_link, last_level = by_child["base_link"][-1], by_child["base_level"][-1]
    assert last_link["translation"] == last_level["translation"]
    assert last_link["translation"]["z"] < -1.0, "2 m deep is below the surface (world z = 0)"
    q = tuple(last_level["rotation"][k] for k in "xyzw")
    assert _rotate(q, (1, 0, 0))[1] < -0.9, "heading about east: base_level x along world -y"  # type: ignore[arg-type]
    # base_link is FRD: its +z (down) points down in the z-up world
    ql = tuple(last_link["rotation"][k] for k in "xyzw")
    assert _rotate(ql, (0, 0, 1))[2] < -0.9  # type: ignore[arg-type]
    models = run.messages["/vehicle/model"]
    assert len(models) == len(run.messages["/loop"]), "one model a tick (a viewer that seeks finds one at once)"
    assert all(m["entities"][0]["frame_id"] == "base_link" for _, m in models)
