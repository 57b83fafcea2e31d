"""Reading named vehicle parameters with PARAM_REQUEST_READ, without blocking anyone.

:class:`ParamFetch` keeps asking for the names the store has not received yet: every
``timeout_s`` each missing name is requested again, at most ``retries`` times in all; after
that the names still missing have *failed* (the vehicle never answered). The answers
(PARAM_VALUE) arrive on the receive thread and land in the store; :meth:`ParamFetch.poll` is
called from the ground-station service thread, so neither the station's tick nor ``open()``
waits for the vehicle. :meth:`state` is what the driver's health reports.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from drivers.mavlink.link import MavlinkLink


@dataclass(frozen=True, slots=True)
class ParamState:
    """Where the fetch stands: values read so far, names still missing, requests made."""

    values: dict[str, float]
    missing: tuple[str, ...]
    attempts: int
    retries: int
    timeout_s: float
    started: bool
    failed: bool  # every request made and timed out, some names still missing

    @property
    def complete(self) -> bool:
        return not self.missing

    def blocker(self) -> str:
        """The arm blocker while names are missing ("" when complete)."""
        if not self.missing:
            return ""
        names = ", ".join(self.missing)
        if not self.started:
            return f"vehicle parameters not read: {names} (not requested yet)"
        if self.failed:
            return (f"vehicle parameters not read: {names} (no PARAM_VALUE after {self.attempts} "
                    f"PARAM_REQUEST_READ of {self.timeout_s:g} s each): the thruster directions cannot be "
                    "checked against the vehicle")
        return f"vehicle parameters not read yet: {names} (PARAM_REQUEST_READ attempt {self.attempts} of {self.retries})"


class ParamFetch:
    """Requests ``names`` until each arrived or ``retries`` requests of ``timeout_s`` passed."""

    def __init__(
        self,
        link: MavlinkLink,
        names: Sequence[str],
        *,
        timeout_s: float,
        retries: int,
        monotonic: Callable[[], float] = time.monotonic,
    ) -> None:
        self.link = link
        self.names = tuple(names)
        self.timeout_s = timeout_s
        self.retries = retries
        self._monotonic = monotonic
        self._lock = threading.Lock()
        self._attempts = 0
        self._next_s: float | None = None  # None: not started

    def start(self) -> None:
        """Begin (or begin again): the first requests go out at the next :meth:`poll`."""
        with self._lock:
            self._attempts = 0
            self._next_s = self._monotonic()

    def _missing(self, values: dict[str, float]) -> tuple[str, ...]:
        return tuple(n for n in self.names if n not in values)

    def poll(self) -> None:
        """Send the requests that are due (service thread)."""
        with self._lock:
            if self._next_s is None or self._attempts >= self.retries or self._monotonic() < self._next_s:
                return
            missing = self._missing(self.link.store.params())
            if not missing:
                return
            self._attempts += 1
            self._next_s = self._monotonic() + self.timeout_s
        s = self.link.settings
        mav = self.link.codec.mav
        for name in missing:
            self.link.send(mav.param_request_read_encode(s.target_system, s.target_component, name.encode(), -1))

    def due_in_s(self) -> float:
        """Seconds until :meth:`poll` has something to do (inf when nothing will be)."""
        with self._lock:
            if self._next_s is None or self._attempts >= self.retries:
                return float("inf")
            return max(0.0, self._next_s - self._monotonic())

    def key(self) -> tuple[int, int, bool]:
        """Changes whenever :meth:`state` may have (cheap: for caching what is derived from it)."""
        with self._lock:
            timed_out = self._next_s is not None and self._monotonic() >= self._next_s
            return self.link.store.params_version, self._attempts, self._attempts >= self.retries and timed_out

    def state(self) -> ParamState:
        values = self.link.store.params()
        with self._lock:
            missing = self._missing(values)
            timed_out = self._next_s is not None and self._monotonic() >= self._next_s
            return ParamState(
                values={n: values[n] for n in self.names if n in values},
                missing=missing,
                attempts=self._attempts,
                retries=self.retries,
                timeout_s=self.timeout_s,
                started=self._next_s is not None,
                failed=bool(missing) and self._attempts >= self.retries and timed_out,
            )

    def wait(self, timeout_s: float) -> ParamState:
        """Wait (not on the tick!) until complete or failed, at most ``timeout_s``."""
        deadline = self._monotonic() + timeout_s
        store = self.link.store
        while True:
            state = self.state()
            remaining = deadline - self._monotonic()
            if state.complete or state.failed or remaining <= 0:
                return state
            version = store.params_version
            store.wait_for(lambda _st: store.params_version != version, min(remaining, 0.1))
