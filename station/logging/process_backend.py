"""The station's side of the writer process (station/logging/writer_process.py): a Backend
(station/logging/backends.py) whose ``write`` appends a frame to a buffer and whose
:meth:`ProcessBackend.send` hands the buffer to the child in one non-blocking pipe write.

The file is opened here, in the station (so that a file that exists, a folder that cannot be
written or a path that is a folder fail as they always did, in the caller), and the child
inherits the descriptor. The child is a fresh interpreter (``_spawn``: no copy-on-write pages
shared with the station; ~0.25 s of CPU at the start) and answers READY once the file's header is on the disk: a disk
that is already full fails the start here (``file.error``, then RunLog's LogWriteError).
"""

from __future__ import annotations

import json
import os
import pickle
import select
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from station.logging import writer_process as wp

PIPE_BYTES = 1 << 20  # the pipe's buffer (Linux's default limit for F_SETPIPE_SZ): ~0.4 s at 500 Hz
READY_TIMEOUT_S = 10.0  # the child's answer at start (its imports and the file's header: ~0.25 s)
_F_SETPIPE_SZ = 1031  # fcntl.F_SETPIPE_SZ on Linux (named in fcntl from Python 3.10 on Linux only)


class ChildFile:
    """What RunLog reads of the file (``error``): the child's first write error, rebuilt as an
    OSError with its errno and text. ``flush`` has nothing to do here (the child flushes)."""

    def __init__(self) -> None:
        self.error: OSError | None = None

    def flush(self) -> None:
        return None


class ProcessBackend:
    """MCAP writing in a child process; this side frames encoded messages and sends them.

    ``on_error(text)`` gets the child's backend exceptions (RunLog counts them in ``errors``).
    ``backlog_bytes`` says how much waits in this process because the pipe was full.
    """

    def __init__(self, name: str, path: Path, *, chunk_size: int, compression: str, overwrite: bool,
                 on_error: Callable[[str], None] | None = None) -> None:
        self.file = ChildFile()
        self._on_error = on_error or (lambda text: None)
        self._out = bytearray()
        self._channels = 0
        self._closed = False
        self._status = bytearray()
        handle = path.open("wb" if overwrite else "xb")  # FileExistsError, OSError: as always, here
        data_r, data_w = os.pipe()
        status_r, status_w = os.pipe()
        try:
            _grow_pipe(data_w)
            options = {"chunk_size": chunk_size, "compression": compression, "overwrite": overwrite}
            self._child = _spawn(data_r, status_w, handle.fileno(), name, options)
        except BaseException:
            handle.close()
            for fd in (data_r, data_w, status_r, status_w):
                os.close(fd)
            raise
        self.pid = self._child.pid
        handle.close()  # the child has its own copy of the descriptor
        os.close(data_r)
        os.close(status_w)
        self._data = data_w
        self._status_fd = status_r
        os.set_blocking(data_w, False)
        try:
            self._wait_ready()
        except BaseException:
            os.close(data_w)  # the child, if alive, sees the pipe end and leaves
            os.close(status_r)
            if not self._closed:
                self._child.wait()
            self._closed = True
            raise
        os.set_blocking(status_r, False)

    # ---- Backend -------------------------------------------------------------------------
    def add_channel(self, topic: str, schema: dict[str, Any]) -> int:
        handle = self._channels
        self._channels += 1
        self._frame(wp.CHANNEL, handle, 0, pickle.dumps((topic, schema)))
        return handle

    def write(self, channel: int, log_time_ns: int, data: bytes) -> None:
        self._out += wp.FRAME.pack(wp.MESSAGE, channel, log_time_ns, len(data))
        self._out += data

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._frame(wp.METADATA, 0, 0, pickle.dumps((name, data)))

    def add_attachment(self, name: str, media_type: str, data: bytes, log_time_ns: int, create_time_ns: int) -> None:
        self._frame(wp.ATTACHMENT, 0, 0, pickle.dumps((name, media_type, data, log_time_ns, create_time_ns)))

    def flush(self) -> None:
        """Ask the child to finish its open chunk (what a killed station keeps), and send."""
        self._frame(wp.FLUSH, 0, 0, b"")
        self.send()

    def close(self) -> None:
        """Everything still here to the child (waiting for room now), CLOSE, then wait for the
        child to finish the file and exit; its last status is read on the way. Idempotent."""
        if self._closed:
            return
        self._closed = True
        self._frame(wp.CLOSE, 0, 0, b"")
        data, self._out = bytes(self._out), bytearray()
        try:
            os.set_blocking(self._data, True)
            view = memoryview(data)
            while view:
                view = view[os.write(self._data, view):]
        except OSError as exc:  # the child has gone: what it wrote stays
            self._on_error(f"writer process: the pipe closed early: {exc}")
        finally:
            os.close(self._data)
        os.set_blocking(self._status_fd, True)
        while self._read_status():
            pass
        os.close(self._status_fd)
        code = self._child.wait()
        if code != 0:
            self._on_error(f"writer process {self.pid} ended with status {code}")

    # ---- this side -----------------------------------------------------------------------
    @property
    def backlog_bytes(self) -> int:
        return len(self._out)

    def send(self) -> None:
        """What is buffered to the pipe, as far as it takes now (never waits); then the
        child's status (a write error, an exception) is read."""
        if self._out and not self._closed:
            try:
                n = os.write(self._data, self._out)
            except BlockingIOError:
                n = 0
            except OSError as exc:  # the child has gone (EPIPE): nothing more reaches the file
                n = len(self._out)
                if self.file.error is None:
                    self.file.error = exc
            del self._out[:n]
        if not self._closed:
            self._read_status()

    def _frame(self, kind: int, channel: int, log_time_ns: int, payload: bytes) -> None:
        self._out += wp.FRAME.pack(kind, channel, log_time_ns, len(payload))
        self._out += payload

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + READY_TIMEOUT_S
        while True:
            remaining = deadline - time.monotonic()
            ready, _, _ = select.select([self._status_fd], [], [], max(0.0, remaining))
            if not ready:
                self._child.kill()
                self._child.wait()
                self._closed = True
                raise OSError(f"the log's writer process did not start within {READY_TIMEOUT_S:g} s")
            kind, payload = self._next_status(blocking=True)
            if kind == wp.READY:
                if payload is not None:
                    self.file.error = OSError(payload[0], payload[1])
                return
            self._take(kind, payload)

    def _read_status(self) -> bool:
        """Take what the child reported; False at the status pipe's end (or nothing now)."""
        try:
            chunk = os.read(self._status_fd, 65536)
        except BlockingIOError:
            return False
        if not chunk:
            return False
        self._status += chunk
        while len(self._status) >= wp.STATUS.size:
            kind, size = wp.STATUS.unpack_from(self._status)
            if len(self._status) < wp.STATUS.size + size:
                break
            payload = pickle.loads(bytes(self._status[wp.STATUS.size:wp.STATUS.size + size]))
            del self._status[:wp.STATUS.size + size]
            self._take(kind, payload)
        return True

    def _next_status(self, blocking: bool) -> tuple[int, Any]:
        while True:
            if len(self._status) >= wp.STATUS.size:
                kind, size = wp.STATUS.unpack_from(self._status)
                if len(self._status) >= wp.STATUS.size + size:
                    payload = pickle.loads(bytes(self._status[wp.STATUS.size:wp.STATUS.size + size]))
                    del self._status[:wp.STATUS.size + size]
                    return kind, payload
            chunk = os.read(self._status_fd, 65536)
            if not chunk:
                raise OSError("the log's writer process ended before it started")
            self._status += chunk

    def _take(self, kind: int, payload: Any) -> None:
        if kind == wp.FATAL:
            if self.file.error is None:
                self.file.error = OSError(payload[0], payload[1])
        elif kind == wp.ERROR:
            self._on_error(str(payload))


