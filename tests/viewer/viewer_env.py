"""Where the viewer's npm packages are, for the tests that run the viewer's own code.

``.ci/run`` installs ``@foxglove/studio-base@1.48.0`` (Foxglove Studio 1.48's prebuilt
bundle), React 17 and Playwright's Python package at install time, into
``$ROV_STATION_VIEWER_DIR`` (default ``~/.cache/rov-station/viewer``, outside the repo).
Nothing is downloaded at test time: a test whose tools are missing skips and says which.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

STUDIO_VERSION = "1.48.0"


def viewer_dir() -> Path:
    return Path(os.environ.get("ROV_STATION_VIEWER_DIR", Path.home() / ".cache" / "rov-station" / "viewer"))


def studio_base() -> Path:
    return viewer_dir() / "node_modules" / "@foxglove" / "studio-base"


def missing_studio() -> str | None:
    """Why the Studio package cannot be used here, or None when it can."""
    pkg = studio_base()
    if not (pkg / "assets" / "index.js").is_file():
        return (
            f"@foxglove/studio-base@{STUDIO_VERSION} is not installed in {viewer_dir()} "
            "(.ci/run installs it with npm; set ROV_STATION_VIEWER_DIR to use another folder)"
        )
    return None


def node() -> str | None:
    return shutil.which("node")


def chromium() -> str | None:
    """Debian's Chromium (the Playwright tests never download a browser)."""
    for name in (os.environ.get("ROV_STATION_CHROMIUM", ""), "/usr/bin/chromium", "/usr/bin/chromium-browser"):
        if name and Path(name).is_file() and os.access(name, os.X_OK):
            return name
    return None
