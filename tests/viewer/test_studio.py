"""A run log reviewed in a real viewer: Foxglove Studio 1.48 in headless Chromium opens a fresh
``rov-station sim`` log and imports the shipped layout the way the README says, and shows
every topic with no problem, a line in every plot, every panel titled, and the vehicle
under the surface grid in 3D. Screenshots of each tab go to docs/figures/viewer/.

Marked ``viewer`` (not in the default run): ``pytest -m viewer``; ``.ci/run`` installs
Chromium, the npm packages and Playwright, then runs it.
"""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from station.logging.foxglove_messages import HULL_RGBA
from station.logging.layout import GENERATIONS, GRID_COLOR
from station.paths import REPO_ROOT
from tests.viewer.viewer_env import chromium, missing_studio

pytestmark = pytest.mark.viewer
VIEWPORT_HEIGHT = 1000

LAYOUT = REPO_ROOT / "configs" / "foxglove" / GENERATIONS["foxglove-1x-lichtblick"].file_name
FIGURES = REPO_ROOT / "docs" / "figures" / "viewer"
GRID_HEX = GRID_COLOR
HULL_HEX = "#" + "".join(f"{round(255 * HULL_RGBA[c]):02x}" for c in "rgb")
# Studio 1.48's Log panel puts its filter bar where other panels show their title (the title
# is in the layout, and shows in the panel's settings); every other panel shows it.
HEADER_WITHOUT_TITLE = ("RosOut!",)
MIN_LINE_PIXELS = 250  # a series drawn across the plot covers more; its legend swatch about 64


def _skip_reason() -> str | None:
    if chromium() is None:
        return "Chromium is not installed (.ci/run installs Debian's chromium package; set ROV_STATION_CHROMIUM to another binary)"
    why = missing_studio()
    if why:
        return why
    try:
        import PIL  # noqa: F401
        import playwright  # noqa: F401
    except ImportError as exc:
        return f"{exc.name} is not installed (pip install -e '.[viewer]')"
    return None


def _layout() -> dict[str, Any]:
    data: dict[str, Any] = json.loads(LAYOUT.read_text(encoding="utf-8"))
    return data


def _leaves(node: Any) -> Iterator[str]:
    if isinstance(node, str):
        yield node
    else:
        yield from _leaves(node["first"])
        yield from _leaves(node["second"])


def _tabs() -> list[tuple[str, list[str]]]:
    """(tab title, panel ids on it) of the layout's tab panel."""
    configs = _layout()["configById"]
    (tab_key,) = [k for k in configs if k.startswith("Tab!")]
    return [(t["title"], list(_leaves(t["layout"]))) for t in configs[tab_key]["tabs"]]


def _side_panels() -> list[str]:
    return [k for k in _leaves(_layout()["layout"]) if not k.startswith("Tab!")]


def _slug(title: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


@pytest.fixture(scope="module")
def studio_with_run(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    why = _skip_reason()
    if why:
        pytest.skip(why)
    from tests.viewer.studio import studio

    tmp = tmp_path_factory.mktemp("viewer")
    run = tmp / "first.mcap"
    cli = Path(sys.executable).with_name("rov-station")
    subprocess.run(
        [str(cli), "sim", "--mission", "paper_northbound", "--duration", "30", "--out", str(run)],
        check=True, capture_output=True, timeout=600,
    )
    chrome = chromium()
    assert chrome is not None
    with studio(chrome, tmp / "chromium-profile") as s:
        # README: Open local file, pick the .mcap ...
        s.choose_file(None, run, text="Open local file")
        s.wait_for(lambda: s.page.get_by_text("rov_station.State").count() > 0, 60, "the log's topics")
        # ... then Layouts -> Import layout, pick the layout for Foxglove 1.x / Lichtblick.
        s.click_title("Layouts")
        s.choose_file("Import layout", LAYOUT)
        first_tab = _tabs()[0][0]
        s.wait_for(lambda: s.tab(first_tab).count() > 0, 30, "the imported layout")
        s.click_title("Layouts")  # close the sidebar, as a reviewer would to see the dashboard
        for _ in range(5):  # a little into the run: every topic has had its first message
            s.click_title("Seek forward")
            s.page.wait_for_timeout(200)
        s.dismiss_hints()
        s.settle()
        yield s


def test_every_topic_loads_with_no_problem(studio_with_run: Any) -> None:
    s = studio_with_run
    s.click_title("Data source")
    s.page.wait_for_timeout(500)
    sidebar = s.page.get_by_text("Problems", exact=True).first
    sidebar.click()
    s.page.wait_for_timeout(500)
    text = s.page.locator("body").inner_text()
    s.click_title("Data source")
    print(text[:2000])
    problems = [line for line in s.console if re.search(r"Error in topic|without prior channel info|Unsupported type|Cannot", line)]
    assert problems == [], problems[:5]
    assert s.page_errors == []
    assert "No problems found" in text or "no problems" in text.lower()


def test_each_tab_titles_every_panel_and_draws_every_plot(studio_with_run: Any) -> None:
    s = studio_with_run
    configs = _layout()["configById"]
    FIGURES.mkdir(parents=True, exist_ok=True)
    empty: list[str] = []
    untitled: list[str] = []
    for title, panels in _tabs():
        s.tab(title).click()
        s.page.evaluate("window.getSelection().removeAllRanges()")
        s.page.mouse.move(5, VIEWPORT_HEIGHT - 5)
        s.settle()
        s.page.screenshot(path=str(FIGURES / f"{_slug(title)}.png"))
        for panel_id in panels + _side_panels():
            cfg = configs[panel_id]
            locator = s.panel(panel_id)
            assert locator.count() == 1, f"{title}: panel {panel_id} is not on screen"
            if not panel_id.startswith(HEADER_WITHOUT_TITLE) and cfg["foxglovePanelTitle"] not in locator.inner_text():
                untitled.append(f"{title}: {panel_id}")
            if panel_id.startswith("Plot!"):
                from tests.viewer.studio import hue_pixels

                image = s.png(locator)
                counts = {p["label"]: hue_pixels(image, p["color"]) for p in cfg["paths"]}
                print(title, panel_id, counts)
                if max(counts.values()) < MIN_LINE_PIXELS:
                    empty.append(f"{title}: {panel_id} {counts}")
    assert untitled == []
    assert empty == []


def test_3d_panel_shows_the_vehicle_under_the_surface_grid(studio_with_run: Any) -> None:
    from tests.viewer.studio import hue_mask

    s = studio_with_run
    s.tab(_tabs()[0][0]).click()
    s.settle()
    image = s.png(s.panel("3D!vehicle"))
    image.save(FIGURES / "3d.png")
    hull_y, _ = np.nonzero(hue_mask(image, HULL_HEX, tolerance_deg=6, min_saturation=0.8))
    grid_y, _ = np.nonzero(hue_mask(image, GRID_HEX, tolerance_deg=6, min_saturation=0.6))
    assert hull_y.size > 300, f"the vehicle model is not drawn ({hull_y.size} hull pixels)"
    assert grid_y.size > 300, f"the surface grid is not drawn ({grid_y.size} grid pixels)"
    # image rows grow downwards: the surface is drawn above the vehicle
    assert np.percentile(grid_y, 95) < np.percentile(hull_y, 5), (
        f"grid rows {np.percentile(grid_y, [5, 95])}, hull rows {np.percentile(hull_y, [5, 95])}"
    )


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _wait_listening(port: int, proc: subprocess.Popen[str], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"rov-station sim --live exited early: {proc.communicate()[0][-2000:]}")
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.2)
    raise AssertionError(f"the live server did not listen on {port} within {timeout_s} s")
