"""What the results page is made of and what it shows (shared by the runner,
:mod:`station.review.results`, and the page, :mod:`station.review.results_page`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from station.paths import REPO_ROOT, config_dir
from station.review.batch import BatchSettings
from station.review.compare import CompareResult, ControllerSpec
from station.review.ensemble import EnsembleSpread
from station.review.observer import BANDWIDTHS
from station.review.tuning import TuningSettings

COMMAND = "python -m station.review.results"
MISSIONS = ("paper_northbound", "paper_yaw", "depth_step")
KINDS = ("fsmc", "smc", "pid")
CROSSCHECK_MISSION = "paper_yaw"
DEADBAND_VEHICLES = 6  # nominal vehicles of the dead-band study (each its own noise)


@dataclass(frozen=True)
class ResultsConfig:
    """What the page is made of. ``duration_s`` truncates every mission (for a quick look;
    the committed page uses the missions' own durations)."""

    docs: Path = REPO_ROOT / "docs"
    tuned_dir: Path = field(default_factory=lambda: config_dir() / "controllers")  # the shipped files
    vehicle: str = "bluerov2_heavy"
    sim_vehicle: str | None = None  # what the plant flies (None: ``vehicle``); the station's model stays ``vehicle``
    station: str = "sim"
    runs: int = 200
    perturb: float = 0.3
    current_m_s: float = 0.1
    spread: EnsembleSpread = field(default_factory=EnsembleSpread)
    off_design: tuple[float, float, float] = (0.6, 1.3, 0.2)  # damping factor, mass factor, current m/s
    alternatives: tuple[str, ...] = ("bluerov2_heavy_wu2018", "bluerov2")
    fixed_k_runs: int = 100
    observer_runs: int = 50
    observer_bandwidths: tuple[float, ...] = BANDWIDTHS  # rad/s
    seed: int = 1
    tune: bool = False
    tune_axes: tuple[str, ...] | None = None  # with tune: only these axes (None: every one)
    # the Heavy's surge/sway force limit: station/review/tuning.py's docstring has the measurement
    tuning: TuningSettings = TuningSettings(
        random_per_gain=3, refine_per_gain=3, max_widenings=5, vehicles=8, horizontal_force_limit_n=70.0
    )
    duration_s: float | None = None
    crosscheck: bool = True

    @property
    def figures(self) -> Path:
        return self.docs / "figures"


@dataclass
class Results:
    """Everything the page shows."""

    config: ResultsConfig
    batch: BatchSettings
    tuning: dict[str, Any]
    specs: list[ControllerSpec]
    comparisons: dict[str, dict[str, CompareResult]]
    chattering: CompareResult | None
    crosscheck: dict[str, Any] | None
    wall_s: dict[str, float]
    off_design: dict[str, CompareResult] = field(default_factory=dict)  # mission -> result
    alternatives: dict[str, dict[str, CompareResult]] = field(default_factory=dict)  # vehicle -> mission -> result
    fixed_k: dict[str, CompareResult] = field(default_factory=dict)  # mission -> fsmc vs the same surface, fixed k
    deadband: list[dict[str, Any]] = field(default_factory=list)
    observer: dict[str, Any] = field(default_factory=dict)  # station.review.observer
