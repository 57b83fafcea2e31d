"""The ``[faults]`` section: which faults :class:`drivers.faults.FaultyDriver` injects, and when.

A plan is a list of scheduled faults and, optionally, random ones drawn from a seed; the same
seed gives the same faults at the same times. Times are seconds of station clock from the
first read the wrapper sees (the run's start). In a station file or in ``--faults F.toml``::

    [faults]
    seed = 7

    [[faults.fault]]
    kind = "stale"          # stale | nan | frozen | spike | dropout | heading_jump | latency |
    signal = "depth"        #   link_down | link_up | read_error | write_error | clock_stall | hang
    start_s = 20.0
    duration_s = 3.0

    [faults.random]          # optional: faults drawn from the seed
    kinds = ["stale:depth", "link_down", "read_error"]
    mean_interval_s = 60.0
    duration_s = [1.0, 4.0]
    until_s = 7200.0

Every kind, what it does to the link, and what the station does about it: docs/safety.md.
"""

from __future__ import annotations

import random
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

FaultKind = Literal[
    "stale", "nan", "frozen", "spike", "dropout", "heading_jump", "latency",
    "link_down", "link_up", "read_error", "write_error", "clock_stall", "hang",
]
Signal = Literal["depth", "heading", "dvl"]
SIGNAL_KINDS = frozenset({"stale", "nan", "frozen", "spike"})  # these need a signal
KINDS: tuple[str, ...] = FaultKind.__args__  # type: ignore[attr-defined]
SIGNALS: tuple[str, ...] = Signal.__args__  # type: ignore[attr-defined]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class FaultSpec(_Model):
    """One fault, active from ``start_s`` for ``duration_s`` seconds of station time.

    spike_size: added to the signal on spiking samples (m for depth, deg for heading, m/s for DVL).
    probability: chance per read (spike) or per call (read_error, write_error) while active.
    jump_deg: heading_jump offset. delay_s: latency of every measurement.
    burst_s, period_s: dropout: the DVL reports invalid for burst_s out of every period_s.
    link_timeout_s: link_down: how long the wrapped driver takes to call the link lost.
    vehicle_timeout_s: link_up: the vehicle's own command timeout (it goes neutral after it).
    hang_s: hang: a read that blocks this long (wall time), once, at the start.
    """

    kind: FaultKind
    signal: Signal | None = None
    start_s: float = Field(ge=0.0)
    duration_s: float = Field(default=1.0e9, gt=0.0)
    spike_size: float = 5.0
    probability: float = Field(default=1.0, gt=0.0, le=1.0)
    jump_deg: float = 90.0
    delay_s: float = Field(default=0.3, gt=0.0, le=60.0)
    burst_s: float = Field(default=0.5, gt=0.0)
    period_s: float = Field(default=2.0, gt=0.0)
    link_timeout_s: float = Field(default=0.5, ge=0.0)
    vehicle_timeout_s: float = Field(default=0.5, ge=0.0)
    hang_s: float = Field(default=0.2, gt=0.0, le=10.0)

    @model_validator(mode="after")
    def _signal_when_needed(self) -> FaultSpec:
        if self.kind in SIGNAL_KINDS and self.signal is None:
            raise ValueError(f"signal = <missing>: a {self.kind} fault needs a signal: depth, heading or dvl")
        if self.kind == "dropout" and self.signal not in (None, "dvl"):
            raise ValueError(f"signal = {self.signal!r}: a dropout fault is of the DVL (signal = \"dvl\" or none)")
        if self.kind not in SIGNAL_KINDS | {"dropout"} and self.signal is not None:
            raise ValueError(f"signal = {self.signal!r}: a {self.kind} fault takes no signal")
        if self.kind == "dropout" and self.burst_s >= self.period_s:
            raise ValueError(f"burst_s = {self.burst_s}: expected less than period_s ({self.period_s})")
        return self

    @property
    def end_s(self) -> float:
        return self.start_s + self.duration_s

    @property
    def label(self) -> str:
        return f"{self.kind}:{self.signal}" if self.signal else self.kind

    def active(self, t_s: float) -> bool:
        return self.start_s <= t_s < self.end_s


def parse_label(text: str) -> tuple[str, str | None]:
    """``"stale:depth"`` -> ("stale", "depth"); ``"link_down"`` -> ("link_down", None)."""
    kind, _, signal = text.partition(":")
    return kind, (signal or None)


class RandomFaults(_Model):
    """Faults drawn from the plan's seed: kinds as ``kind`` or ``kind:signal`` labels; the gaps
    between faults exponential with ``mean_interval_s`` (at least ``min_gap_s``, so that the
    station can recover in between); each lasting uniformly within ``duration_s``."""

    kinds: list[str] = Field(min_length=1)
    mean_interval_s: float = Field(default=60.0, gt=0.0)
    min_gap_s: float = Field(default=10.0, ge=0.0)
    duration_s: tuple[float, float] = (1.0, 4.0)
    start_s: float = Field(default=10.0, ge=0.0)
    until_s: float = Field(gt=0.0)

    @model_validator(mode="after")
    def _valid(self) -> RandomFaults:
        for label in self.kinds:
            kind, signal = parse_label(label)
            if kind not in KINDS:
                raise ValueError(f"kinds = {label!r}: unknown fault kind; expected one of {', '.join(KINDS)}")
            if signal is not None and signal not in SIGNALS:
                raise ValueError(f"kinds = {label!r}: unknown signal; expected depth, heading or dvl")
            if kind in SIGNAL_KINDS and signal is None:
                raise ValueError(f"kinds = {label!r}: a {kind} fault needs a signal, e.g. {kind}:depth")
        lo, hi = self.duration_s
        if not 0.0 < lo <= hi:
            raise ValueError(f"duration_s = [{lo}, {hi}]: expected 0 < shortest <= longest")
        return self


class FaultPlan(_Model):
    """What to inject: ``fault`` (scheduled) and ``random`` (drawn from ``seed``)."""

    seed: int = Field(default=0, ge=0)
    fault: list[FaultSpec] = Field(default_factory=list)
    random: RandomFaults | None = None

    def schedule(self) -> list[FaultSpec]:
        """Every fault of the run, scheduled and drawn, by start time (deterministic)."""
        faults = list(self.fault)
        r = self.random
        if r is not None:
            rng = random.Random(self.seed)
            t = r.start_s
            while True:
                t += max(r.min_gap_s, rng.expovariate(1.0 / r.mean_interval_s))
                if t >= r.until_s:
                    break
                kind, signal = parse_label(rng.choice(r.kinds))
                duration = rng.uniform(*r.duration_s)
                faults.append(FaultSpec(kind=kind, signal=signal, start_s=t, duration_s=duration))  # type: ignore[arg-type]
                t += duration
        return sorted(faults, key=lambda f: f.start_s)

    @property
    def empty(self) -> bool:
        return not self.fault and self.random is None
