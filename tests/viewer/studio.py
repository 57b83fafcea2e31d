"""Drives Foxglove Studio 1.48 in headless Chromium as a reviewer does: open a local .mcap,
import the shipped layout, look at each tab. Used by ``test_studio.py``.

Studio is the prebuilt bundle of the npm package ``@foxglove/studio-base@1.48.0``, hosted
by ``host/`` (React 17, as packages/studio-web hosts it) and served on 127.0.0.1 by
:class:`StaticServer`. Chromium is Debian's (``/usr/bin/chromium``); Playwright only drives it.
"""

from __future__ import annotations

import io
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tests.viewer.studio_server import StaticServer
from tests.viewer.viewer_env import studio_base, viewer_dir

HOST = Path(__file__).with_name("host")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
VIEWPORT = {"width": 1600, "height": 1000}


@dataclass
class Session:
    page: Any  # playwright.sync_api.Page
    url: str
    console: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)

    def click_title(self, title: str) -> None:
        self.page.locator(f"button[title='{title}']").first.click()

    def choose_file(self, button_title: str | None, path: Path, *, text: str | None = None) -> None:
        """Click a button that opens Studio's file picker and pick ``path`` in it."""
        with self.page.expect_file_chooser(timeout=15_000) as chooser:
            if text is not None:
                self.page.get_by_text(text).first.click()
            else:
                self.page.locator(f"button[title='{button_title}']").first.click()
        chooser.value.set_files(str(path))

    def wait_for(self, condition: Any, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
            self.page.wait_for_timeout(200)

    def tab(self, title: str) -> Any:
        """The tab of that title in a Tab panel."""
        return self.page.locator(f"[data-testid='toolbar-tab'][title='{title}']").first

    def dismiss_hints(self) -> None:
        """Close the 3D panel's first-use hint ("Open settings to configure topics and layers")."""
        hint = self.page.get_by_text("Open settings to configure topics and layers")
        if hint.count():
            hint.first.locator("xpath=..").locator("button").first.click()
            self.page.wait_for_timeout(300)

    def settle(self, timeout_s: float = 45.0, quiet_s: float = 2.0) -> None:
        """Wait until the page stops changing for ``quiet_s`` (the plots have loaded every block)."""
        deadline = time.monotonic() + timeout_s
        last, since = b"", time.monotonic()
        while time.monotonic() < deadline:
            shot = self.page.screenshot()
            if shot != last:
                last, since = shot, time.monotonic()
            elif time.monotonic() - since >= quiet_s:
                return
            self.page.wait_for_timeout(400)
        raise AssertionError(f"the page kept changing for {timeout_s} s")

    def panel(self, panel_id: str) -> Any:
        return self.page.locator(f"[data-testid='panel-mouseenter-container {panel_id}']")

    def png(self, locator: Any) -> Any:
        """A PIL image of what ``locator`` shows now."""
        from PIL import Image

        return Image.open(io.BytesIO(locator.screenshot())).convert("RGB")


@contextmanager
def studio(chromium: str, profile: Path) -> Iterator[Session]:
    """Studio loaded in a fresh Chromium profile; yields once the app has rendered."""
    from playwright.sync_api import sync_playwright

    node_modules = viewer_dir() / "node_modules"
    server = StaticServer(
        {
            "/": HOST,
            "/studio/": studio_base(),
            "/vendor/": node_modules / "react" / "umd",
            "/vendor2/": node_modules / "react-dom" / "umd",
        }
    )
    try:
        with sync_playwright() as pw:
            context = pw.chromium.launch_persistent_context(
                str(profile), executable_path=chromium, headless=True, args=CHROMIUM_FLAGS, viewport=VIEWPORT
            )
            try:
                page = context.new_page()
                session = Session(page, server.url)
                page.on("console", lambda m: session.console.append(f"{m.type}: {m.text}"))
                page.on("pageerror", lambda e: session.page_errors.append(str(e)))
                context.on("requestfailed", lambda r: session.failed_requests.append(f"{r.url} {r.failure}"))
                context.on("response", lambda r: r.status >= 400 and session.failed_requests.append(f"{r.status} {r.url}"))
                page.goto(server.url + "/")
                session.wait_for(lambda: any("App rendered" in line for line in session.console), 90, "Studio to render")
                yield session
            finally:
                context.close()
    finally:
        server.close()


def pixels_near(image: Any, rgb: tuple[int, int, int], tolerance: int = 40) -> np.ndarray:
    """Row (y) and column (x) indices, shape (2, n), of the pixels within ``tolerance`` (per
    channel) of ``rgb``."""
    arr = np.asarray(image, dtype=np.int16)
    mask = (np.abs(arr - np.array(rgb, dtype=np.int16)) <= tolerance).all(axis=2)
    return np.array(np.nonzero(mask))


def hex_rgb(color: str) -> tuple[int, int, int]:
    color = color.lstrip("#")
    return int(color[0:2], 16), int(color[2:4], 16), int(color[4:6], 16)


def _hsv(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (degrees), saturation and value (0..1) of an (..., 3) RGB array of 0..255."""
    rgb = arr.astype(float) / 255.0
    mx, mn = rgb.max(axis=-1), rgb.min(axis=-1)
    delta = mx - mn
    safe = np.where(delta == 0, 1.0, delta)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    hue = np.where(mx == r, ((g - b) / safe) % 6, np.where(mx == g, (b - r) / safe + 2, (r - g) / safe + 4)) * 60.0
    sat = np.where(mx == 0, 0.0, delta / np.where(mx == 0, 1.0, mx))
    return np.where(delta == 0, -1.0, hue), sat, mx


def hue_mask(image: Any, color: str, tolerance_deg: float = 12.0, min_saturation: float = 0.35) -> np.ndarray:
    """Boolean (height, width) mask of the pixels with the hue of ``color`` (saturated, not near
    black). Shading and the plot's dark point borders change a colour's brightness, not its hue."""
    hue0, _, _ = _hsv(np.array(hex_rgb(color)))
    hue, sat, val = _hsv(np.asarray(image))
    diff = np.abs((hue - float(hue0) + 180.0) % 360.0 - 180.0)
    mask: np.ndarray = (diff <= tolerance_deg) & (sat >= min_saturation) & (val >= 0.2) & (hue >= 0)
    return mask


def hue_pixels(image: Any, color: str, tolerance_deg: float = 12.0) -> int:
    """How many pixels have the hue of ``color`` (see :func:`hue_mask`)."""
    return int(hue_mask(image, color, tolerance_deg).sum())
