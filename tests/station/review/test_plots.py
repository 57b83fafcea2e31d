"""Every figure function writes a PNG that matplotlib can read back at its size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib import image

from station.review import plots

T = 200


def _png_ok(path: Path) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = image.imread(path)
    assert pixels.shape[0] > 100 and pixels.shape[1] > 100
    assert pixels.std() > 0.01  # something was drawn


def test_run_figures(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 4.0, T)
    a4 = rng.standard_normal((T, 4))
    written = [
        plots.tracking(tmp_path / "a" / "tracking.png", t, a4, a4 + 0.1),
        plots.errors(tmp_path / "errors.png", t, a4),
        plots.sliding(tmp_path / "sliding.png", t, a4, np.abs(a4)),
        plots.thrusters(tmp_path / "thrusters.png", t, np.tanh(rng.standard_normal((T, 8))), [f"T{i}" for i in range(8)]),
        plots.loop_timing(tmp_path / "loop.png", t, np.full(T, 3e-5), np.abs(a4[:, 0]) * 1e-4),
    ]
    for path in written:
        _png_ok(path)


def test_comparison_figures(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 4.0, T)
    band = np.sort(rng.standard_normal((3, T, 4)), axis=0)
    written = [
        plots.envelopes(tmp_path / "env.png", t, {"fsmc": band, "pid": band * 2}, axes_shown=(0, 3)),
        plots.axis_comparison(tmp_path / "fig4.png", t, {"fsmc": t, "smc": -t}, 0, "north error"),
        plots.axis_comparison(tmp_path / "fig5.png", t, {"fsmc": t}, 3, "yaw", reference=t, error=False),
        plots.gains(tmp_path / "k.png", t, {"fsmc": np.abs(band[1]), "smc": np.ones((T, 4))}),
    ]
    for path in written:
        _png_ok(path)
