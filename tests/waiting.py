"""Waiting in tests: on a condition, with a deadline, never on a bare sleep.

``from tests.waiting import wait_until`` (the repository root is on ``sys.path``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


def wait_until(condition: Callable[[], T], timeout_s: float, every: Callable[[], None] | None = None,
               poll_s: float = 0.02) -> T:
    """``condition()``'s first truthy value, polled every ``poll_s`` until ``timeout_s`` has passed;
    then its last value (falsy: the caller asserts on it and says what did not happen). ``every``
    runs between checks (e.g. write neutral, as the station does every tick)."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value or time.monotonic() >= deadline:
            return value
        if every is not None:
            every()
        time.sleep(poll_s)