def _spawn(data_fd: int, status_fd: int, file_fd: int, name: str, options: dict[str, Any]) -> subprocess.Popen[bytes]:
    """The writer process: a fresh interpreter (fork and exec), not a bare fork. A forked child
    shares every page of the station's heap copy-on-write, and the station then paid a page
    fault for each page it wrote first: measured 120-210 faults and 1.5-2.1 ms of CPU in single
    ticks (the first, and one ~40 ticks in, as the collector's first older-generation pass
    touched its objects), an overrun at 500 Hz. A fresh interpreter shares nothing; it costs
    ~0.25 s of CPU at the start (its imports), once per real-time station. Only the three pipe
    and file descriptors are passed; stdin and stdout are /dev/null (whoever reads the
    station's output until its end sees it end with the station), stderr is the station's."""
    root = str(Path(__file__).resolve().parents[2])  # the checkout the station runs from
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    args = [sys.executable, "-m", "station.logging.writer_process",
            str(data_fd), str(status_fd), str(file_fd), name, json.dumps(options)]
    return subprocess.Popen(args, pass_fds=(data_fd, status_fd, file_fd), stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, env=env, cwd=root)


def _grow_pipe(fd: int) -> None:
    """The pipe's buffer to PIPE_BYTES where the kernel allows (the default is 64 KiB)."""
    try:
        import fcntl

        fcntl.fcntl(fd, getattr(fcntl, "F_SETPIPE_SZ", _F_SETPIPE_SZ), PIPE_BYTES)
    except (OSError, ImportError):
        pass
