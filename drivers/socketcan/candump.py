"""candump-format (``candump -L``) recording and replay of a run's frames, with python-can's
log writer and reader, so a run can be inspected with can-utils or replayed onto a bus."""

from __future__ import annotations

import threading
from pathlib import Path

import can


class CandumpTap:
    """Writes frames to a candump -L log from any thread (received frames are marked R,
    the station's own T)."""

    def __init__(self, path: str | Path, channel: str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = can.CanutilsLogWriter(self.path, channel=channel.replace(" ", "_"))
        self._lock = threading.Lock()
        self._closed = False
        self.written = 0

    def __call__(self, msg: can.Message) -> None:
        with self._lock:
            if not self._closed:
                self._writer.on_message_received(msg)
                self.written += 1

    def close(self) -> None:
        with self._lock:
            if not self._closed:
                self._closed = True
                self._writer.stop()


def read_log(path: str | Path, *, received_only: bool = False) -> list[can.Message]:
    """The frames of a candump -L log, in order (``received_only``: those marked R)."""
    return [m for m in can.CanutilsLogReader(Path(path)) if m.is_rx or not received_only]


def replay(path: str | Path, bus: can.BusABC, *, received_only: bool = True, realtime: bool = False) -> int:
    """Send a log's frames onto ``bus`` (by default only those the station received, i.e.
    the vehicle's), as fast as possible or, with ``realtime``, at their recorded spacing.
    Returns the number of frames sent."""
    messages = read_log(path, received_only=received_only)
    source = can.MessageSync(messages, timestamps=True) if realtime else messages
    sent = 0
    for msg in source:
        out = can.Message(
            arbitration_id=msg.arbitration_id,
            is_extended_id=msg.is_extended_id,
            is_error_frame=msg.is_error_frame,
            is_remote_frame=msg.is_remote_frame,
            data=msg.data,
        )
        bus.send(out)
        sent += 1
    return sent
