"""The run log's writer process: the MCAP writer (channels, chunks, zstd, the file) in a child
of the station, fed encoded messages over a pipe (the parent's side is
station/logging/process_backend.py).

Why a process: the foxglove-sdk writer compresses a chunk inside the ``write`` that closes it
and holds the GIL while it does (measured 1.1-1.4 ms a chunk on this machine, 5 ms with the
file writes), and a writer thread takes the GIL between its batches; a 500 Hz tick that wakes
meanwhile waits (docs/bench.md, "Log writer and lateness"). Here the station's process only
encodes (in the tick, after its compute) and writes one pipe buffer a tick.

Frames, parent -> child: ``FRAME`` header (kind, channel, log time ns, payload length) then
the payload. Status, child -> parent: ``STATUS`` header (kind, length) then a pickled payload.

The child ignores SIGINT and SIGTERM (a terminal's Ctrl-C reaches the whole process group;
the station closes the log itself) and ends when the pipe ends: on the parent's ``CLOSE``
frame, or at end of file when the station dies (SIGKILL included), and then it finishes the
file (summary and footer) before it exits, so a killed station leaves a complete file.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
from typing import Any

FRAME = struct.Struct("<BiqI")  # kind, channel handle, log time ns, payload bytes
STATUS = struct.Struct("<BI")  # kind, payload bytes

# parent -> child
MESSAGE, CHANNEL, METADATA, ATTACHMENT, FLUSH, CLOSE = range(6)
# child -> parent
READY, FATAL, ERROR = range(3)

READ_BYTES = 1 << 20  # one read of the pipe (its size, station/logging/process_backend.py)
# The child's niceness above the station's: where CPUs are short the kernel runs the tick
# first (a writer thread could not be ranked below the tick: it shares the GIL and the
# process). The child needs ~4 % of a core at 500 Hz, and the pipe (1 MiB, ~0.4 s at 500 Hz)
# and the station's backlog (4 MiB) hold what it has not taken yet; beyond that, drops are
# counted as always.
NICE_INCREMENT = 10


def send_status(fd: int, kind: int, payload: Any) -> None:
    """A status record to the parent (blocking: they are few and small)."""
    data = pickle.dumps(payload)
    view = memoryview(STATUS.pack(kind, len(data)) + data)
    while view:
        view = view[os.write(fd, view):]


def serve(data_fd: int, status_fd: int, file_fd: int, backend_name: str, options: dict[str, Any]) -> None:
    """The child's whole life: open the backend on ``file_fd``, answer READY (or the start's
    write error), write every frame until CLOSE or end of file, finish the file."""
    from station.logging.backends import BACKENDS, GuardedFile

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    guarded = GuardedFile.from_file(os.fdopen(file_fd, "wb"))
    backend = BACKENDS[backend_name](None, file=guarded, **options)  # type: ignore[arg-type]
    errors = _Errors(status_fd)
    errors.guard(backend.flush)  # the sdk writes its header only now
    guarded.flush()
    if guarded.error is not None:
        send_status(status_fd, READY, (guarded.error.errno, guarded.error.strerror))
        errors.guard(backend.close)
        return
    send_status(status_fd, READY, None)
    buffer = b""
    fatal_told = False
    closing = False
    write, unpack, header = backend.write, FRAME.unpack_from, FRAME.size
    while not closing:
        chunk = os.read(data_fd, READ_BYTES)
        if not chunk:
            break  # the station has gone (or closed the pipe): finish the file
        buffer = buffer + chunk if buffer else chunk
        at = 0
        end = len(buffer)
        while end - at >= header:
            kind, channel, log_time_ns, size = unpack(buffer, at)
            start = at + header
            if end - start < size:
                break
            at = start + size
            if kind == MESSAGE:
                if guarded.error is None:
                    try:
                        write(channel, log_time_ns, buffer[start:at])
                    except Exception as exc:  # the writer process reports, never dies
                        errors.report(exc)
            elif kind == CLOSE:
                closing = True
                break
            else:
                errors.guard(_control, backend, kind, channel, buffer[start:at])
        buffer = buffer[at:]
        if guarded.error is not None and not fatal_told:
            send_status(status_fd, FATAL, (guarded.error.errno, guarded.error.strerror))
            fatal_told = True
    if guarded.error is None:
        errors.guard(backend.flush)
    errors.guard(backend.close)
    if guarded.error is not None and not fatal_told:
        send_status(status_fd, FATAL, (guarded.error.errno, guarded.error.strerror))


def _control(backend: Any, kind: int, channel: int, payload: bytes) -> None:
    if kind == CHANNEL:
        topic, schema = pickle.loads(payload)
        got = backend.add_channel(topic, schema)
        if got != channel:
            raise RuntimeError(f"backend channel {got} does not match handle {channel}")
    elif kind == METADATA:
        backend.add_metadata(*pickle.loads(payload))
    elif kind == ATTACHMENT:
        backend.add_attachment(*pickle.loads(payload))
    elif kind == FLUSH:
        backend.flush()
    else:
        raise ValueError(f"unknown frame kind {kind}")


class _Errors:
    """Exceptions of the backend, reported to the parent (which counts them in ``errors``)."""

    def __init__(self, status_fd: int) -> None:
        self._fd = status_fd

    def guard(self, fn: Any, *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # the writer process reports, never dies
            self.report(exc)

    def report(self, exc: Exception) -> None:
        send_status(self._fd, ERROR, f"writer process: {type(exc).__name__}: {exc}")


def run_child(data_fd: int, status_fd: int, file_fd: int, backend_name: str, options: dict[str, Any]) -> None:
    """Entry of the child: keep only its three descriptors (and 0-2), serve, and leave with
    ``os._exit`` (no atexit, no finalizers)."""
    code = 0
    try:
        # stdin and stdout to /dev/null: whoever reads the station's output until its end (a
        # shell pipe, a supervisor) sees it end with the station, not with this child;
        # stderr stays for a traceback of the child's own
        null = os.open(os.devnull, os.O_RDWR)
        os.dup2(null, 0)
        os.dup2(null, 1)
        os.close(null)
        keep = {0, 1, 2, data_fd, status_fd, file_fd}
        for name in os.listdir("/proc/self/fd"):
            fd = int(name)
            if fd not in keep:
                try:
                    os.close(fd)
                except OSError:
                    pass
        try:
            os.nice(NICE_INCREMENT)
        except OSError:
            pass  # already as nice as can be
        serve(data_fd, status_fd, file_fd, backend_name, options)
    except BaseException:  # noqa: BLE001 - the child must always reach os._exit
        import traceback

        traceback.print_exc()
        code = 1
    finally:
        os._exit(code)


if __name__ == "__main__":  # started by station/logging/process_backend.py (_spawn)
    import json
    import sys

    run_child(int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], json.loads(sys.argv[5]))
