"""Reading a run log back, and rescuing a log whose writer was killed.

:func:`read_run` returns every JSON message per topic in log-time order, with the metadata
and attachments, from a complete (indexed) MCAP file. :func:`recover` copies every complete
record of a truncated file (a process killed with SIGKILL never writes the summary, and the
chunk it had open is lost) into a fresh, indexed MCAP that :func:`read_run` and Foxglove
open normally.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer


class RunLogError(ValueError):
    """A run log cannot be read; the message names the file and what is wrong with it."""


class Undecodable:
    """What :class:`JsonDecoderFactory` returns for message bytes that are not valid JSON."""

    __slots__ = ("error",)

    def __init__(self, error: str) -> None:
        self.error = error


def _decode_json(data: bytes) -> Any:
    try:
        return json.loads(data)
    except ValueError as exc:  # JSONDecodeError and UnicodeDecodeError
        return Undecodable(str(exc))


class JsonDecoderFactory(DecoderFactory):
    """Decodes ``json`` messages (mcap ships no JSON decoder); bytes that are not JSON decode
    to an :class:`Undecodable` instead of stopping the whole read."""

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        return _decode_json if message_encoding == "json" else None


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema: dict[str, Any] | None  # the JSON Schema, when the schema encoding is jsonschema


@dataclass(frozen=True, slots=True)
class RunAttachment:
    name: str
    media_type: str
    data: bytes
    log_time_ns: int
    create_time_ns: int


@dataclass(frozen=True, slots=True)
class RunData:
    """A run log in memory.

    messages: topic -> [(log_time_ns, decoded dict)] in log-time order, one entry per channel
    of the file. Unknown values are None (written as JSON null). A channel on which nothing
    was logged may be absent (foxglove-sdk writes a channel record with its first message):
    use :meth:`on` for "messages of this topic, if any".
    channels: topic -> ChannelInfo. metadata: record name -> {key: value}.
    undecodable: topic -> number of messages whose bytes were not JSON (left out).
    """

    path: Path
    messages: dict[str, list[tuple[int, Any]]]
    channels: dict[str, ChannelInfo]
    metadata: dict[str, dict[str, str]]
    attachments: list[RunAttachment] = field(default_factory=list)
    undecodable: dict[str, int] = field(default_factory=dict)

    def on(self, topic: str) -> list[tuple[int, Any]]:
        """Messages of ``topic`` (empty when the file has none)."""
        return self.messages.get(topic, [])

    def attachment(self, name: str) -> RunAttachment:
        for item in self.attachments:
            if item.name == name:
                return item
        raise KeyError(f"{self.path}: no attachment named {name!r}")

    def series(self, topic: str, path: str) -> tuple[np.ndarray, np.ndarray]:
        """(log times in seconds, values) of field ``path`` on ``topic`` as float arrays.

        path: dotted field path with optional list indices, as in the Foxglove layout
        (``"depth.x_d"``, ``"thrusters[2].command"``). null and missing become NaN.
        """
        rows = self.messages.get(topic)
        if rows is None:
            raise KeyError(f"{self.path}: no topic {topic!r} (topics: {', '.join(self.messages)})")
        keys = _parse_path(path)
        times = np.fromiter((t for t, _ in rows), dtype=np.int64, count=len(rows)) / 1e9
        values = np.fromiter((_lookup(msg, keys) for _, msg in rows), dtype=float, count=len(rows))
        return times, values


def _parse_path(path: str) -> list[str | int]:
    keys: list[str | int] = []
    for part in path.split("."):
        name, _, rest = part.partition("[")
        if name:
            keys.append(name)
        while rest:
            index, _, rest = rest.partition("]")
            keys.append(int(index))
            rest = rest.removeprefix("[")
    return keys


def _lookup(message: Any, keys: Iterable[str | int]) -> float:
    node = message
    for key in keys:
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return math.nan
    if isinstance(node, bool):
        return float(node)
    return float(node) if isinstance(node, (int, float)) else math.nan


def read_run(path: Path | str, topics: Iterable[str] | None = None) -> RunData:
    """Read a complete run log. ``topics`` restricts the messages read (default: all).

    Raises FileNotFoundError, or RunLogError for a file that is not a complete MCAP
    (for a killed run, :func:`recover` it first).
    """
    path = Path(path)
    with path.open("rb") as f:
        try:
            reader = make_reader(f, decoder_factories=[JsonDecoderFactory()])
            summary = reader.get_summary()
            if summary is None:
                raise RunLogError(
                    f"{path}: MCAP file has no summary section (expected one written by RunLog)"
                )
            channels = {
                ch.topic: _channel_info(ch, summary.schemas.get(ch.schema_id))
                for ch in summary.channels.values()
            }
            wanted = set(channels) if topics is None else set(topics)
            json_topics = sorted(
                t for t in wanted if t in channels and channels[t].message_encoding == "json"
            )
            messages: dict[str, list[tuple[int, Any]]] = {t: [] for t in channels if t in wanted}
            undecodable: dict[str, int] = {}
            if json_topics:
                for _, channel, message, decoded in reader.iter_decoded_messages(topics=json_topics):
                    if isinstance(decoded, Undecodable):
                        undecodable[channel.topic] = undecodable.get(channel.topic, 0) + 1
                    else:
                        messages[channel.topic].append((message.log_time, decoded))
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = [
                RunAttachment(a.name, a.media_type, bytes(a.data), a.log_time, a.create_time)
                for a in reader.iter_attachments()
            ]
        except RunLogError:
            raise
        # The file's bytes are untrusted: whatever a damaged file makes the mcap reader,
        # the decompressor or the JSON decoder raise is reported as a damaged file.
        except Exception as exc:
            raise RunLogError(
                f"{path}: not a complete MCAP file ({type(exc).__name__}: {exc});"
                f" a killed run can be rescued with `rov-station recover {path} {path.with_name(path.stem + '-recovered.mcap')}`"
            ) from None
    return RunData(path, messages, channels, metadata, attachments, undecodable)


def _channel_info(channel: Channel, schema: Schema | None) -> ChannelInfo:
    parsed = None
    if schema is not None and schema.encoding == "jsonschema":
        try:
            parsed = json.loads(schema.data)
        except ValueError:
            parsed = None
    return ChannelInfo(
        topic=channel.topic,
        message_encoding=channel.message_encoding,
        schema_name=schema.name if schema else "",
        schema_encoding=schema.encoding if schema else "",
        schema=parsed,
    )


def recover(path: Path | str, out_path: Path | str) -> int:
    """Copy every complete record of ``path`` (possibly truncated) into a new MCAP file.

    Schemas, channels, messages, metadata and attachments are kept up to the point where
    the file stops making sense (truncated, or a chunk whose CRC does not match); the rest
    (the chunk open when the writer died) is lost. Returns the number of messages
    recovered. Raises RunLogError when ``path`` does not even start with an MCAP header,
    and FileExistsError when ``out_path`` exists.
    """
    path, out_path = Path(path), Path(out_path)
    if path.resolve() == out_path.resolve():
        raise RunLogError(f"{path}: recover needs a different output file, got the same path")
    size = path.stat().st_size
    with path.open("rb") as source:
        # A record cannot be longer than the file: this turns the SDK's u64::MAX
        # placeholder length of an unfinished chunk into a clean RecordLengthLimitExceeded.
        # Chunk CRCs are checked so that a damaged chunk ends the copy instead of being copied.
        reader = StreamReader(source, validate_crcs=True, record_size_limit=max(size, 1))
        records = iter(reader.records)
        first = _next_record(records)
        if not isinstance(first, Header):
            raise RunLogError(f"{path}: not an MCAP file (expected the MCAP magic and a header record)")
        with out_path.open("xb") as sink:
            writer = Writer(sink, compression=CompressionType.ZSTD)
            writer.start(profile=first.profile, library=first.library)
            count = _copy_records(records, writer)
            writer.finish()
    return count


_END = object()


def _next_record(records: Iterable[Any]) -> Any:
    """The next record, or _END at the end of the file or where it stops being valid MCAP."""
    try:
        return next(iter(records))
    except StopIteration:
        return _END
    # Whatever the bytes of a truncated tail make the parser raise (mcap errors, EOF,
    # struct/zstd/lz4 errors, a length overflow), it marks where the complete records end.
    except Exception:
        return _END


def _copy_records(records: Iterable[Any], writer: Writer) -> int:
    schema_ids: dict[int, int] = {}
    channel_ids: dict[int, int] = {}
    count = 0
    while (record := _next_record(records)) is not _END:
        if isinstance(record, Schema):
            if record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel):
            if record.id not in channel_ids:
                channel_ids[record.id] = writer.register_channel(
                    record.topic,
                    record.message_encoding,
                    schema_ids.get(record.schema_id, 0),
                    record.metadata,
                )
        elif isinstance(record, Message):
            if record.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[record.channel_id],
                    record.log_time,
                    record.data,
                    record.publish_time,
                    record.sequence,
                )
                count += 1
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, record.metadata)
        elif isinstance(record, Attachment):
            writer.add_attachment(
                record.create_time, record.log_time, record.name, record.media_type, record.data
            )
        elif isinstance(record, Footer):
            break
    return count
