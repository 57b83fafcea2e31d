"""Where the shipped configuration lives.

The project is installed editable (``pip install -e .``), so the ``configs/`` folder beside
the packages is the source of truth. ``ROV_STATION_CONFIGS`` points elsewhere when set.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def config_dir() -> Path:
    return Path(os.environ.get("ROV_STATION_CONFIGS", REPO_ROOT / "configs"))


def shipped(kind: str, name_or_path: str | Path, suffix: str = ".toml") -> Path:
    """Resolve ``name_or_path``: an existing path as given, else ``configs/<kind>/<name><suffix>``."""
    path = Path(name_or_path)
    if path.suffix or path.is_file() or len(path.parts) > 1:
        return path
    return config_dir() / kind / f"{name_or_path}{suffix}"
