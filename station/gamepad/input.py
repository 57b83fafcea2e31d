"""Where gamepad events come from: an :class:`InputSource` (pygame's joystick API for a real
pad; a list of recorded events for a replay or a test).

pygame needs SDL's video subsystem for its event queue; nothing here opens a window, so
:class:`PygameSource` asks SDL for its ``dummy`` video driver unless one is already set
(``SDL_VIDEODRIVER``), which also works on a headless laptop or CI.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Protocol


class GamepadError(RuntimeError):
    """No pad at the index asked for, or pygame could not start."""


@dataclass(frozen=True, slots=True)
class InputEvent:
    """kind: axis (index, value -1..1) | button_down | button_up (index) | removed | added."""

    kind: str
    index: int = -1
    value: float = 0.0


class InputSource(Protocol):
    def poll(self) -> list[InputEvent]: ...
    def close(self) -> None: ...


class RecordedSource:
    """Replays events: each :meth:`poll` returns the next batch (then nothing)."""

    def __init__(self, batches: Iterable[list[InputEvent]]) -> None:
        self._batches = list(batches)

    def poll(self) -> list[InputEvent]:
        return self._batches.pop(0) if self._batches else []

    def close(self) -> None:
        self._batches.clear()


class PygameSource:
    """pygame's joystick events for the pad at ``index``.

    require_device=False accepts events for any instance without opening a pad (events
    synthesised with ``pygame.event.post``, as the tests do).
    """

    def __init__(self, index: int = 0, *, require_device: bool = True) -> None:
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        self._pg: Any = pygame
        try:
            pygame.display.init()
            pygame.joystick.init()
        except pygame.error as exc:
            raise GamepadError(f"pygame could not start SDL: {exc}") from None
        self.instance_id: int | None = None
        self.name = "synthesised"
        if require_device:
            count = pygame.joystick.get_count()
            if not 0 <= index < count:
                raise GamepadError(f"no gamepad at index {index} ({count} found)")
            self.joystick = pygame.joystick.Joystick(index)
            self.instance_id = self.joystick.get_instance_id()
            self.name = self.joystick.get_name()
        self._types = [pygame.JOYAXISMOTION, pygame.JOYBUTTONDOWN, pygame.JOYBUTTONUP,
                       pygame.JOYDEVICEREMOVED, pygame.JOYDEVICEADDED]

    def poll(self) -> list[InputEvent]:
        pg = self._pg
        out: list[InputEvent] = []
        for ev in pg.event.get(self._types):
            if ev.type == pg.JOYDEVICEADDED:
                out.append(InputEvent("added"))
                continue
            who = getattr(ev, "instance_id", getattr(ev, "joy", None))
            if self.instance_id is not None and who != self.instance_id:
                continue
            if ev.type == pg.JOYDEVICEREMOVED:
                out.append(InputEvent("removed"))
            elif ev.type == pg.JOYAXISMOTION:
                value = float(getattr(ev, "value", 0.0))
                value = 0.0 if not math.isfinite(value) else max(-1.0, min(1.0, value))
                out.append(InputEvent("axis", int(ev.axis), value))
            elif ev.type == pg.JOYBUTTONDOWN:
                out.append(InputEvent("button_down", int(ev.button)))
            elif ev.type == pg.JOYBUTTONUP:
                out.append(InputEvent("button_up", int(ev.button)))
        return out

    def close(self) -> None:
        try:
            self._pg.joystick.quit()
        except Exception:
            pass
