"""Clocks the loop runs on. A Clock has ``now()`` and ``sleep_until(t)``; the loop never
reads time any other way, so the same loop code runs in real time or in lockstep."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol


class Clock(Protocol):
    realtime: bool

    def now(self) -> float:
        """Seconds on this clock (monotonic)."""
        ...

    def sleep_until(self, t_s: float) -> None:
        """Return once ``now() >= t_s`` (or immediately if it already is)."""
        ...


class RealClock:
    """The monotonic clock, zeroed at construction. Sleeping is plain ``time.sleep``: the
    loop measures the lateness that results instead of hiding it with a busy-wait."""

    realtime = True

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._t0

    def sleep_until(self, t_s: float) -> None:
        remaining = t_s - self.now()
        if remaining > 0.0:
            time.sleep(remaining)


class LockstepClock:
    """Simulated time: ``sleep_until`` advances the simulation to ``t_s`` instead of waiting.

    ``advance(t_s)`` is called with each new time (the sim driver's ``advance_to``), so a
    mission runs as fast as the computer can step it, with the very same loop code.
    """

    realtime = False

    def __init__(self, advance: Callable[[float], None] | None = None, start_s: float = 0.0) -> None:
        self._t = start_s
        self._advance = advance

    def bind(self, advance: Callable[[float], None]) -> None:
        """Set what advances the simulation (the driver exists only after the clock)."""
        self._advance = advance

    def now(self) -> float:
        return self._t

    def sleep_until(self, t_s: float) -> None:
        if t_s <= self._t:
            return
        if self._advance is not None:
            self._advance(t_s)
        self._t = t_s
