"""One Monte Carlo batch cut into chunks of vehicles and flown on an :class:`Executor`.

Each vehicle's noise comes from its own generator (station.review.batch), so a vehicle flies
the same alone, in one batch or in a chunk on another machine: the joined result equals the
single batch's. Used by ``compare --runs N --workers/--cluster`` and the results generator.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from station.config.controller import ControllerConfig
from station.config.mission import MissionConfig
from station.review.batch import BatchResult, BatchSettings, VehicleCase, run_batch
from station.sweep.engine import Executor
from vehicle.params import VehicleParams

DEFAULT_CHUNK = 100  # vehicles per task: large enough that numpy's per-call cost is amortised

# BatchResult fields laid out (T, N, ...) and (N,); everything else is shared by the chunks.
_PER_TICK_AND_VEHICLE = ("position", "estimate", "s", "k", "force", "commands", "saturated")
_PER_VEHICLE = ("failsafe_events",)


@dataclass(frozen=True, slots=True)
class Chunk:
    mission: MissionConfig
    controller: ControllerConfig
    cases: tuple[VehicleCase, ...]
    settings: BatchSettings
    nominal: VehicleParams
    duration_s: float | None


def fly_chunk(chunk: Chunk) -> BatchResult:
    return run_batch(chunk.mission, chunk.controller, chunk.cases, chunk.settings, nominal=chunk.nominal, duration_s=chunk.duration_s)


def join_results(parts: Sequence[BatchResult]) -> BatchResult:
    """Chunks (in vehicle order) joined into one BatchResult along the vehicle axis."""
    first = parts[0]
    joined: dict[str, Any] = {}
    for f in dataclasses.fields(first):
        values = [getattr(p, f.name) for p in parts]
        if f.name in _PER_TICK_AND_VEHICLE:
            joined[f.name] = np.concatenate(values, axis=1)
        elif f.name == "attitude":  # (T, N, 2) or None (a plant without roll/pitch)
            joined[f.name] = None if values[0] is None else np.concatenate(values, axis=1)
        elif f.name in _PER_VEHICLE:
            joined[f.name] = np.concatenate(values, axis=0)
        else:
            joined[f.name] = values[0]
    return BatchResult(**joined)


def run_batch_on(
    executor: Executor,
    mission: MissionConfig,
    controller: ControllerConfig,
    cases: Sequence[VehicleCase],
    settings: BatchSettings,
    *,
    nominal: VehicleParams,
    duration_s: float | None = None,
    chunk: int = DEFAULT_CHUNK,
) -> BatchResult:
    """:func:`station.review.batch.run_batch` over ``cases``, cut into chunks of ``chunk``
    vehicles run as tasks on ``executor``; the result is in the order of ``cases``."""
    if chunk < 1:
        raise ValueError(f"chunk = {chunk}: expected at least one vehicle per task")
    cases = list(cases)
    payloads = {
        f"{i:06d}": Chunk(mission, controller, tuple(cases[i : i + chunk]), settings, nominal, duration_s)
        for i in range(0, len(cases), chunk)
    }
    done = dict(executor.map(fly_chunk, payloads))
    return join_results([done[k] for k in sorted(done)])
