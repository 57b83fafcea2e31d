"""One command path: what an operator asks for, who asked, and what came of it.

The console, Foxglove clients (``--live``) and the gamepad all post :class:`Request` s into
the loop's one queue (:meth:`station.loop.ControlLoop.submit`), each tagged with its
source. The loop applies them at the start of its next tick and answers each with an
:class:`Outcome` on the request's :class:`Ticket`: accepted, refused with the reason, or, for
arm and disarm, the vehicle's acknowledgement or its absence. The rules of who may command
(docs/operator.md) are :class:`ControlArbiter`, a small pure state machine:

- ``estop`` from any source is always applied, first among the requests of its tick;
- one source holds control at a time; a source that holds nothing takes control with its
  first command when nobody holds it, and otherwise only with an explicit ``take``
  (``script``, the station's own command-line flags such as ``--arm``, needs no control);
- every command and its outcome is logged with its source.

Nothing here imports the loop; the loop imports this module.
"""

from __future__ import annotations

import itertools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from station.config.mission import MissionConfig

SOURCES = ("console", "live", "gamepad", "script")
KINDS = (
    "arm", "disarm", "hold", "setpoint", "mission", "estop", "reset_estop", "clear_failsafe", "stop",
    "take", "release", "controller", "manual", "pilot", "invalid",
)
# Commands any source may give, holder or not.
ANY_SOURCE = frozenset({"estop", "take"})
# Short names for the console's lines (reset_estop -> reset).
DISPLAY = {"reset_estop": "reset", "clear_failsafe": "clear"}


@dataclass(frozen=True, slots=True)
class Request:
    """An operator request, applied at the start of the next tick.

    targets: (north m, east m, depth m, heading rad), None = unchanged (``setpoint``).
    mission: the loaded mission (``mission``). name: the live parameter this request sets
    (station/live/params.py), if any. value: for ``controller``, (ControllerConfig,
    Controller) built off the tick's thread; for ``invalid`` (a command that failed its
    checks before reaching the loop, logged and answered like any other), the reason.
    source: who asked: console | live | gamepad | script.
    """

    kind: str  # one of KINDS
    targets: tuple[float | None, float | None, float | None, float | None] = (None, None, None, None)
    mission: MissionConfig | None = None
    source: str = "script"
    name: str = ""
    value: Any = None

    @property
    def label(self) -> str:
        """The command as an operator would name it (``reset``, ``set setpoint.depth_m``)."""
        base = DISPLAY.get(self.kind, self.kind)
        if self.kind == "invalid":
            return self.name
        if self.name:
            return f"set {self.name}"
        if self.kind == "mission" and self.mission is not None:
            return f"mission {self.mission.name}"
        return base


@dataclass(frozen=True, slots=True)
class Outcome:
    """What became of a request.

    status: ``accepted`` (applied), ``refused`` (not applied; ``text`` says why),
    ``acked`` (arm/disarm acknowledged by the vehicle), ``no_ack`` (sent, but the vehicle's
    acknowledgement never came or it said no; ``text`` has the driver's reason).
    """

    status: str
    text: str

    @property
    def ok(self) -> bool:
        return self.status in ("accepted", "acked")


def accepted(text: str) -> Outcome:
    return Outcome("accepted", text)


def refused(text: str) -> Outcome:
    return Outcome("refused", text)


@dataclass(frozen=True, slots=True)
class SetpointLimits:
    """What a setpoint may ask for: depth 0..max_depth_m (m, down), north and east within
    +-max_horizontal_m of the origin (m); heading any finite angle (wrapped)."""

    max_depth_m: float = 300.0
    max_horizontal_m: float = 1000.0


AXIS_LABELS = ("north", "east", "depth", "heading")


def check_targets(
    targets: tuple[float | None, float | None, float | None, float | None],
    limits: SetpointLimits = SetpointLimits(),
) -> str | None:
    """None when every given target (north m, east m, depth m, heading rad) is sane, else
    the reason naming the first that is not, with what was expected."""
    if len(targets) != 4:
        return f"expected 4 targets (north, east, depth, heading), got {len(targets)}"
    for name, value in zip(AXIS_LABELS, targets):
        if value is None:
            continue
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            return f"{name} {value!r}: expected a finite number"
        if name == "depth" and not 0.0 <= value <= limits.max_depth_m:
            return f"depth {value:g} m: expected 0 to {limits.max_depth_m:g} m"
        if name in ("north", "east") and abs(value) > limits.max_horizontal_m:
            return f"{name} {value:g} m: expected within +-{limits.max_horizontal_m:g} m of the origin"
    if all(v is None for v in targets):
        return "no target given"
    return None


