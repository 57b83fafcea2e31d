"""The shipped Foxglove dashboard for a run log, generated from one description.

Two files come out of :data:`DASHBOARD`:

- ``configs/foxglove/rov-station-layout.json``: the classic layout JSON (``configById``,
  ``globalVariables``, ``userNodes``, ``playbackConfig``, ``layout`` mosaic tree), which is
  what the Foxglove app's Layouts menu "Import from file..." takes. This is the one for
  reviewers: open the .mcap in Foxglove, import this file.
- ``configs/foxglove/rov-station-layout.v1.json``: the same dashboard in the newer
  documented format of ``foxglove.layouts`` (``{"version": 1, "content": ...}``), for the
  SDK's embedded/notebook viewer and for app versions that take that format.

Regenerate both with ``python -m station.logging.layout`` (a test checks that the shipped
files are what this module produces, and that every message path names a topic of
``TOPICS`` and a plottable field of its schema).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import foxglove.layouts as fl

from station.logging.schemas import AXES, EVENTS_TOPIC, WRENCH
from station.paths import config_dir

N_THRUSTERS = 8  # BlueROV2 Heavy; a smaller vehicle simply leaves the extra series empty


@dataclass(frozen=True, slots=True)
class Series:
    path: str  # Foxglove message path: "/topic.field.sub[0].leaf"
    label: str


@dataclass(frozen=True, slots=True)
class Plot:
    id: str
    title: str
    series: tuple[Series, ...]


@dataclass(frozen=True, slots=True)
class Events:
    id: str
    title: str
    topic: str


@dataclass(frozen=True, slots=True)
class Scene:
    id: str
    title: str
    follow_frame: str


@dataclass(frozen=True, slots=True)
class Split:
    direction: str  # "row" (side by side) | "column" (stacked)
    items: tuple[tuple[Node, float], ...]  # (content, proportion)


@dataclass(frozen=True, slots=True)
class Tabs:
    id: str
    tabs: tuple[tuple[str, Node], ...]  # (title, content)


Node = Plot | Events | Scene | Split | Tabs


def _tracking(axis: str, field: str, unit: str, ref: str | None = None) -> Plot:
    return Plot(
        f"{axis}",
        f"{axis.capitalize()}: setpoint vs estimate ({unit})",
        (
            Series(ref or f"/control/reference.{axis}.x_d", "setpoint"),
            Series(f"/vehicle/state.{field}", "estimate"),
        ),
    )


def _per_axis(name: str, title: str) -> Plot:
    return Plot(name, title, tuple(Series(f"/control/axes.{axis}.{name}", axis) for axis in AXES))


def _grid(a: Node, b: Node, c: Node, d: Node) -> Split:
    return Split("column", ((Split("row", ((a, 1), (b, 1))), 1), (Split("row", ((c, 1), (d, 1))), 1)))


def dashboard(n_thrusters: int = N_THRUSTERS) -> Node:
    """The dashboard: tabs of plots on the left, 3D view, safety and events on the right."""
    tracking = _grid(
        _tracking("north", "north_m", "m"),
        _tracking("east", "east_m", "m"),
        _tracking("depth", "depth_m", "m"),
        _tracking("heading", "heading_deg", "deg", ref="/control/reference.heading_deg_d"),
    )
    sliding = Split(
        "column",
        (
            (_per_axis("s", "Sliding variable s per axis"), 1),
            (_per_axis("k", "Fuzzy gain k per axis"), 1),
            (_per_axis("F", "Force F per axis (N, N m)"), 1),
        ),
    )
    thrusters = Split(
        "column",
        (
            (
                Plot(
                    "commands",
                    "Thruster commands (normalised)",
                    tuple(
                        Series(f"/thrusters.thrusters[{i}].command", f"T{i + 1}") for i in range(n_thrusters)
                    ),
                ),
                1,
            ),
            (
                Plot(
                    "wrench",
                    "Wrench requested vs achieved",
                    tuple(
                        Series(f"/control/wrench.{kind}.{c}", f"{c} {kind}")
                        for c in WRENCH
                        if c not in ("K", "M")
                        for kind in ("requested", "achieved")
                    ),
                ),
                1,
            ),
        ),
    )
    loop = Split(
        "column",
        (
            (
                Plot(
                    "timing",
                    "Loop timing (s)",
                    (Series("/loop.compute_s", "compute"), Series("/loop.lateness_s", "lateness")),
                ),
                1,
            ),
            (
                Plot(
                    "counts",
                    "Overruns and dropped log messages",
                    (Series("/loop.overruns", "overruns"), Series("/loop.dropped_log_messages", "dropped")),
                ),
                1,
            ),
        ),
    )
    tabs = Tabs(
        "dashboard",
        (("Tracking", tracking), ("Sliding mode", sliding), ("Thrusters", thrusters), ("Loop", loop)),
    )
    side = Split(
        "column",
        (
            (Scene("vehicle", "Vehicle (world -> base_link)", "base_link"), 3),
            (
                Plot(
                    "safety",
                    "Safety state",
                    (Series("/safety.state_code", "state_code"), Series("/safety.armed", "armed")),
                ),
                2,
            ),
            (Events("events", "Events", EVENTS_TOPIC), 2),
        ),
    )
    return Split("row", ((tabs, 3), (side, 2)))


DASHBOARD = dashboard()


def message_paths(node: Node) -> Iterator[str]:
    """Every message path used by the panels under ``node``."""
    if isinstance(node, Plot):
        yield from (s.path for s in node.series)
    elif isinstance(node, Split):
        for child, _ in node.items:
            yield from message_paths(child)
    elif isinstance(node, Tabs):
        for _, child in node.tabs:
            yield from message_paths(child)


# ---- classic format -------------------------------------------------------------------
def classic_layout(node: Node) -> dict[str, Any]:
    """The classic (app export/import) layout JSON of ``node``."""
    config_by_id: dict[str, Any] = {}
    return {
        "configById": config_by_id,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": _mosaic(node, config_by_id),
    }


def _mosaic(node: Node, configs: dict[str, Any]) -> Any:
    if isinstance(node, Split):
        return _binary(node.direction, list(node.items), configs)
    if isinstance(node, Tabs):
        key = f"Tab!{node.id}"
        configs[key] = {
            "activeTabIdx": 0,
            "tabs": [{"title": title, "layout": _mosaic(child, configs)} for title, child in node.tabs],
        }
        return key
    if isinstance(node, Plot):
        key = f"Plot!{node.id}"
        configs[key] = {
            "title": node.title,
            "paths": [
                {"value": s.path, "enabled": True, "timestampMethod": "receiveTime", "label": s.label}
                for s in node.series
            ],
            "showLegend": True,
            "xAxisVal": "timestamp",
            "isSynced": True,
        }
        return key
    if isinstance(node, Events):
        key = f"RosOut!{node.id}"
        configs[key] = {"searchTerms": [], "minLogLevel": 1, "topicToRender": node.topic}
        return key
    key = f"3D!{node.id}"
    configs[key] = {
        "followTf": node.follow_frame,
        "followMode": "follow-position",
        "cameraState": {
            "distance": 12.0,
            "perspective": True,
            "phi": 60.0,
            "thetaOffset": 45.0,
            "targetOffset": [0, 0, 0],
            "target": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45.0,
            "near": 0.1,
            "far": 5000.0,
        },
        "scene": {},
        "transforms": {},
        "topics": {},
        "layers": {},
    }
    return key


def _binary(direction: str, items: list[tuple[Node, float]], configs: dict[str, Any]) -> Any:
    """react-mosaic trees are binary: split the first item off, recurse on the rest."""
    (first, share), rest = items[0], items[1:]
    if not rest:
        return _mosaic(first, configs)
    total = share + sum(p for _, p in rest)
    return {
        "first": _mosaic(first, configs),
        "second": _binary(direction, rest, configs),
        "direction": direction,
        "splitPercentage": round(100.0 * share / total, 3),
    }


# ---- foxglove.layouts (version 1) format -----------------------------------------------
def v1_layout(node: Node) -> fl.Layout:
    """The same dashboard as a ``foxglove.layouts.Layout``."""
    return fl.Layout(content=_content(node))


def _content(node: Node) -> Any:
    if isinstance(node, Split):
        return fl.SplitContainer(
            direction=node.direction,  # type: ignore[arg-type]
            items=[fl.SplitItem(proportion=p, content=_content(child)) for child, p in node.items],
        )
    if isinstance(node, Tabs):
        return fl.TabContainer(tabs=[fl.TabItem(title=t, content=_content(child)) for t, child in node.tabs])
    if isinstance(node, Plot):
        series = [
            fl.PlotSeries(value=s.path, label=s.label, enabled=True, timestamp_method="receiveTime")
            for s in node.series
        ]
        config = fl.PlotConfig(paths=series, show_legend=True, x_axis_val="timestamp", is_synced=True)
        return fl.PlotPanel(title=node.title, config=config)
    if isinstance(node, Events):
        return fl.LogPanel(
            title=node.title,
            config=fl.LogConfig(search_terms=[], min_log_level=1, topic_to_render=node.topic),
        )
    return fl.ThreeDeePanel(
        title=node.title, config=fl.ThreeDeeConfig(follow_tf=node.follow_frame, follow_mode="follow-position")
    )


# ---- files -----------------------------------------------------------------------------
def render(node: Node = DASHBOARD) -> dict[str, str]:
    """File name -> text of both layout files."""
    classic = json.dumps(classic_layout(node), indent=2) + "\n"
    v1 = json.dumps(json.loads(v1_layout(node).to_json()), indent=2) + "\n"
    return {"rov-station-layout.json": classic, "rov-station-layout.v1.json": v1}


def write_layouts(folder: Path | None = None) -> list[Path]:
    """Write both files into ``folder`` (default ``configs/foxglove``); returns their paths."""
    folder = folder or config_dir() / "foxglove"
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for name, text in render().items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        written.append(path)
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description="Write the Foxglove layout files for rov-station run logs.")
    parser.add_argument("--out", type=Path, default=None, help="folder (default: configs/foxglove)")
    args = parser.parse_args()
    for path in write_layouts(args.out):
        print(path)


if __name__ == "__main__":
    main()
