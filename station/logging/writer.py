"""One MCAP file per run, written on its own thread so that logging never blocks the tick
(a lockstep run, which has no deadline, writes it from the tick instead: ``synchronous``; a
real-time station encodes in the tick after its compute and leaves the MCAP writing to a
child process: ``process``, station/logging/writer_process.py).

The caller's side of :meth:`RunLog.log` is a length check and a ``deque.append`` (well
under a microsecond); JSON encoding (NaN -> null, numpy -> lists) and writing happen on the
writer thread. When the queue holds ``queue_size`` items, ``log`` counts a drop and returns
False at once. Every ``flush_interval_s`` the open chunk is finished, so a process killed
with SIGKILL leaves a file whose messages up to the last flush are recoverable with
:func:`station.logging.reader.recover` (docs/design.md section 6: with 1 MiB chunks and no flush, a
run killed after 2 s at 1 kHz kept nothing).

Backend chosen by measurement (``python -m station.bench.logging``, this 2-core machine;
13-field 275-byte /vehicle/state dicts with one NaN, zstd, 1 MiB chunks, 0.5 s flushes;
throughput counts from the first log() call to the closed file, encoding included).
First measured with the standard-library JSON encoder, then again after encoding moved
to orjson (station/logging/encoding.py), which is what ships:

    backend                                   sustained msg/s            paced 50,000 msg/s: drops, log() p50 / p99
                                              json         orjson
    sdk  (foxglove-sdk 0.30.3 Rust writer)     98,000-107,000  276,000     0, 0.13 / 0.8-1.4 us
    mcap (mcap 1.6.0 pure-Python writer)       80,000          184,000     0, 0.14 / 1.0 us
    ratio sdk / mcap                           1.22-1.34       1.50

    encode + write in the caller, no thread (orjson):   sdk 1.6 us/msg, mcap 4.2 us/msg

so the default is ``backend="sdk"``; ``"mcap"`` stays selectable (same files, same tests).

Contract for callers: a message dict is encoded later, on the writer thread, so pass a
fresh dict per call and do not change it afterwards. Log times are nanoseconds, integers
>= 0, non-decreasing per channel as the caller gives them (they are written as given;
a decrease is counted in :attr:`RunLog.out_of_order`).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from station.logging.backends import BACKENDS, COMPRESSIONS, Backend, describe_os_error, open_backend
from station.logging.encoding import encode_json
from station.logging.foxglove_messages import frame_transform, log_level, log_message
from station.logging.schemas import EVENTS_TOPIC, FRAME_TRANSFORM_SCHEMA, LOG_SCHEMA, TF_TOPIC
from station.logging.viewer_schema import viewer_schema

if TYPE_CHECKING:
    from station.logging.process_backend import ProcessBackend


class LogWriteError(Exception):
    """The log's file cannot be written at the start (disk full, file too large): the run
    does not start. The text names the path and the errno; ``errno`` keeps the number. Not an
    OSError on purpose: callers map OSError to bad input (exit 2), and a full disk is not the
    user's input (exit 1)."""

    def __init__(self, message: str, errno: int | None = None) -> None:
        super().__init__(message)
        self.errno = errno


class Mirror(Protocol):
    """A second sink for every channel and message (the live server): handles are the run
    log's, in the order channels were added; ``data`` is the encoded JSON message."""

    def add_channel(self, topic: str, schema: dict[str, Any]) -> int: ...
    def write(self, channel: int, log_time_ns: int, data: bytes) -> None: ...


_CONTROL = None  # queue items (_CONTROL, 0, fn) run fn(backend) on the writer thread, in order
_RECORD = -1  # queue items (_RECORD, expand, record): expand(record) -> the messages, on the writer thread
EVENT_RESERVE = 256  # events may exceed the bound by this much so a failsafe cause still gets in


def _encode_tf(log_time_ns: int, payload: Any) -> bytes:
    translation, rotation, parent, child = payload
    return encode_json(frame_transform(log_time_ns, translation, rotation, parent, child))


def _encode_event(log_time_ns: int, payload: Any) -> bytes:
    level, message, name = payload
    return encode_json(log_message(log_time_ns, level, message, name))


def _encode_plain(log_time_ns: int, payload: Any) -> bytes:
    return encode_json(payload)