def describe_targets(targets: tuple[float | None, float | None, float | None, float | None]) -> str:
    """``depth 1.50 m, heading 90.0 deg`` for the targets that are set."""
    parts = []
    for name, value in zip(AXIS_LABELS, targets):
        if value is not None:
            parts.append(f"heading {math.degrees(value):.1f} deg" if name == "heading" else f"{name} {value:.2f} m")
    return ", ".join(parts)


_ids = itertools.count(1)


@dataclass(eq=False)
class Ticket:
    """A request in flight; the loop resolves it exactly once, any thread may wait on it."""

    request: Request
    id: int = field(default_factory=lambda: next(_ids))
    outcome: Outcome | None = None
    _done: threading.Event = field(default_factory=threading.Event, repr=False)
    _callbacks: list[Callable[[Ticket], None]] = field(default_factory=list, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def source(self) -> str:
        return self.request.source

    def resolve(self, outcome: Outcome) -> bool:
        """Set the outcome (first call wins) and run the callbacks; False if already resolved."""
        with self._lock:
            if self.outcome is not None:
                return False
            self.outcome = outcome
            callbacks = list(self._callbacks)
        self._done.set()
        for fn in callbacks:
            fn(self)
        return True

    def on_done(self, fn: Callable[[Ticket], None]) -> None:
        """Call ``fn(ticket)`` once resolved (at once if it already is). Keep ``fn`` cheap: it
        runs on the thread that resolves, usually the tick's (queue the work elsewhere)."""
        with self._lock:
            if self.outcome is None:
                self._callbacks.append(fn)
                return
        fn(self)

    def wait(self, timeout_s: float | None = None) -> Outcome | None:
        """The outcome, or None if it has not come within ``timeout_s``."""
        self._done.wait(timeout_s)
        return self.outcome

    def line(self) -> str:
        """One console line: ``refused: arm: emergency stop is latched (reset it first)``."""
        if self.outcome is None:
            return f"pending: {self.request.label}"
        return f"{self.outcome.status}: {self.request.label}: {self.outcome.text}"


class ControlArbiter:
    """Who holds control (pure; the loop calls it on the tick's thread only).

    :meth:`decide` returns None when ``source`` may give ``kind`` now, or the reason it may
    not. It changes the holder for ``take`` and ``release`` and for the first command of a
    source while nobody holds control; :attr:`changes` collects those, as lines for the log.
    """

    def __init__(self, holder: str | None = None) -> None:
        self.holder = holder
        self.changes: list[str] = []

    def decide(self, source: str, kind: str) -> str | None:
        if kind in ("estop", "invalid") or source == "script":
            return None  # an e-stop always, from anyone; the station's own flags and tests need no control
        if kind == "take":
            if self.holder != source:
                self.changes.append(f"control: {self.holder or 'nobody'} -> {source} (take)")
                self.holder = source
            return None
        if kind == "release":
            if self.holder != source:
                return f"{source} does not hold control ({self.holder or 'nobody'} does)"
            self.changes.append(f"control: {source} -> nobody (release)")
            self.holder = None
            return None
        if self.holder is None:
            self.changes.append(f"control: nobody -> {source} (first command)")
            self.holder = source
            return None
        if self.holder != source:
            return f"control is held by {self.holder}; take control first ('take')"
        return None

    def drain(self) -> list[str]:
        out, self.changes = self.changes, []
        return out


@dataclass(frozen=True, slots=True)
class FeedItem:
    """One line for the operator: a command's outcome, a safety transition, a new fault
    cause, or a driver/vehicle event. kind: outcome | safety | fault | control | event."""

    t_s: float
    kind: str
    level: str  # debug | info | warning | error
    text: str
    source: str = ""


class Feed:
    """Fan-out of :class:`FeedItem` s to subscribers (the console printer, the panel, live
    clients). :meth:`publish` is a few ``SimpleQueue.put`` calls: cheap enough for the tick."""

    def __init__(self) -> None:
        self._subscribers: list[Any] = []
        self._lock = threading.Lock()

    def subscribe(self) -> Any:
        """A new ``queue.SimpleQueue`` that receives every item published from now on."""
        import queue

        q: queue.SimpleQueue[FeedItem] = queue.SimpleQueue()
        with self._lock:
            self._subscribers = [*self._subscribers, q]
        return q

    def publish(self, item: FeedItem) -> None:
        for q in self._subscribers:  # the list is replaced, never mutated: no lock here
            q.put(item)
