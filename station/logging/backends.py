"""The two MCAP writers the run log can sit on, behind one small interface.

- ``"sdk"``: foxglove-sdk's Rust writer (``foxglove.open_mcap``) on a private
  ``foxglove.Context`` so that no global sink leaks between runs or into a live server.
- ``"mcap"``: the pure-Python ``mcap.writer.Writer``.

Both take pre-encoded JSON bytes; :class:`station.logging.writer.RunLog` calls them from its
writer thread only (or from its writer process: ``file`` is then the station's descriptor,
station/logging/writer_process.py). Both write zstd chunks of ``chunk_size`` bytes, and ``flush()`` finishes
the open chunk so that a killed process keeps everything before it.
"""

from __future__ import annotations

import errno
import json
from pathlib import Path
from typing import Any, BinaryIO, Protocol

import foxglove
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from mcap.writer import CompressionType, Writer

import station

PROFILE = ""  # no ROS profile: JSON messages with JSON Schema
LIBRARY = f"rov-station/{station.__version__}"


class Backend(Protocol):
    """What the writer thread needs from an MCAP writer."""

    def add_channel(self, topic: str, schema: dict[str, Any]) -> int: ...
    def write(self, channel: int, log_time_ns: int, data: bytes) -> None: ...
    def add_metadata(self, name: str, data: dict[str, str]) -> None: ...
    def add_attachment(
        self, name: str, media_type: str, data: bytes, log_time_ns: int, create_time_ns: int
    ) -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...

    @property
    def file(self) -> GuardedFile: ...


def describe_os_error(path: Path | str, exc: OSError) -> str:
    """``PATH: No space left on device (errno 28, ENOSPC)``."""
    code = exc.errno
    name = errno.errorcode.get(code, "?") if code is not None else "?"
    return f"{path}: {exc.strerror or exc} (errno {code}, {name})"


class GuardedFile:
    """The log's file as the MCAP writers see it. The first OSError of a write, seek or flush
    (disk full, file too large, I/O error) is kept in :attr:`error` and from then on nothing
    reaches the disk: writes are taken and dropped, positions go on as if written. So the writer
    above never fails (the foxglove-sdk writer would otherwise print an error for every later
    message) and the run log reports the one error (station.logging.writer.RunLog.fatal_error)."""

    def __init__(self, path: Path, overwrite: bool) -> None:
        self.path = path
        self._file: BinaryIO = path.open("wb" if overwrite else "xb")
        self.error: OSError | None = None
        self._pos = 0
        self._end = 0

    @classmethod
    def from_file(cls, file: BinaryIO) -> GuardedFile:
        """A GuardedFile around a file opened elsewhere (the writer process gets the station's
        descriptor: station/logging/writer_process.py), at its start."""
        self = cls.__new__(cls)
        self.path = Path(getattr(file, "name", "")) if isinstance(getattr(file, "name", None), str) else Path()
        self._file = file
        self.error = None
        self._pos = 0
        self._end = 0
        return self

    def _fail(self, exc: OSError) -> None:
        if self.error is None:
            self.error = exc

    def write(self, data: bytes | bytearray) -> int:
        n = len(data)
        if self.error is None:
            try:
                self._file.write(data)
            except OSError as exc:
                self._fail(exc)
        self._pos += n
        self._end = max(self._end, self._pos)
        return n

    def seek(self, offset: int, whence: int = 0) -> int:
        if self.error is None:
            try:
                self._pos = self._file.seek(offset, whence)
                self._end = max(self._end, self._pos)
                return self._pos
            except OSError as exc:
                self._fail(exc)
        self._pos = offset if whence == 0 else (self._pos + offset if whence == 1 else self._end + offset)
        return self._pos

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        if self.error is None:
            try:
                self._file.flush()
            except OSError as exc:
                self._fail(exc)

    def close(self) -> None:
        try:
            self.flush()
            self._file.close()
        except OSError as exc:
            self._fail(exc)
            try:
                self._file.close()
            except OSError:
                pass


def schema_bytes(schema: dict[str, Any]) -> bytes:
    return json.dumps(schema, separators=(",", ":")).encode("utf-8")