# Items written between two GIL hand-backs (time.sleep(0)) of the writer thread. The tick
# waits for the GIL while the writer holds it: in a lockstep run with full logging, tick
# compute p99 was 2.6-3.3 ms with 256, 0.9-1.2 ms with 32 (p50 unchanged, ~200 us).
DRAIN_BATCH = 32
# A process log stops encoding while this much waits for the pipe (the child is behind): ~1 s
# at 500 Hz with the pipe's own 1 MiB; then the queue fills and log() drops and counts.
PROCESS_BACKLOG_BYTES = 4 * 1024 * 1024
# ... and sends once this much is encoded (and at each flush): one pipe write and one wake of
# the child per ~6 ticks at 500 Hz instead of every tick; at most this much (~13 ms at 500 Hz,
# ~0.13 s at 50 Hz) is lost to a SIGKILL, where the in-process writer loses the open chunk.
PROCESS_SEND_BYTES = 32 * 1024


class RunLog:
    """A run's MCAP log: JSON messages with JSON Schema, written by a background thread.

    path: the .mcap file to create (parent folders are made). Refuses to overwrite an
    existing file unless ``overwrite=True``.
    queue_size: bound of the queue between callers and the writer thread (items).
    flush_interval_s: the open chunk is finished at least this often (seconds).
    backend: "sdk" (foxglove-sdk, default, faster) or "mcap" (pure Python).
    chunk_size: target uncompressed chunk size, bytes. compression: "zstd" | "lz4" | "none".
    poll_interval_s: how long the idle writer thread waits before looking at the queue again.

    mirror: another sink (the live server, station/live/server.py) that gets every channel
    and every encoded message too, on the writer thread; its failures never stop the log.

    process: the MCAP writer (chunks, zstd, the file) runs in a child process
    (station/logging/writer_process.py); the caller encodes what is queued at each :meth:`pump`
    (all of it: one tick's record, about 50 us) and hands the bytes over in one pipe write
    once ``PROCESS_SEND_BYTES`` are waiting, and at each flush. For a real-time loop: no
    thread takes the GIL from the tick between its periods, and no chunk is compressed in its
    process (docs/bench.md, "Log writer and lateness"). A station killed with SIGKILL leaves a
    complete file (the child finishes it at the pipe's end), less what it had not sent yet.
    Implies ``synchronous``'s calling rules; not with a mirror. (Measured for lockstep too:
    the tick's CPU within 3 % of the in-tick writer's, the child's ~70 us a tick on top, no
    faster on this machine; docs/bench.md.)

    synchronous: no writer thread; the caller writes what is queued by calling :meth:`pump`
    (a batch at a time, and the flush every ``flush_interval_s``) and :meth:`close`. For a
    lockstep run, which has no deadline: the tick and a writer thread only took turns at the
    GIL, and the turns themselves cost CPU (lockstep CPU a tick 12-16 % lower without them:
    docs/bench.md, the synchronous log's table). Not with a mirror. ``close`` must then not be
    called from a signal handler that may interrupt :meth:`pump`.

    ``/tf`` (foxglove.FrameTransform) and ``/events`` (foxglove.Log) channels always exist.
    Use as a context manager (start on enter, close on exit) or call start() and close().
    """

    def __init__(
        self,
        path: Path | str,
        *,
        queue_size: int = 16384,
        flush_interval_s: float = 0.5,
        backend: str = "sdk",
        chunk_size: int = 1024 * 1024,
        compression: str = "zstd",
        overwrite: bool = False,
        poll_interval_s: float = 0.002,
        mirror: Mirror | None = None,
        synchronous: bool = False,
        process: bool = False,
    ) -> None:
        _require(not (synchronous and mirror is not None), "synchronous", synchronous,
                 "False with a mirror (the live view is written from the writer thread)")
        _require(not (process and mirror is not None), "process", process,
                 "False with a mirror (the live view is written from the writer thread)")
        _require(isinstance(queue_size, int) and queue_size >= 1, "queue_size", queue_size, "an integer >= 1")
        for key, value in (("flush_interval_s", flush_interval_s), ("poll_interval_s", poll_interval_s)):
            ok = isinstance(value, (int, float)) and math.isfinite(value) and value > 0
            _require(ok, key, value, "a finite number of seconds > 0")
        _require(backend in BACKENDS, "backend", backend, f"one of {', '.join(BACKENDS)}")
        _require(compression in COMPRESSIONS, "compression", compression, f"one of {', '.join(COMPRESSIONS)}")
        _require(
            isinstance(chunk_size, int) and chunk_size >= 1024, "chunk_size", chunk_size, "bytes >= 1024"
        )
        self.path = Path(path)
        self._queue: collections.deque[tuple[Any, Any, Any]] = collections.deque()
        self._maxsize = queue_size
        self._flush_interval_s = float(flush_interval_s)
        self._poll_interval_s = float(poll_interval_s)
        self._options = {"chunk_size": chunk_size, "compression": compression, "overwrite": overwrite}
        self._backend_name = backend
        self._mirror = mirror
        self._process = bool(process)
        self._synchronous = bool(synchronous) or self._process
        self._next_flush = 0.0  # synchronous: when pump() finishes the open chunk next
        self._unflushed = False
        self._backend: Backend | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._closed = False
        self._failed = False
        self._dropped = 0
        self._written = 0
        self._errors = 0
        self._out_of_order = 0
        self.last_error: str | None = None
        # the first fatal write error (disk full, file too large, I/O error), path and errno:
        # from then on nothing more is written to the file (the mirror still gets every message)
        self.fatal_error: str | None = None
        self.mirror_errors = 0
        self._topics: list[str] = []
        self._encoders: list[Callable[[int, Any], bytes]] = []
        self._last_time: list[int] = []
        self._tf = self._add(TF_TOPIC, FRAME_TRANSFORM_SCHEMA, _encode_tf)
        self._events = self._add(EVENTS_TOPIC, LOG_SCHEMA, _encode_event)

    # ---- lifecycle -------------------------------------------------------------------
    def start(self) -> RunLog:
        """Create the file and start the writer thread. Raises FileExistsError, OSError."""
        if self._closed:
            raise RuntimeError(f"{self.path}: run log already closed")
        if self._thread is not None or (self._synchronous and self._backend is not None):
            return self  # started already (a synchronous log has no thread to show it)
        try:
            self._open()
            self._probe()
        except LogWriteError:
            self._failed = True
            if self.path.is_file():  # a regular file it made (never a device such as /dev/full)
                self.path.unlink(missing_ok=True)
            raise
        except BaseException:
            self._failed = True
            raise
        if self._synchronous:
            self._next_flush = time.monotonic() + self._flush_interval_s
            if self._process:
                self._send()  # channels, metadata and attachments reach the child now
            return self
        self._thread = threading.Thread(target=self._run, name=f"runlog:{self.path.name}", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Write everything queued, the summary and the footer; then the file is complete.

        Idempotent. Takes no lock, so it may be called from a signal handler while the
        interrupted code was inside :meth:`log`. After close, ``log`` returns False.
        """
        if self._closed:
            return
        self._closed = True
        if self._failed:
            return
        if self._thread is None:
            if self._backend is None:
                self._open()
            self._drain(None)
            self._finish()
            return
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join()

    def pump(self) -> None:
        """A synchronous log's writing, called by its producer (once a tick): what is queued
        once a batch (``DRAIN_BATCH`` items) is waiting (a process log: all of it, each call,
        handed to the child once ``PROCESS_SEND_BYTES`` are encoded), the open chunk finished every
        ``flush_interval_s``, the first write error taken as for the writer thread. Does
        nothing for a threaded log, or before start or after close."""
        if not self._synchronous or self._backend is None or self._closed or self._failed:
            return
        if self._process:
            # everything queued, each call (one tick's record), unless the pipe is behind:
            # then the queue fills and log() drops and counts, as with the writer thread
            backend: ProcessBackend = self._backend  # type: ignore[assignment]
            if backend.backlog_bytes <= PROCESS_BACKLOG_BYTES:
                self._unflushed = self._drain(None) > 0 or self._unflushed
            if backend.backlog_bytes >= PROCESS_SEND_BYTES:
                self._send()
        elif len(self._queue) >= DRAIN_BATCH:
            self._unflushed = self._drain(None) > 0 or self._unflushed
        now = time.monotonic()
        if now >= self._next_flush:
            if self._queue:
                self._unflushed = self._drain(None) > 0 or self._unflushed
            if self._unflushed and self.fatal_error is None:
                self._guard(self._backend.flush)
                self._unflushed = False
            self._next_flush = now + self._flush_interval_s
        if self.fatal_error is None:
            self._check_fatal()

    def __enter__(self) -> RunLog:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- caller side -------------------------------------------------------------------
    def add_channel(self, topic: str, schema: dict[str, Any]) -> int:
        """Register a JSON channel with its JSON Schema (schema name = ``schema["title"]``).

        The file gets the schema's viewer-safe form (:func:`viewer_schema`: one string type
        per field, properties on every object), which Foxglove-family viewers read.
        Returns the handle to pass to :meth:`log`. Raises ValueError for a topic already
        registered, a schema that is not a titled ``"type": "object"`` JSON Schema, or one
        the viewers cannot read even in that form (the message names the field).
        """
        if not isinstance(topic, str) or not topic:
            raise ValueError(f"topic = {topic!r}: expected a non-empty string such as '/vehicle/state'")
        if (
            not isinstance(schema, dict)
            or schema.get("type") != "object"
            or not isinstance(schema.get("title"), str)
        ):
            raise ValueError(
                f'{topic}: schema must be a JSON Schema dict with "type": "object" and a "title"'
            )
        return self._add(topic, schema, _encode_plain)

    def log(self, handle: int, log_time_ns: int, message: dict[str, Any]) -> bool:
        """Queue ``message`` on channel ``handle`` at ``log_time_ns``; never blocks.

        Returns False (and counts a drop) when the queue is full or the log is closed.
        """
        if self._closed or len(self._queue) >= self._maxsize or (self.fatal_error and self._mirror is None):
            self._dropped += 1
            return False
        self._queue.append((handle, log_time_ns, message))
        return True

    def log_record(self, expand: Callable[[Any], Iterable[tuple[int, int, Any]]], record: Any, count: int) -> bool:
        """Queue one fixed-layout ``record`` (e.g. a tuple of floats: a whole tick) that the
        writer thread turns into messages with ``expand(record)`` -> ``(handle, log_time_ns,
        payload)`` each, then encodes and writes like :meth:`log` (payload: a message dict; on
        the ``/tf`` handle, :meth:`log_tf`'s tuple). The caller pays one queue append instead
        of building ``count`` dicts; never blocks. A refused record counts ``count`` drops.

        ``record`` must not change after the call (pass tuples, lists made for it, frozen
        dataclasses). An exception in ``expand`` is counted in ``errors`` like a bad message.
        """
        if self._closed or len(self._queue) >= self._maxsize or (self.fatal_error and self._mirror is None):
            self._dropped += count
            return False
        self._queue.append((_RECORD, expand, record))
        return True

    @property
    def tf_handle(self) -> int:
        """The ``/tf`` channel's handle (for records that expand to frame transforms)."""
        return self._tf

    def log_tf(
        self,
        log_time_ns: int,
        translation: Sequence[float],
        rotation: Sequence[float],
        parent: str = "world",
        child: str = "base_link",
    ) -> bool:
        """Pose of ``child`` in ``parent`` on ``/tf`` (foxglove.FrameTransform).

        translation: (x, y, z) metres; for the vehicle (north, east, down) in NED.
        rotation: quaternion (x, y, z, w), body (FRD) to earth (NED); see
        :func:`station.logging.foxglove_messages.quaternion_from_rpy`.
        A pose with a non-finite component is not written (counted in ``errors``).
        """
        return self._put(self._tf, log_time_ns, (translation, rotation, parent, child), self._maxsize)

    def log_event(self, log_time_ns: int, level: str, message: str, name: str = "rov-station") -> bool:
        """A human-readable event on ``/events`` (foxglove.Log).

        level: "debug" | "info" | "warning" | "error" | "fatal" (ValueError otherwise).
        Events may use ``EVENT_RESERVE`` slots beyond the queue bound, so a failsafe cause
        is still recorded while telemetry is being dropped.
        """
        payload = (log_level(level), message, name)
        return self._put(self._events, log_time_ns, payload, self._maxsize + EVENT_RESERVE)

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """An MCAP metadata record ``name`` of string keys and values (e.g. resolved config)."""
        bad = [k for k, v in data.items() if not isinstance(k, str) or not isinstance(v, str)]
        if not isinstance(name, str) or bad:
            raise TypeError(f"metadata {name!r}: keys and values must be strings; not so for {bad!r}")
        record = dict(data)
        self._control(lambda backend: backend.add_metadata(name, record))

    def add_attachment(
        self, name: str, media_type: str, data: bytes, log_time_ns: int, create_time_ns: int | None = None
    ) -> None:
        """An MCAP attachment (e.g. a config file as ``text/x-toml``); create time defaults to log time."""
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise TypeError(f"attachment {name!r}: data must be bytes, got {type(data).__name__}")
        blob = bytes(data)
        created = log_time_ns if create_time_ns is None else create_time_ns
        self._control(lambda backend: backend.add_attachment(name, media_type, blob, log_time_ns, created))

    # ---- counters ----------------------------------------------------------------------
    @property
    def dropped(self) -> int:
        """Messages refused because the queue was full or the log closed (exact for one producer thread)."""
        return self._dropped

    @property
    def written(self) -> int:
        """Messages handed to the MCAP writer."""
        return self._written

    @property
    def queued(self) -> int:
        """Items waiting for the writer thread."""
        return len(self._queue)

    def wait_for_room(self, fraction: float = 0.5, timeout_s: float = 10.0) -> bool:
        """Block until the queue is at most ``fraction`` full (or ``timeout_s`` passed).

        For producers with no deadline, such as a lockstep simulation that outruns the
        writer: they wait instead of dropping. A real-time tick never calls this.
        Returns False on timeout, or when there is no writer thread to wait for.
        """
        if self._thread is None or self._closed:
            return False
        if self.fatal_error is not None and self._mirror is None:
            return True  # nothing is queued any more
        limit = int(self._maxsize * fraction)
        if len(self._queue) <= limit:  # the common call (a lockstep tick): room already
            return True
        deadline = time.monotonic() + timeout_s
        while len(self._queue) > limit:
            if time.monotonic() > deadline or not self._thread.is_alive():
                return False
            time.sleep(0.001)
        return True

    @property
    def errors(self) -> int:
        """Messages that could not be encoded or written (see ``last_error``)."""
        return self._errors

    @property
    def out_of_order(self) -> int:
        """Messages whose log time was earlier than the previous one on the same channel."""
        return self._out_of_order

    # ---- writer side -------------------------------------------------------------------
    def _add(self, topic: str, schema: dict[str, Any], encoder: Callable[[int, Any], bytes]) -> int:
        if topic in self._topics:
            raise ValueError(f"topic {topic!r} is already registered in {self.path}")
        try:
            safe = viewer_schema(schema)  # what every writer path puts into the file
        except ValueError as exc:
            raise ValueError(f"{topic}: schema {schema.get('title')!r} cannot be read by Foxglove viewers: {exc}") from None
        handle = len(self._topics)
        self._topics.append(topic)
        self._encoders.append(encoder)
        self._last_time.append(0)
        self._control(lambda backend: self._add_to_backends(backend, handle, topic, safe))
        return handle

    def _add_to_backends(self, backend: Backend, handle: int, topic: str, schema: dict[str, Any]) -> None:
        _check_handle(handle, backend.add_channel(topic, schema))
        if self._mirror is not None:
            self._mirror.add_channel(topic, schema)

    def _to_mirror(self, handle: int, log_time_ns: int, data: bytes) -> None:
        try:
            self._mirror.write(handle, log_time_ns, data)  # type: ignore[union-attr]
        except Exception as exc:  # the live view may fail; the file must not
            self.mirror_errors += 1
            self.last_error = f"mirror: {type(exc).__name__}: {exc}"

    def _put(self, handle: int, log_time_ns: int, payload: object, bound: int) -> bool:
        if self._closed or len(self._queue) >= bound or (self.fatal_error and self._mirror is None):
            self._dropped += 1
            return False
        self._queue.append((handle, log_time_ns, payload))
        return True

    def _control(self, fn: Callable[[Backend], None]) -> None:
        if self._closed:
            raise RuntimeError(f"{self.path}: run log already closed")
        self._queue.append((_CONTROL, 0, fn))

    def _probe(self) -> None:
        """The file's header, written through to the disk now: a disk that is already full
        fails here, in the caller, and the run does not start (LogWriteError)."""
        backend = self._backend
        assert backend is not None
        self._guard(backend.flush)  # the sdk writes its header only now
        backend.file.flush()
        error = backend.file.error
        if error is not None:
            text = describe_os_error(self.path, error)
            self._guard(backend.close)
            self._backend = None
            raise LogWriteError(f"cannot write the run log: {text}", error.errno)

    def _check_fatal(self) -> None:
        """After each batch: the file's first write error stops the writing (one error)."""
        backend = self._backend
        if self.fatal_error is None and backend is not None and backend.file.error is not None:
            self.fatal_error = describe_os_error(self.path, backend.file.error)
            self._error(f"writing stopped at the first write error: {self.fatal_error}")
            if self._mirror is None:
                self._queue.clear()  # nothing left to do with them; log() refuses from now on

    def _send(self) -> None:
        """A process log: the buffered frames to the child, and its status taken."""
        self._guard(self._backend.send)  # type: ignore[union-attr]

    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            if self._process:
                from station.logging.process_backend import ProcessBackend

                self._backend = ProcessBackend(self._backend_name, self.path, on_error=self._error,  # type: ignore[assignment]
                                               **self._options)  # type: ignore[arg-type]
                return
            self._backend = open_backend(self._backend_name, self.path, **self._options)  # type: ignore[arg-type]
        except FileExistsError:
            raise FileExistsError(
                f"{self.path}: file exists; choose another path or pass overwrite=True"
            ) from None

    def _run(self) -> None:
        next_flush = time.monotonic() + self._flush_interval_s
        unflushed = False
        while True:
            n = self._drain(DRAIN_BATCH)
            unflushed = unflushed or n > 0
            now = time.monotonic()
            if now >= next_flush:
                if unflushed and self.fatal_error is None:
                    self._guard(self._backend.flush)  # type: ignore[union-attr]
                    unflushed = False
                next_flush = now + self._flush_interval_s
            if self.fatal_error is None:
                self._check_fatal()
            if n == 0:
                if self._stop.is_set() and not self._queue:
                    break
                self._stop.wait(self._poll_interval_s)
            else:
                time.sleep(0)  # let a waiting tick take the GIL between batches
        self._finish()

    def _drain(self, limit: int | None) -> int:
        """Write up to ``limit`` queued items (all when None); returns how many were taken."""
        backend = self._backend
        assert backend is not None
        queue, encoders, last_time = self._queue, self._encoders, self._last_time
        n = 0
        while queue and (limit is None or n < limit):
            handle, log_time_ns, payload = queue.popleft()
            if handle is _CONTROL:
                n += 1
                self._guard(payload, backend)
                continue
            if handle is _RECORD:  # log_time_ns holds the record's expand
                try:
                    messages = list(log_time_ns(payload))
                except Exception as exc:  # a bad record must never stop the log
                    n += 1
                    self._error(f"record for {getattr(log_time_ns, '__qualname__', log_time_ns)}: {type(exc).__name__}: {exc}")
                    continue
                for item in messages:
                    self._write_one(backend, encoders, last_time, *item)
                n += len(messages)
                continue
            n += 1
            self._write_one(backend, encoders, last_time, handle, log_time_ns, payload)
        return n

    def _write_one(self, backend: Backend, encoders: list[Callable[[int, Any], bytes]], last_time: list[int],
                   handle: Any, log_time_ns: int, payload: Any) -> None:
        try:
            if type(handle) is not int or not 0 <= handle < len(encoders):
                raise ValueError("expected a handle returned by add_channel")
            data = encoders[handle](log_time_ns, payload)
            if self.fatal_error is None:
                backend.write(handle, log_time_ns, data)
            if self._mirror is not None:
                self._to_mirror(handle, log_time_ns, data)
        except Exception as exc:  # a bad message must never stop the log
            self._error(f"{self._topic(handle)} at {log_time_ns!r}: {type(exc).__name__}: {exc}")
            return
        if self.fatal_error is None:
            self._written += 1
        if log_time_ns < last_time[handle]:
            self._out_of_order += 1
        else:
            last_time[handle] = log_time_ns

    def _finish(self) -> None:
        if self._backend is None:
            return
        if self.fatal_error is None:
            self._guard(self._backend.flush)
            self._check_fatal()
        self._guard(self._backend.close)
        self._check_fatal()

    def _guard(self, fn: Callable[..., None], *args: Any) -> None:
        try:
            fn(*args)
        except Exception as exc:  # the writer thread reports, never dies
            self._error(f"{self.path}: {type(exc).__name__}: {exc}")

    def _error(self, text: str) -> None:
        self._errors += 1
        self.last_error = text

    def _topic(self, handle: Any) -> str:
        if isinstance(handle, int) and 0 <= handle < len(self._topics):
            return self._topics[handle]
        return f"<unknown channel handle {handle!r}>"


def _check_handle(expected: int, got: int) -> None:
    if expected != got:
        raise RuntimeError(f"backend channel {got} does not match handle {expected}")


def _require(ok: bool, key: str, value: object, expected: str) -> None:
    if not ok:
        raise ValueError(f"RunLog {key} = {value!r}: expected {expected}")
