"""The terminal console of ``rov-station run``: a live status panel and single keys.

The panel (rich Live, redrawn a few times a second by rich's own thread, never the
tick's) shows the safety state and cause, armed (station and vehicle), the vehicle's mode,
depth and heading against their setpoints, north/east, link health and message rates,
battery, loop timing and overruns, who holds control, and the last events. Every feed
line (outcomes, transitions, causes, events) is also printed above the panel.

Keys (read in cbreak mode, no Enter needed)::

    space  emergency stop (always, even while typing a command line)
    a arm   d disarm   h hold   r reset the e-stop   c clear a failsafe   t take control
    q stop the station (neutral, disarm, log closed)
    :      type a line command (as piped stdin takes them; separate words with = or ,
           because space is the e-stop), Enter sends it, Esc cancels
"""

from __future__ import annotations

import math
import os
import select
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rich.console import Console, Group
from rich.live import Live
from rich.table import Table
from rich.text import Text

from station.operator.commands import FeedItem, Request, Ticket
from station.operator.console import feed_line, parse_command

KEYS = {
    " ": "estop", "a": "arm", "d": "disarm", "h": "hold", "r": "reset_estop", "c": "clear_failsafe",
    "t": "take", "q": "stop",
}
KEY_HELP = ("space E-STOP · a arm · d disarm · h hold · r reset · c clear · t take control · "
            "q stop · : command line (words joined by = or ,)")
REFRESH_HZ = 4.0


def _fmt(value: float, unit: str, digits: int = 2) -> str:
    if value is None or not math.isfinite(value):
        return "—"
    return f"{value:.{digits}f} {unit}"


class StatusPanel:
    """What the panel shows, read from the loop's last tick (attribute reads only)."""

    def __init__(self, loop: Any, feed_queue: Any = None, events: int = 8) -> None:
        self.loop = loop
        self.events: deque[str] = deque(maxlen=events)
        self.typing: str | None = None  # the command line being typed, if any
        self._rates: dict[str, float] = {}
        self._last_counters: tuple[float, dict[str, int]] | None = None

    def add_event(self, line: str) -> None:
        self.events.append(line)

    def _link_rates(self, counters: dict[str, int]) -> dict[str, float]:
        now = time.monotonic()
        if self._last_counters is not None:
            t0, c0 = self._last_counters
            dt = now - t0
            if dt >= 0.5:
                self._rates = {k: (v - c0.get(k, 0)) / dt for k, v in counters.items()}
                self._last_counters = (now, dict(counters))
        else:
            self._last_counters = (now, dict(counters))
        return self._rates

    def render(self) -> Group:
        loop = self.loop
        sup = loop.supervisor
        result = loop.last_result
        health = loop.last_health
        m = loop.last_measurement
        table = Table.grid(padding=(0, 2))
        table.add_column(style="bold")
        table.add_column()
        causes = "; ".join(sup.failsafe_causes)
        state = Text(sup.state.name, style="bold red" if sup.state.name in ("FAILSAFE", "ESTOP") else "bold green")
        table.add_row("state", Text.assemble(state, f"  ({sup.cause})", f"  causes: {causes}" if causes else ""))
        table.add_row("armed", f"station {'yes' if sup.armed else 'no'} · vehicle {'yes' if loop.vehicle_armed else 'no'}"
                               f" · mode {m.mode if m is not None and m.mode else '—'}"
                               f" · control {loop.arbiter.holder or 'nobody'}")
        if result is not None:
            st, ref = result.state, result.reference.position
            table.add_row("depth", f"{_fmt(st.depth_m, 'm')}  setpoint {_fmt(float(ref[2]), 'm')}")
            table.add_row("heading", f"{_fmt(math.degrees(st.heading_rad), 'deg', 1)}  "
                                     f"setpoint {_fmt(math.degrees(float(ref[3])), 'deg', 1)}")
            table.add_row("north/east", f"{_fmt(st.north_m, 'm')} / {_fmt(st.east_m, 'm')}  "
                                        f"setpoint {_fmt(float(ref[0]), 'm')} / {_fmt(float(ref[1]), 'm')}")
            table.add_row("loop", f"tick {result.tick} · compute {result.compute_s * 1e3:.2f} ms · "
                                  f"late {result.lateness_s * 1e3:.1f} ms · overruns {loop.stats.overruns}")
        else:
            table.add_row("loop", "waiting for the first tick")
        if health is not None:
            rates = self._link_rates(dict(health.counters))
            rate_text = ", ".join(f"{k} {v:.0f}/s" for k, v in sorted(rates.items())[:4])
            link = "ok" if health.ok else "LOST/FAULT: " + ", ".join(health.faults)
            table.add_row("link", f"{link} · age {health.link_age_s:.2f} s"
                                  + (f" · {rate_text}" if rate_text else ""))
            table.add_row("battery", _fmt(health.battery_v, "V", 1))
        mi = getattr(loop, "manual_input", None)
        if mi is not None:
            holds = ", ".join(n for n, on in (("depth", mi.depth_hold), ("heading", mi.heading_hold)) if on) or "none"
            sticks = " ".join(f"{v:+.2f}" for v in mi.sticks)
            table.add_row("gamepad", f"LOST: {mi.lost}" if mi.lost else
                          f"deadman {'held' if mi.deadman else 'released'} · gain {mi.gain:.0%} · holds {holds} · "
                          f"sticks (surge sway heave yaw) {sticks}")
        parts: list[Any] = [table]
        if self.typing is not None:
            parts.append(Text(f"command: {self.typing}_   (Enter sends, Esc cancels, space = E-STOP)",
                              style="bold yellow"))
        parts.append(Text("\n".join(self.events) or "(no events yet)", style="dim"))
        parts.append(Text(KEY_HELP, style="cyan"))
        return Group(*parts)


