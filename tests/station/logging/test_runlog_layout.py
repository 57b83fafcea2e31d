"""The shipped Foxglove layouts: one per viewer generation, up to date, every panel titled,
and every message path a plottable field of the viewer-safe schema as the viewer parses it."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from typing import Any

import pytest

from station.logging.layout import DASHBOARD, GENERATIONS, GRID_FRAME, N_THRUSTERS, message_paths, render
from station.logging.schemas import MODEL_TOPIC, VIEWER_TOPICS
from station.logging.viewer_schema import Field, parse_json_schema
from station.paths import REPO_ROOT

FOLDER = REPO_ROOT / "configs" / "foxglove"
FILES = {name: FOLDER / g.file_name for name, g in GENERATIONS.items()}
PLOTTABLE = {"float64", "bool", "uint32"}


def _resolve(path: str) -> Field:
    """The viewer's field at a Foxglove message path "/topic.a.b[2].c"; AssertionError if absent."""
    topic, _, fields = path.partition(".")
    assert topic in VIEWER_TOPICS, f"{path}: topic {topic!r} is not written"
    schema = VIEWER_TOPICS[topic]
    types = parse_json_schema(schema, schema["title"])
    type_name, field = schema["title"], None
    for token in re.findall(r"[^.\[\]]+|\[\d+\]", fields):
        if token.startswith("["):
            assert field is not None and field.is_array, f"{path}: {token} indexes a non-array"
            continue
        assert type_name is not None and type_name in types, f"{path}: {token!r} is below a non-object"
        by_name = {f.name: f for f in types[type_name] if not f.is_constant}
        assert token in by_name, f"{path}: no field {token!r} in {topic}'s schema"
        field = by_name[token]
        type_name = field.type if field.is_complex else None
    assert field is not None, path
    return field


def _walk_values(obj: Any, key: str) -> Iterator[Any]:
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k == key:
                yield v
            yield from _walk_values(v, key)
    elif isinstance(obj, list):
        for item in obj:
            yield from _walk_values(item, key)


def _load(name: str) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(FILES[name].read_text(encoding="utf-8"))
    return data


def test_shipped_files_are_what_the_generator_writes() -> None:
    rendered = render()
    assert set(rendered) == {g.file_name for g in GENERATIONS.values()}
    for name, text in rendered.items():
        shipped = FOLDER / name
        assert shipped.read_text(encoding="utf-8") == text, f"{shipped} is stale: run python -m station.logging.layout"


def test_only_the_generations_files_sit_in_the_folder() -> None:
    """Nobody picks a wrong one: no other layout JSON beside them (the old v1 file is gone),
    except the live view's own file (station/live/layout.py, tested in tests/station/live)."""
    from station.live.layout import FILE_NAME as LIVE_FILE

    expected = sorted([g.file_name for g in GENERATIONS.values()] + [LIVE_FILE])
    assert sorted(p.name for p in FOLDER.glob("*.json")) == expected
    for g in GENERATIONS.values():
        assert g.file_name.startswith("rov-station-layout.") and g.viewers


@pytest.mark.parametrize("name", list(GENERATIONS))
def test_every_message_path_is_a_plottable_field_the_viewer_knows(name: str) -> None:
    data = _load(name)
    paths = [p["value"] for cfg in _walk_values(data, "paths") for p in cfg]
    assert len(paths) >= 30
    for path in paths:
        field = _resolve(path)
        assert field.type in PLOTTABLE and not field.is_array, f"{path} is not a plottable field ({field})"
    assert set(_walk_values(data, "topicToRender")) == {"/events"}
    assert set(paths) == set(message_paths(DASHBOARD))


def test_resolver_rejects_wrong_paths() -> None:
    with pytest.raises(AssertionError, match="not written"):
        _resolve("/vehicle/states.depth_m")
    with pytest.raises(AssertionError, match="no field 'depth'"):
        _resolve("/vehicle/state.depth")
    with pytest.raises(AssertionError, match="non-array"):
        _resolve("/loop.tick[0]")
    assert _resolve("/thrusters.thrusters[3].command").type == "float64"
    assert _resolve("/vehicle/health.counters.rx_frames").type == "float64"


@pytest.mark.parametrize("name", list(GENERATIONS))
def test_every_panel_is_titled_for_its_viewers(name: str) -> None:
    gen = GENERATIONS[name]
    configs = _load(name)["configById"]
    for key, cfg in configs.items():
        if key.startswith("Tab!"):
            assert all(tab["title"] for tab in cfg["tabs"])
            continue
        for title_key in gen.title_keys:
            assert isinstance(cfg.get(title_key), str) and cfg[title_key], f"{name}: {key} has no {title_key}"
        assert "title" not in cfg, f"{key}: the old 'title' key is read by no current viewer"
    assert "lichtblickPanelTitle" in GENERATIONS["foxglove-1x-lichtblick"].title_keys


def _mosaic_leaves(node: Any) -> Iterator[str]:
    if isinstance(node, str):
        yield node
    else:
        assert set(node) == {"first", "second", "direction", "splitPercentage"}
        assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
        yield from _mosaic_leaves(node["first"])
        yield from _mosaic_leaves(node["second"])


@pytest.mark.parametrize("name", list(GENERATIONS))
def test_layout_structure(name: str) -> None:
    data = _load(name)
    assert set(data) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    assert data["playbackConfig"]["speed"] == 1.0
    configs = data["configById"]
    leaves = list(_mosaic_leaves(data["layout"]))
    for key, cfg in configs.items():
        if key.startswith("Tab!"):
            assert cfg["tabs"] and all(set(tab) == {"title", "layout"} for tab in cfg["tabs"])
            for tab in cfg["tabs"]:
                leaves += list(_mosaic_leaves(tab["layout"]))
    assert sorted(leaves) == sorted(configs), "every panel placed once, every placed panel configured"
    assert {k.split("!")[0] for k in configs} == {"Tab", "Plot", "RosOut", "3D"}
    assert configs["RosOut!events"]["topicToRender"] == "/events"
    ids = GENERATIONS[name].series_ids
    for key, cfg in configs.items():
        if key.startswith("Plot!"):
            assert cfg["xAxisVal"] == "timestamp" and cfg["showLegend"] is True
            for p in cfg["paths"]:
                assert set(p) == {"value", "enabled", "timestampMethod", "label", "color"} | ({"id"} if ids else set())
                assert p["timestampMethod"] == "receiveTime" and p["enabled"] is True
    depth = [p["value"] for p in configs["Plot!depth"]["paths"]]
    assert depth == ["/control/reference.depth.x_d", "/vehicle/state.depth_m"]
    commands = [p["value"] for p in configs["Plot!commands"]["paths"]]
    assert commands == [f"/thrusters.thrusters[{i}].command" for i in range(N_THRUSTERS)]


@pytest.mark.parametrize("name", list(GENERATIONS))
def test_3d_panel_follows_the_levelled_frame_over_a_surface_grid_with_the_model(name: str) -> None:
    scene = _load(name)["configById"]["3D!vehicle"]
    assert scene["followTf"] == "base_level" and scene["followMode"] == "follow-pose"
    (grid,) = scene["layers"].values()
    assert grid["layerId"] == "foxglove.Grid" and grid["visible"] is True
    assert grid["frameId"] == GRID_FRAME == "world" and grid["position"] == [0, 0, 0], "grid at the surface"
    assert scene["topics"][MODEL_TOPIC]["visible"] is True
