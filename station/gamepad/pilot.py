"""From gamepad events to the loop: buttons become requests (source ``gamepad``) on the one
command path, sticks become a :class:`ManualInput` the loop reads each tick in MANUAL.

:class:`Gamepad` is driven by :meth:`Gamepad.process` (events, time) - by its own thread in
real time (:meth:`Gamepad.start`), or by a test between lockstep ticks - so recorded or
synthesised events drive it exactly as a pad does. Pure math: :func:`shape_axis`,
:func:`reachable_forces`.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from station.gamepad.input import InputEvent, InputSource
from station.gamepad.mapping import GamepadMap
from station.operator.commands import Request, Ticket

STICK_AXES = ("surge", "sway", "heave", "yaw")
BUTTON_REQUESTS = {"arm": "arm", "disarm": "disarm", "hold": "hold", "estop": "estop", "manual": "manual",
                   "take": "take"}
POLL_S = 0.01  # the reader thread's period (100 Hz)


def shape_axis(x: float, deadzone: float, expo: float) -> float:
    """Deadzone (rescaled so the output still spans 0..1) then expo, y = (1-e) u + e u^3;
    odd, within [-1, 1]; NaN -> 0."""
    if not math.isfinite(x):
        return 0.0
    x = max(-1.0, min(1.0, x))
    a = abs(x)
    if a <= deadzone:
        return 0.0
    u = (a - deadzone) / (1.0 - deadzone)
    return math.copysign((1.0 - expo) * u + expo * u * u * u, x)


def reachable_forces(allocate: Callable[[np.ndarray], Any], probe_n: float = 1e4) -> np.ndarray:
    """The force (N) / moment (N m) the thrusters reach alone in surge, sway, heave and yaw,
    the weaker of both directions: allocate a huge demand on one axis and read what is
    achieved after saturation scaling. Returns (4,) [X, Y, Z, N]."""
    reach = np.zeros(4)
    for i, dof in enumerate((0, 1, 2, 5)):
        got = []
        for sign in (1.0, -1.0):
            tau = np.zeros(6)
            tau[dof] = sign * probe_n
            got.append(abs(float(allocate(tau).achieved[dof])))
        reach[i] = min(got)
    return reach


@dataclass(frozen=True, slots=True)
class ManualInput:
    """The sticks as the loop uses them (a snapshot; the loop reads the latest).

    sticks: surge, sway, heave, yaw in -1..1 after deadzone, expo and the stick gain; zero
    unless the deadman is held. Heave is positive down, yaw positive to the right (FRD).
    last_event_s / polled_s: loop-clock time of the last input event / the last poll.
    lost: why the input is gone ("" while it is fine).
    """

    sticks: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    deadman: bool = False
    depth_hold: bool = True
    heading_hold: bool = True
    gain: float = 0.5
    max_fraction: float = 0.8
    timeout_s: float = 10.0
    last_event_s: float = 0.0
    polled_s: float = 0.0
    lost: str = ""


@dataclass
class Gamepad:
    """One pad: ``mapping`` says what its numbers mean; ``submit`` is the loop's."""

    mapping: GamepadMap
    submit: Callable[[Request], Ticket]
    source: InputSource | None = None
    raw: dict[int, float] = field(default_factory=dict)
    held: set[int] = field(default_factory=set)
    depth_hold: bool = True
    heading_hold: bool = True
    lost: str = ""
    _gain_index: int = 0
    _last_event_s: float | None = None
    _thread: threading.Thread | None = None
    _stop: threading.Event = field(default_factory=threading.Event)
    latest: ManualInput | None = None

    def __post_init__(self) -> None:
        steps = self.mapping.gain_steps
        self._gain_index = min(range(len(steps)), key=lambda i: abs(steps[i] - self.mapping.start_gain))

    @property
    def gain(self) -> float:
        return self.mapping.gain_steps[self._gain_index]

    def process(self, events: list[InputEvent], now_s: float) -> ManualInput:
        """Take ``events`` (in order) at loop-clock time ``now_s``; returns the new input."""
        roles = {number: role for role, number in self.mapping.buttons.model_dump().items()}
        if self._last_event_s is None:
            self._last_event_s = now_s
        for ev in events:
            self._last_event_s = now_s
            if ev.kind == "axis":
                self.raw[ev.index] = ev.value
            elif ev.kind == "button_down":
                self.held.add(ev.index)
                self._pressed(roles.get(ev.index))
            elif ev.kind == "button_up":
                self.held.discard(ev.index)
            elif ev.kind == "removed":
                self.lost = "gamepad unplugged"
                self.raw.clear()
                self.held.clear()
            elif ev.kind == "added" and self.lost == "gamepad unplugged":
                self.lost = ""
        m = self.mapping
        deadman = m.buttons.deadman in self.held and not self.lost
        sticks = [0.0, 0.0, 0.0, 0.0]
        if deadman:
            for i, name in enumerate(STICK_AXES):
                a = getattr(m.axes, name)
                x = self.raw.get(a.axis, 0.0)
                sticks[i] = shape_axis(-x if a.invert else x, m.deadzone, m.expo) * self.gain
        self.latest = ManualInput(
            sticks=(sticks[0], sticks[1], sticks[2], sticks[3]), deadman=deadman, depth_hold=self.depth_hold,
            heading_hold=self.heading_hold, gain=self.gain, max_fraction=m.max_fraction,
            timeout_s=m.input_timeout_s, last_event_s=self._last_event_s, polled_s=now_s, lost=self.lost,
        )
        return self.latest

    def _pressed(self, role: str | None) -> None:
        if role is None or role == "deadman":
            return
        if role in BUTTON_REQUESTS:
            self.submit(Request(BUTTON_REQUESTS[role], source="gamepad"))
            return
        if role in ("gain_up", "gain_down"):
            step = 1 if role == "gain_up" else -1
            self._gain_index = max(0, min(len(self.mapping.gain_steps) - 1, self._gain_index + step))
            note = f"stick gain {self.gain:.0%}"
        elif role == "depth_hold":
            self.depth_hold = not self.depth_hold
            note = f"depth hold {'on' if self.depth_hold else 'off'}"
        else:
            self.heading_hold = not self.heading_hold
            note = f"heading hold {'on' if self.heading_hold else 'off'}"
        self.submit(Request("pilot", source="gamepad", name=note))

    # -- real time -----------------------------------------------------------------------
    def start(self, publish: Callable[[ManualInput], None], now: Callable[[], float]) -> Gamepad:
        """Poll the source on a daemon thread (100 Hz), publishing each new input."""
        source = self.source
        assert source is not None, "Gamepad.start needs an input source"

        def run() -> None:
            while not self._stop.is_set():
                try:
                    events = source.poll()
                except Exception as exc:  # a reader that fails is a lost pad, never a crash
                    self.lost = f"gamepad read failed: {exc}"
                    events = []
                publish(self.process(events, now()))
                self._stop.wait(POLL_S)

        self._thread = threading.Thread(target=run, name="gamepad", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        if self.source is not None:
            self.source.close()
