"""The shipped Foxglove dashboards for a run log, generated from one description.

One file per viewer generation comes out of :data:`DASHBOARD`, each in the layout JSON
that the viewer's Layouts menu "Import from file..." takes (``configById``,
``globalVariables``, ``userNodes``, ``playbackConfig``, ``layout`` mosaic tree):

- ``configs/foxglove/rov-station-layout.foxglove-1x-lichtblick.json``: Foxglove Studio 1.x
  (1.48 is checked in a real browser by ``tests/viewer``) and Lichtblick. Panel titles in
  ``foxglovePanelTitle`` and ``lichtblickPanelTitle``.
- ``configs/foxglove/rov-station-layout.foxglove-app.json``: the current Foxglove app (2.x,
  web and desktop): the same dashboard with what that app's own exports carry (an ``id``
  per plot series), titled by ``foxglovePanelTitle``.

(The SDK's ``foxglove.layouts`` format, ``{"version": 1, "content": ...}``, is not shipped:
neither Studio 1.48 nor Lichtblick imports it.)

3D panel: the display frame follows ``base_level`` (the vehicle's position and heading,
z up), the grid is drawn in ``world`` at z = 0 (the surface), and ``/vehicle/model`` shows
the hull box at ``base_link``, below the grid by the depth.

Regenerate with ``python -m station.logging.layout`` (a test checks that the shipped files
are what this module produces, and that every message path names a topic of the viewer-safe
schemas and a plottable field of it).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from station.logging.schemas import AXES, EVENTS_TOPIC, MODEL_TOPIC, WRENCH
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
            (Scene("vehicle", "Vehicle 3D (surface grid, camera on base_level)", "base_level"), 3),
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


# ---- generations ------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Generation:
    """What one family of viewers reads from a layout file."""

    file_name: str
    viewers: str
    title_keys: tuple[str, ...]  # config keys the panel header title is read from
    series_ids: bool  # plot series carry an "id" (the current app's exports do)


GENERATIONS: dict[str, Generation] = {
    "foxglove-1x-lichtblick": Generation(
        "rov-station-layout.foxglove-1x-lichtblick.json",
        "Foxglove Studio 1.x and Lichtblick",
        ("foxglovePanelTitle", "lichtblickPanelTitle"),
        series_ids=False,
    ),
    "foxglove-app": Generation(
        "rov-station-layout.foxglove-app.json",
        "the current Foxglove app (2.x, web and desktop)",
        ("foxglovePanelTitle",),
        series_ids=True,
    ),
}

GRID_FRAME = "world"  # the surface: world z = 0
GRID_COLOR = "#248eff"
# Series colours, in order (distinct on white; the viewer test finds each plot's lines by them).
SERIES_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf")


def classic_layout(node: Node, generation: Generation) -> dict[str, Any]:
    """The layout JSON (app export/import format) of ``node`` for ``generation``."""
    config_by_id: dict[str, Any] = {}
    return {
        "configById": config_by_id,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1.0},
        "layout": _mosaic(node, config_by_id, generation),
    }


def _titles(title: str, generation: Generation) -> dict[str, str]:
    return {key: title for key in generation.title_keys}


def _mosaic(node: Node, configs: dict[str, Any], gen: Generation) -> Any:
    if isinstance(node, Split):
        return _binary(node.direction, list(node.items), configs, gen)
    if isinstance(node, Tabs):
        key = f"Tab!{node.id}"
        configs[key] = {
            "activeTabIdx": 0,
            "tabs": [{"title": title, "layout": _mosaic(child, configs, gen)} for title, child in node.tabs],
        }
        return key
    if isinstance(node, Plot):
        key = f"Plot!{node.id}"
        paths = []
        for i, s in enumerate(node.series):
            entry: dict[str, Any] = {
                "value": s.path,
                "enabled": True,
                "timestampMethod": "receiveTime",
                "label": s.label,
                "color": SERIES_COLORS[i % len(SERIES_COLORS)],
            }
            if gen.series_ids:
                entry["id"] = f"{node.id}-{i}"
            paths.append(entry)
        configs[key] = {
            **_titles(node.title, gen),
            "paths": paths,
            "showLegend": True,
            "legendDisplay": "floating",
            "xAxisVal": "timestamp",
            "isSynced": True,
        }
        return key
    if isinstance(node, Events):
        key = f"RosOut!{node.id}"
        configs[key] = {**_titles(node.title, gen), "searchTerms": [], "minLogLevel": 1, "topicToRender": node.topic}
        return key
    key = f"3D!{node.id}"
    configs[key] = {
        **_titles(node.title, gen),
        "followTf": node.follow_frame,
        "followMode": "follow-pose",
        "cameraState": {
            # Seen from 5 m, from 5 degrees above the horizontal: at the missions' depths
            # (about 1 m) the camera is under water too, so the surface grid is drawn above
            # the vehicle.
            "distance": 5.0,
            "perspective": True,
            "phi": 85.0,
            "thetaOffset": 30.0,
            "targetOffset": [0, 0, 0],
            "target": [0, 0, 0],
            "targetOrientation": [0, 0, 0, 1],
            "fovy": 45.0,
            "near": 0.05,
            "far": 5000.0,
        },
        "scene": {"enableStats": False},
        "transforms": {},
        "topics": {MODEL_TOPIC: {"visible": True}},
        "layers": {
            "surface-grid": {
                "layerId": "foxglove.Grid",
                "instanceId": "surface-grid",
                "label": "Surface (world z = 0)",
                "visible": True,
                "frameLocked": True,
                "frameId": GRID_FRAME,
                "size": 20,
                "divisions": 20,
                "lineWidth": 1,
                "color": GRID_COLOR,
                "position": [0, 0, 0],
                "rotation": [0, 0, 0],
                "order": 1,
            }
        },
    }
    return key


def _binary(direction: str, items: list[tuple[Node, float]], configs: dict[str, Any], gen: Generation) -> Any:
    """react-mosaic trees are binary: split the first item off, recurse on the rest."""
    (first, share), rest = items[0], items[1:]
    if not rest:
        return _mosaic(first, configs, gen)
    total = share + sum(p for _, p in rest)
    return {
        "first": _mosaic(first, configs, gen),
        "second": _binary(direction, rest, configs, gen),
        "direction": direction,
        "splitPercentage": round(100.0 * share / total, 3),
    }


# ---- files -----------------------------------------------------------------------------
def render(node: Node = DASHBOARD) -> dict[str, str]:
    """File name -> text of every generation's layout file."""
    return {g.file_name: json.dumps(classic_layout(node, g), indent=2) + "\n" for g in GENERATIONS.values()}


def write_layouts(folder: Path | None = None) -> list[Path]:
    """Write every file into ``folder`` (default ``configs/foxglove``); returns their paths."""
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
