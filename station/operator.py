"""Operator commands, typed at the console of ``rov-station run`` (or sent by a script).

    arm | disarm | hold | estop | reset | clear | stop
    mission NAME_OR_FILE
    depth M | heading DEG | north M | east M     (one or more pairs on a line)

:func:`parse_command` turns one line into a loop Request, or raises ValueError saying
what was expected; nothing is applied until the loop's next tick.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import TextIO

from station.config.mission import load_mission
from station.loop import Request

SIMPLE = {
    "arm": "arm", "disarm": "disarm", "hold": "hold", "estop": "estop", "e": "estop",
    "reset": "reset_estop", "clear": "clear_failsafe", "stop": "stop", "quit": "stop", "q": "stop",
}
AXES = {"north": 0, "east": 1, "depth": 2, "heading": 3}
HELP = "commands: arm, disarm, hold, estop (e), reset, clear, stop (q), mission NAME, depth M, heading DEG, north M, east M"


def parse_command(line: str) -> Request | None:
    """One console line -> Request (None for a blank line)."""
    words = line.strip().lower().split()
    if not words:
        return None
    head = words[0]
    if head in SIMPLE and len(words) == 1:
        return Request(SIMPLE[head])
    if head == "mission" and len(words) == 2:
        return Request("mission", mission=load_mission(line.strip().split()[1]))
    if head in AXES:
        if len(words) % 2:
            raise ValueError(f"{line.strip()!r}: expected pairs of axis and value, e.g. 'depth 1.5 heading 90'")
        targets: list[float | None] = [None, None, None, None]
        for name, text in zip(words[::2], words[1::2]):
            if name not in AXES:
                raise ValueError(f"{name!r}: expected one of {', '.join(AXES)}")
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{name} {text!r}: expected a number") from None
            if not math.isfinite(value):
                raise ValueError(f"{name} {text!r}: expected a finite number")
            if name == "depth" and not 0.0 <= value <= 300.0:
                raise ValueError(f"depth {value}: expected 0 to 300 m")
            targets[AXES[name]] = math.radians(value) if name == "heading" else value
        return Request("setpoint", targets=tuple(targets))  # type: ignore[arg-type]
    raise ValueError(f"{line.strip()!r}: unknown command; {HELP}")


def console(stream: TextIO, submit: Callable[[Request], None], say: Callable[[str], None],
            stop: threading.Event) -> threading.Thread:
    """Read commands from ``stream`` on a daemon thread and submit them to the loop."""

    def run() -> None:
        for line in stream:
            if stop.is_set():
                return
            try:
                req = parse_command(line)
            except Exception as exc:  # a typo must never reach the loop
                say(f"error: {exc}")
                continue
            if req is not None:
                submit(req)
                say(f"ok: {req.kind}")
        # End of input (a closed pipe) changes nothing: the loop runs on until stopped.

    thread = threading.Thread(target=run, name="operator-console", daemon=True)
    thread.start()
    return thread
