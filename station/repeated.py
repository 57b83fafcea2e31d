"""Reporting a failure that repeats every tick without flooding the log (docs/safety.md).

A driver read that keeps failing fails at every tick (50 to 1000 a second). The operator needs
the first failure in full, then how many more there were (at most one summary per
``interval_s``), and when it recovered, with the count and how long it lasted:

    driver_error: read: ...                                   (error, the first)
    driver read still failing: 49 more in 1.0 s (last: ...)   (error, once a second)
    driver read recovered after 75 failures over 1.48 s       (info)
"""

from __future__ import annotations

import math


class RepeatedFailure:
    """The events of one operation (``what``, e.g. "driver read") that may fail every tick."""

    def __init__(self, what: str, interval_s: float = 1.0) -> None:
        self.what = what
        self.interval_s = interval_s
        self.failures = 0  # in the present run of failures
        self.total = 0  # since the start
        self._since = math.nan  # the first failure of the run
        self._summary_t = math.nan
        self._unreported = 0
        self._last = ""

    @property
    def failing(self) -> bool:
        return self.failures > 0

    def failed(self, t_s: float, text: str) -> list[tuple[str, str]]:
        """One failure at ``t_s`` (``text``: the cause); the events to log, (level, text)."""
        self.total += 1
        self._last = text
        if self.failures == 0:
            self.failures = 1
            self._since = self._summary_t = t_s
            return [("error", text)]
        self.failures += 1
        self._unreported += 1
        if t_s - self._summary_t >= self.interval_s:
            n, span = self._unreported, t_s - self._summary_t
            self._unreported, self._summary_t = 0, t_s
            return [("error", f"{self.what} still failing: {n} more in {span:.1f} s (last: {text})")]
        return []

    def succeeded(self, t_s: float) -> list[tuple[str, str]]:
        """A success at ``t_s``: the recovery event when it ends a run of failures."""
        if self.failures == 0:
            return []
        n, span = self.failures, t_s - self._since
        self.failures = self._unreported = 0
        return [("info", f"{self.what} recovered after {n} failure{'s' if n != 1 else ''} over {span:.2f} s")]
