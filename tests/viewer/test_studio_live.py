"""The live view in Foxglove Studio 1.48 (pytest -m viewer). Its own module: the log test's
module-scoped browser (tests/viewer/test_studio.py) must be closed before this one starts,
since Playwright's sync API runs one event loop per thread."""

from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.viewer.test_studio import (
    FIGURES,
    GRID_HEX,
    HULL_HEX,
    LAYOUT,
    MIN_LINE_PIXELS,
    VIEWPORT_HEIGHT,
    _free_port,
    _layout,
    _skip_reason,
    _tabs,
    _wait_listening,
)
from tests.viewer.viewer_env import chromium

pytestmark = pytest.mark.viewer


def test_the_live_view_in_studio_shows_the_same_channels(tmp_path: Path) -> None:
    """``rov-station sim --realtime --live PORT`` seen in Studio 1.48 over its WebSocket data
    source, with the same layout: every topic read, the plots and the 3D view drawn.

    Studio 1.48 offers only the subprotocol foxglove.websocket.v1, which foxglove-sdk 0.30
    refuses (Studio: "Connection failed"); tests/viewer/ws_adapter.py relays the same
    frames under the SDK's name for it (docs/viewer.md)."""
    why = _skip_reason()
    if why:
        pytest.skip(why)
    from tests.viewer.studio import hue_pixels, studio
    from tests.viewer.ws_adapter import SubprotocolRelay

    port = _free_port()
    cli = Path(sys.executable).with_name("rov-station")
    proc = subprocess.Popen(
        [str(cli), "sim", "--realtime", "--mission", "paper_northbound", "--duration", "90",
         "--live", f"127.0.0.1:{port}", "--out", str(tmp_path / "live.mcap"), "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    relay = None
    try:
        _wait_listening(port, proc, 60)
        relay = SubprotocolRelay(f"ws://127.0.0.1:{port}")
        chrome = chromium()
        assert chrome is not None
        with studio(chrome, tmp_path / "chromium-profile") as s:
            s.page.goto(f"{s.url}/?ds=foxglove-websocket&ds.url=ws://127.0.0.1:{relay.port}")
            s.wait_for(lambda: s.page.get_by_text("rov_station.State").count() > 0, 60, "the live topics")
            s.click_title("Layouts")
            s.choose_file("Import layout", LAYOUT)
            s.wait_for(lambda: s.tab(_tabs()[0][0]).count() > 0, 30, "the imported layout")
            s.click_title("Layouts")
            s.dismiss_hints()
            s.page.mouse.move(5, VIEWPORT_HEIGHT - 5)
            configs = _layout()["configById"]

            def undrawn() -> list[str]:
                """Tracking plots with no series drawn yet (live data accumulates)."""
                out = []
                for panel_id in _tabs()[0][1]:
                    image = s.png(s.panel(panel_id))
                    counts = {p["label"]: hue_pixels(image, p["color"]) for p in configs[panel_id]["paths"]}
                    if max(counts.values()) < MIN_LINE_PIXELS:
                        out.append(f"{panel_id} {counts}")
                return out

            deadline = time.monotonic() + 120
            while undrawn() and time.monotonic() < deadline:
                s.page.wait_for_timeout(1000)
            s.page.screenshot(path=str(FIGURES / "live.png"))
            problems = [line for line in s.console if re.search(r"Player problem|Error in topic|without prior channel info", line)]
            assert problems == [], problems[:5]
            assert relay.clients >= 1
            assert undrawn() == []
            image = s.png(s.panel("3D!vehicle"))
            from tests.viewer.studio import hue_mask

            hull_y, _ = np.nonzero(hue_mask(image, HULL_HEX, tolerance_deg=6, min_saturation=0.8))
            grid_y, _ = np.nonzero(hue_mask(image, GRID_HEX, tolerance_deg=6, min_saturation=0.6))
            assert hull_y.size > 300 and grid_y.size > 300
            assert np.percentile(grid_y, 95) < np.percentile(hull_y, 5)
    finally:
        if relay is not None:
            relay.close()
        proc.terminate()
        proc.communicate(timeout=60)
