"""What the commands share: exit codes, one-line errors, signal handling."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import typer

from station.config.base import ConfigError

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2


def bad_input(message: str) -> typer.Exit:
    """Print a one-line reason on stderr and return the exit to raise (code 2)."""
    typer.echo(f"rov-station: error: {message}", err=True)
    return typer.Exit(EXIT_BAD_INPUT)


def config_error(exc: ConfigError) -> typer.Exit:
    for line in str(exc).splitlines()[1:]:
        typer.echo(f"  {line}", err=True)
    return bad_input(exc.first_line)


@contextmanager
def stop_on_signals(stop: Callable[[], None]) -> Iterator[None]:
    """SIGINT and SIGTERM call ``stop`` (the loop then leaves neutral and closes the log)
    instead of killing the process mid-tick."""
    previous = {}

    def handler(signum: int, frame: object) -> None:
        stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def stderr_is_tty() -> bool:
    return sys.stderr.isatty()