class SdkBackend:
    """foxglove-sdk ``MCAPWriter``; zstd without its own compression threads (measured
    faster on two cores than the default of one thread per physical CPU)."""

    def __init__(self, path: Path, *, chunk_size: int, compression: str, overwrite: bool,
                 file: GuardedFile | None = None) -> None:
        self._context = foxglove.Context()
        options = MCAPWriteOptions(
            compression=_SDK_COMPRESSION[compression], chunk_size=chunk_size, compression_threads=0
        )
        self.file = GuardedFile(path, overwrite) if file is None else file
        try:
            self._writer = foxglove.open_mcap(self.file, context=self._context, writer_options=options)
        except BaseException:
            self.file.close()
            raise
        self._channels: list[foxglove.Channel] = []
        # the native log of each channel: Channel.log re-checks the encoding and the type
        # of every message (about a third of a message's cost); ours are always bytes
        self._logs: list[Any] = []

    def add_channel(self, topic: str, schema: dict[str, Any]) -> int:
        fx_schema = foxglove.Schema(name=schema["title"], encoding="jsonschema", data=schema_bytes(schema))
        channel = foxglove.Channel(topic, schema=fx_schema, message_encoding="json", context=self._context)
        self._channels.append(channel)
        self._logs.append(channel.base.log)
        return len(self._channels) - 1

    def write(self, channel: int, log_time_ns: int, data: bytes) -> None:
        self._logs[channel](data, log_time_ns, None)

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.write_metadata(name, data)

    def add_attachment(
        self, name: str, media_type: str, data: bytes, log_time_ns: int, create_time_ns: int
    ) -> None:
        self._writer.attach(
            log_time=log_time_ns, create_time=create_time_ns, name=name, media_type=media_type, data=data
        )

    def flush(self) -> None:
        self._writer.flush()

    def close(self) -> None:
        try:
            for channel in self._channels:
                channel.close()
            self._writer.close()
        finally:
            self.file.close()


class McapBackend:
    """The pure-Python ``mcap`` writer on a file it owns; one sequence counter per channel."""

    def __init__(self, path: Path, *, chunk_size: int, compression: str, overwrite: bool,
                 file: GuardedFile | None = None) -> None:
        self.file = self._file = GuardedFile(path, overwrite) if file is None else file
        self._writer = Writer(self._file, chunk_size=chunk_size,  # type: ignore[arg-type]  # a file-like
                              compression=_MCAP_COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._ids: list[int] = []
        self._sequence: list[int] = []

    def add_channel(self, topic: str, schema: dict[str, Any]) -> int:
        schema_id = self._writer.register_schema(
            name=schema["title"], encoding="jsonschema", data=schema_bytes(schema)
        )
        self._ids.append(
            self._writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)
        )
        self._sequence.append(0)
        return len(self._ids) - 1

    def write(self, channel: int, log_time_ns: int, data: bytes) -> None:
        self._sequence[channel] += 1
        self._writer.add_message(
            channel_id=self._ids[channel],
            log_time=log_time_ns,
            data=data,
            publish_time=log_time_ns,
            sequence=self._sequence[channel],
        )

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._writer.add_metadata(name, data)

    def add_attachment(
        self, name: str, media_type: str, data: bytes, log_time_ns: int, create_time_ns: int
    ) -> None:
        self._writer.add_attachment(
            create_time=create_time_ns, log_time=log_time_ns, name=name, media_type=media_type, data=data
        )

    def flush(self) -> None:
        self._writer.flush()

    def close(self) -> None:
        try:
            self._writer.finish()
        finally:
            self._file.close()


_SDK_COMPRESSION = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}
_MCAP_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
COMPRESSIONS = tuple(_SDK_COMPRESSION)
BACKENDS: dict[str, type[SdkBackend] | type[McapBackend]] = {"sdk": SdkBackend, "mcap": McapBackend}


def open_backend(name: str, path: Path, *, chunk_size: int, compression: str, overwrite: bool) -> Backend:
    """Open the MCAP file ``path`` with backend ``name`` ("sdk" | "mcap")."""
    return BACKENDS[name](path, chunk_size=chunk_size, compression=compression, overwrite=overwrite)
