"""The shipped Foxglove layouts: up to date, well formed, and every path names a real field."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from station.logging.layout import DASHBOARD, N_THRUSTERS, message_paths, render
from station.logging.schemas import TOPICS
from station.paths import REPO_ROOT

FOLDER = REPO_ROOT / "configs" / "foxglove"
CLASSIC = FOLDER / "rov-station-layout.json"
V1 = FOLDER / "rov-station-layout.v1.json"
PLOTTABLE = {"number", "integer", "boolean"}


def _resolve(path: str) -> dict[str, Any]:
    """Schema node of a Foxglove message path "/topic.a.b[2].c"; AssertionError if absent."""
    topic, _, fields = path.partition(".")
    assert topic in TOPICS, f"{path}: topic {topic!r} is not in TOPICS"
    node = TOPICS[topic]
    for token in re.findall(r"[^.\[\]]+|\[\d+\]", fields):
        if token.startswith("["):
            assert node.get("type") == "array", f"{path}: {token} indexes a non-array"
            node = node["items"]
        else:
            assert token in node.get("properties", {}), f"{path}: no field {token!r} in {topic}'s schema"
            node = node["properties"][token]
    return node


def _types(node: dict[str, Any]) -> set[str]:
    t = node.get("type", [])
    return {t} if isinstance(t, str) else set(t)


def _walk_values(obj: Any, key: str) -> Iterator[Any]:
    if isinstance(obj, dict):
        for k, v in obj.items():
            if k == key:
                yield v
            yield from _walk_values(v, key)
    elif isinstance(obj, list):
        for item in obj:
            yield from _walk_values(item, key)


def test_shipped_files_are_what_the_generator_writes() -> None:
    for name, text in render().items():
        shipped = FOLDER / name
        assert shipped.read_text(encoding="utf-8") == text, (
            f"{shipped} is stale: run python -m station.logging.layout"
        )


@pytest.mark.parametrize("layout_file", [CLASSIC, V1], ids=["classic", "v1"])
def test_every_message_path_names_a_plottable_field(layout_file: Path) -> None:
    data = json.loads(layout_file.read_text(encoding="utf-8"))
    paths = [p["value"] for cfg in _walk_values(data, "paths") for p in cfg]
    assert len(paths) >= 30
    for path in paths:
        assert _types(_resolve(path)) & PLOTTABLE, f"{path} is not a plottable field"
    topics = set(_walk_values(data, "topicToRender"))
    assert topics == {"/events"}
    assert set(paths) == set(message_paths(DASHBOARD))


def test_resolver_rejects_wrong_paths() -> None:
    with pytest.raises(AssertionError, match="not in TOPICS"):
        _resolve("/vehicle/states.depth_m")
    with pytest.raises(AssertionError, match="no field 'depth'"):
        _resolve("/vehicle/state.depth")
    with pytest.raises(AssertionError, match="non-array"):
        _resolve("/loop.tick[0]")


def _mosaic_leaves(node: Any) -> Iterator[str]:
    if isinstance(node, str):
        yield node
    else:
        assert set(node) == {"first", "second", "direction", "splitPercentage"}
        assert node["direction"] in ("row", "column") and 0 < node["splitPercentage"] < 100
        yield from _mosaic_leaves(node["first"])
        yield from _mosaic_leaves(node["second"])


def test_classic_layout_structure() -> None:
    data = json.loads(CLASSIC.read_text(encoding="utf-8"))
    assert set(data) == {"configById", "globalVariables", "userNodes", "playbackConfig", "layout"}
    configs = data["configById"]
    leaves = list(_mosaic_leaves(data["layout"]))
    for key, cfg in configs.items():
        if key.startswith("Tab!"):
            assert cfg["tabs"] and all(set(tab) == {"title", "layout"} for tab in cfg["tabs"])
            for tab in cfg["tabs"]:
                leaves += list(_mosaic_leaves(tab["layout"]))
    assert sorted(leaves) == sorted(configs), "every panel placed once, every placed panel configured"
    assert {k.split("!")[0] for k in configs} == {"Tab", "Plot", "RosOut", "3D"}
    assert configs["RosOut!events"] == {"searchTerms": [], "minLogLevel": 1, "topicToRender": "/events"}
    assert configs["3D!vehicle"]["followTf"] == "base_link"
    for key, cfg in configs.items():
        if key.startswith("Plot!"):
            assert cfg["xAxisVal"] == "timestamp" and cfg["showLegend"] is True
            for p in cfg["paths"]:
                assert set(p) == {"value", "enabled", "timestampMethod", "label"}
                assert p["timestampMethod"] == "receiveTime" and p["enabled"] is True
    depth = [p["value"] for p in configs["Plot!depth"]["paths"]]
    assert depth == ["/control/reference.depth.x_d", "/vehicle/state.depth_m"]
    commands = [p["value"] for p in configs["Plot!commands"]["paths"]]
    assert commands == [f"/thrusters.thrusters[{i}].command" for i in range(N_THRUSTERS)]


def test_v1_layout_structure() -> None:
    data = json.loads(V1.read_text(encoding="utf-8"))
    assert data["version"] == 1
    panel_types = [n["panelType"] for n in _walk_values(data, "content") if n.get("type") == "panel"]
    assert sorted(set(panel_types)) == ["Log", "Plot", "ThreeDee"]
    assert panel_types.count("Plot") == 12
