"""What the station adds around python-can's ``socketcand`` client: a quick probe with a
message that says what to start, a quiet log, and noticing a connection the server closed."""

from __future__ import annotations

import logging
import socket

import can

SOCKETCAND_LOGGER = "can.interfaces.socketcand.socketcand"
PROBE_TIMEOUT_S = 2.0


class _PartialReadFilter(logging.Filter):
    """python-can's socketcand client logs a warning whenever a TCP read ends mid-frame, which
    is ordinary on a busy stream; its other warnings stay."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Got incomplete message")


def quiet_partial_reads() -> None:
    """Install the filter on python-can's socketcand logger (once per process)."""
    logger = logging.getLogger(SOCKETCAND_LOGGER)
    if not any(isinstance(f, _PartialReadFilter) for f in logger.filters):
        logger.addFilter(_PartialReadFilter())


def probe(host: str, port: int) -> str | None:
    """None if something accepts TCP connections at host:port, else why not. (python-can's
    client retries a refused connection for 10 s before it gives up.)"""
    try:
        with socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S):
            return None
    except OSError as exc:
        return str(exc)


def connection_closed(bus: can.BusABC) -> bool:
    """True when the server has closed the client's connection. python-can's client does not
    notice (its receive returns nothing at once, so a Notifier on it spins); peek at its socket."""
    sock = getattr(bus, "_SocketCanDaemonBus__socket", None)
    if not isinstance(sock, socket.socket):
        return False
    try:
        return sock.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
    except BlockingIOError:
        return False  # open, nothing to read: a silent vehicle, not a closed server
    except OSError:
        return True