class KeyConsole:
    """Single keys and a ``:`` command line from a terminal file descriptor, on a thread."""

    def __init__(self, fd: int, submit: Callable[[Request], Ticket], say: Callable[[str], None],
                 panel: StatusPanel | None, stop: threading.Event, source: str = "console") -> None:
        self.fd, self.submit, self.say, self.panel, self.stop = fd, submit, say, panel, stop
        self.source = source
        self._line: str | None = None
        self._thread = threading.Thread(target=self._run, name="operator-keys", daemon=True)

    def start(self) -> KeyConsole:
        self._thread.start()
        return self

    def _set_typing(self, text: str | None) -> None:
        self._line = text
        if self.panel is not None:
            self.panel.typing = text

    def handle(self, ch: str) -> None:
        """One key (public for tests)."""
        if ch == " ":
            self._set_typing(None) if self._line is not None else None
            self.submit(Request("estop", source=self.source))
            return
        if self._line is not None:
            if ch in ("\r", "\n"):
                line, self._line = self._line, None
                self._set_typing(None)
                try:
                    req = parse_command(line, self.source)
                except Exception as exc:
                    self.say(f"refused: {line}: {exc}")
                    return
                if req is not None:
                    self.submit(req)
            elif ch == "\x1b":
                self._set_typing(None)
            elif ch in ("\x7f", "\b"):
                self._set_typing(self._line[:-1])
            elif ch.isprintable():
                self._set_typing(self._line + ch)
            return
        if ch == ":":
            self._set_typing("")
            return
        kind = KEYS.get(ch.lower())
        if kind is not None:
            self.submit(Request(kind, source=self.source))

    def _run(self) -> None:
        while not self.stop.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.1)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 64)
            except OSError:
                return
            if not data:
                return  # the terminal went away
            for ch in data.decode("utf-8", errors="replace"):
                self.handle(ch)


class TerminalConsole:
    """The panel, the keys and the feed printer together, for a terminal on ``fd``.
    Use as a context manager: the terminal is put in cbreak mode and restored on exit."""

    def __init__(self, loop: Any, fd: int, console: Console, stop: threading.Event) -> None:
        self.loop, self.fd, self.console, self.stop = loop, fd, console, stop
        self.panel = StatusPanel(loop)
        self._feed = loop.feed.subscribe()
        self._live = Live(get_renderable=self.panel.render, console=console, refresh_per_second=REFRESH_HZ,
                          transient=False, redirect_stdout=False, redirect_stderr=False)
        self._saved: Any = None
        self._printer = threading.Thread(target=self._print_feed, name="operator-feed", daemon=True)
        self._printer_stop = threading.Event()
        self.keys = KeyConsole(fd, loop.submit, self.say, self.panel, stop)

    def say(self, line: str) -> None:
        self.panel.add_event(line)
        self.console.print(line, markup=False, highlight=False, soft_wrap=True)

    def _print_feed(self) -> None:
        import queue

        while True:
            try:
                item: FeedItem = self._feed.get(timeout=0.1)
            except queue.Empty:
                if self._printer_stop.is_set():
                    return
                continue
            if item.level != "debug":
                self.say(feed_line(item))

    def __enter__(self) -> TerminalConsole:
        import termios
        import tty

        try:
            self._saved = termios.tcgetattr(self.fd)
            tty.setcbreak(self.fd)
        except termios.error:
            self._saved = None
        self._live.start()
        self._printer.start()
        self.keys.start()
        return self

    def __exit__(self, *exc: object) -> None:
        import termios

        self._printer_stop.set()
        self._printer.join(2.0)
        self._live.stop()
        if self._saved is not None:
            termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
