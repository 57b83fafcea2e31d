"""The operator's console of ``rov-station run`` (and ``sim --console``).

Line commands (piped stdin, scripts, or ``:`` in the terminal panel)::

    arm | disarm | hold | estop (or e) | reset | clear | stop (or q) | take | release
    mission NAME_OR_FILE
    depth M | heading DEG | north M | east M     (one or more pairs on a line)

:func:`parse_command` turns one line into a :class:`Request` or raises ValueError saying
what was expected; the loop applies it at its next tick and answers with an outcome.
:class:`LinePrinter` prints every outcome, safety transition, new fault cause and driver
event from the loop's feed, one line each; :func:`line_console` reads lines on a thread.
The terminal's single-key console and status panel are in station/operator/panel.py.
"""

from __future__ import annotations

import math
import queue
import threading
from collections.abc import Callable
from typing import TextIO

from station.config.mission import load_mission
from station.operator.commands import Feed, FeedItem, Request, Ticket, check_targets

SIMPLE = {
    "arm": "arm", "disarm": "disarm", "hold": "hold", "estop": "estop", "e": "estop",
    "reset": "reset_estop", "clear": "clear_failsafe", "stop": "stop", "quit": "stop", "q": "stop",
    "take": "take", "release": "release",
}
AXES = {"north": 0, "east": 1, "depth": 2, "heading": 3}
HELP = ("commands: arm, disarm, hold, estop (e), reset, clear, stop (q), take, release, mission NAME, "
        "depth M, heading DEG, north M, east M")


def parse_command(line: str, source: str = "console") -> Request | None:
    """One console line -> Request (None for a blank line). Words may be separated by
    spaces, ``=`` or ``,`` (``depth=1.5,heading=90``)."""
    text = line.strip().replace("=", " ").replace(",", " ")
    words = text.lower().split()
    if not words:
        return None
    head = words[0]
    if head in SIMPLE and len(words) == 1:
        return Request(SIMPLE[head], source=source)
    if head == "mission" and len(words) == 2:
        return Request("mission", mission=load_mission(text.split()[1]), source=source)
    if head in AXES:
        if len(words) % 2:
            raise ValueError(f"{line.strip()!r}: expected pairs of axis and value, e.g. 'depth 1.5 heading 90'")
        targets: list[float | None] = [None, None, None, None]
        for name, value_text in zip(words[::2], words[1::2]):
            if name not in AXES:
                raise ValueError(f"{name!r}: expected one of {', '.join(AXES)}")
            try:
                value = float(value_text)
            except ValueError:
                raise ValueError(f"{name} {value_text!r}: expected a number") from None
            if not math.isfinite(value):
                raise ValueError(f"{name} {value_text!r}: expected a finite number")
            targets[AXES[name]] = math.radians(value) if name == "heading" else value
        checked = (targets[0], targets[1], targets[2], targets[3])
        reason = check_targets(checked)
        if reason is not None:
            raise ValueError(reason)
        return Request("setpoint", targets=checked, source=source)
    raise ValueError(f"{line.strip()!r}: unknown command; {HELP}")


def feed_line(item: FeedItem) -> str:
    """How the console prints one feed item."""
    if item.kind == "outcome":
        return item.text  # "console: refused: arm: emergency stop is latched (reset it first)"
    if item.kind == "safety":
        return f"safety: {item.text}"
    if item.kind == "fault":
        return f"fault: {item.text}"
    if item.kind == "control":
        return item.text
    return f"event ({item.level}): {item.text}"


class LinePrinter:
    """Prints the loop's feed (every outcome, transition, cause and event) on its own
    thread, one line each, so the tick never waits for a terminal or a pipe."""

    def __init__(self, feed: Feed, say: Callable[[str], None], min_level: str = "info") -> None:
        self._queue: queue.SimpleQueue[FeedItem] = feed.subscribe()
        self._say = say
        self._skip = {"debug"} if min_level == "info" else set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="operator-printer", daemon=True)

    def start(self) -> LinePrinter:
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        """Print what is still queued, then end the thread."""
        self._stop.set()
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            try:
                item = self._queue.get(timeout=0.1)
            except queue.Empty:
                if self._stop.is_set():
                    return
                continue
            if item.level not in self._skip:
                self._say(feed_line(item))


def line_console(stream: TextIO, submit: Callable[[Request], Ticket], say: Callable[[str], None],
                 stop: threading.Event, source: str = "console") -> threading.Thread:
    """Read commands from ``stream`` on a daemon thread and submit them to the loop.

    A line that does not parse is answered at once (``refused: LINE: reason``) and never
    reaches the loop; every other outcome arrives through the loop's feed (LinePrinter).
    """

    def run() -> None:
        for line in stream:
            if stop.is_set():
                return
            try:
                req = parse_command(line, source)
            except Exception as exc:  # a typo must never reach the loop
                say(f"refused: {line.strip()}: {exc}")
                continue
            if req is not None:
                submit(req)
        # End of input (a closed pipe) changes nothing: the loop runs on until stopped.

    thread = threading.Thread(target=run, name="operator-console", daemon=True)
    thread.start()
    return thread
