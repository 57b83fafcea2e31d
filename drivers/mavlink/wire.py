"""MAVLink 2 framing and codec of the MAVLink driver (the simulated vehicles use it from here).

One UDP datagram carries one or more whole frames. Each datagram is split and decoded on its
own (pymavlink's stream parser keeps state between reads, so one truncated datagram would eat
the start of the next). A byte stream (TCP, serial) is first cut at frame boundaries by a
:class:`StreamFramer`, which keeps an incomplete last frame for the next read, and the whole
frames go through the same decoder, so the accounting is the same on every link. Every frame
that cannot be used is counted by reason and dropped:

- ``bad_prefix``: bytes that do not start a frame (skipped up to the next start marker);
- ``truncated``: a frame cut short by the end of the datagram;
- ``bad_header``: MAVLink 2 incompatibility flags this implementation does not know;
- ``bad_crc``: checksum mismatch (corrupted bytes or a different message definition);
- ``unknown_id``: a message id outside the ardupilotmega dialect;
- ``bad_signature``: a signed frame whose signature or timestamp does not verify;
- ``unsigned``: an unsigned frame while signing is required.

Signing follows the MAVLink 2 spec as pymavlink implements it (SHA-256 over key + frame, 48-bit
signature, timestamps in 10 us units since 2015-01-01). The signature is checked here *before*
pymavlink sees the frame, because pymavlink advances its per-stream timestamp before comparing
the signature, so a forged frame with a far-future timestamp would lock out the real sender.
"""

from __future__ import annotations

import hashlib
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeAlias

# MAVLink 2 everywhere: pymavlink.mavutil reads this when it is first imported.
os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402  (dialect named explicitly)

MAGIC_V2 = 0xFD
MAGIC_V1 = 0xFE
HEADER_V2 = 10
HEADER_V1 = 6
CRC_LEN = 2
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z

ERROR_REASONS = (
    "bad_prefix",
    "truncated",
    "bad_header",
    "bad_crc",
    "unknown_id",
    "bad_signature",
    "unsigned",
)

Message: TypeAlias = mavlink.MAVLink_message  # Any to mypy: pymavlink ships no type information


def signing_timestamp(unix_time_s: float) -> int:
    """MAVLink 2 signing timestamp (10 us units since 2015-01-01) for a Unix time."""
    return int(max(unix_time_s - SIGNING_EPOCH_UNIX_S, 0.0) * 100_000)


@dataclass(slots=True)
class DecodeResult:
    """The usable messages of one datagram and the count of unusable frames by reason."""

    messages: list[Message] = field(default_factory=list)
    errors: dict[str, int] = field(default_factory=dict)

    def add_error(self, reason: str) -> None:
        self.errors[reason] = self.errors.get(reason, 0) + 1

    @property
    def n_errors(self) -> int:
        return sum(self.errors.values())


class WireCodec:
    """Encoder and datagram decoder for one MAVLink endpoint.

    ``system_id``/``component_id`` are stamped on every frame this end sends. With
    ``signing_key`` (32 bytes) every outgoing frame is signed and unsigned incoming frames
    are rejected unless ``accept_unsigned``. Thread-safe: sends from several threads share
    one sequence counter and one signing timestamp.
    """

    def __init__(
        self,
        system_id: int,
        component_id: int,
        *,
        signing_key: bytes | None = None,
        link_id: int = 0,
        accept_unsigned: bool = False,
        unix_time: Callable[[], float] = time.time,
    ) -> None:
        if signing_key is not None and len(signing_key) != 32:
            raise ValueError(f"signing key must be 32 bytes, got {len(signing_key)}")
        self._mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._lock = threading.Lock()
        self._key = signing_key
        self._accept_unsigned = accept_unsigned
        if signing_key is not None:
            signing = self._mav.signing
            signing.secret_key = signing_key
            signing.sign_outgoing = True
            signing.link_id = link_id
            signing.timestamp = signing_timestamp(unix_time())
            if accept_unsigned:
                signing.allow_unsigned_callback = lambda _mav, _msg_id: True

    @property
    def mav(self) -> mavlink.MAVLink:
        """The pymavlink encoder: use its ``*_encode`` methods to build messages."""
        return self._mav

    @property
    def system_id(self) -> int:
        return int(self._mav.srcSystem)

    @property
    def signing(self) -> bool:
        return self._key is not None

    def encode(self, message: Message) -> bytes:
        """One frame for ``message`` with the next sequence number (signed when signing)."""
        with self._lock:
            frame = bytes(message.pack(self._mav))
            self._mav.seq = (self._mav.seq + 1) % 256
            return frame

    def decode(self, datagram: bytes) -> DecodeResult:
        """Split one datagram into frames and decode each; never raises on bad bytes."""
        result = DecodeResult()
        data = bytes(datagram)
        n = len(data)
        i = 0
        while i < n:
            magic = data[i]
            if magic not in (MAGIC_V1, MAGIC_V2):
                result.add_error("bad_prefix")
                i = _next_marker(data, i + 1)
                continue
            total = _frame_length(data, i)
            if total is None:
                result.add_error("truncated")
                break
            if total < 0:
                result.add_error("bad_header")
                i = _next_marker(data, i + 1)
                continue
            if i + total > n:
                result.add_error("truncated")
                break
            frame = data[i : i + total]
            i += total
            reason = self._precheck(frame)
            if reason is not None:
                result.add_error(reason)
                continue
            try:
                with self._lock:
                    message = self._mav.decode(bytearray(frame))
            except mavlink.MAVError as exc:
                result.add_error(_classify(str(exc.message)))
                continue
            if isinstance(message, mavlink.MAVLink_unknown):
                result.add_error("unknown_id")
                continue
            result.messages.append(message)
        return result

    def _precheck(self, frame: bytes) -> str | None:
        """Signature checks that must happen before pymavlink touches its signing state."""
        if self._key is None:
            return None
        signed = frame[0] == MAGIC_V2 and bool(frame[2] & IFLAG_SIGNED)
        if not signed:
            return None if self._accept_unsigned else "unsigned"
        digest = hashlib.sha256(self._key + frame[:-6]).digest()[:6]
        return None if digest == frame[-6:] else "bad_signature"


def _next_marker(data: bytes, start: int) -> int:
    v2 = data.find(bytes((MAGIC_V2,)), start)
    v1 = data.find(bytes((MAGIC_V1,)), start)
    found = [p for p in (v1, v2) if p >= 0]
    return min(found) if found else len(data)


def _frame_length(data: bytes, i: int) -> int | None:
    """Total frame length starting at ``i``; None if the header itself is cut short,
    -1 for an unknown incompatibility flag."""
    if data[i] == MAGIC_V2:
        if len(data) - i < 3:
            return None
        incompat = data[i + 2]
        if incompat & ~IFLAG_SIGNED:
            return -1
        signature = SIGNATURE_LEN if incompat & IFLAG_SIGNED else 0
        return HEADER_V2 + data[i + 1] + CRC_LEN + signature
    if len(data) - i < 2:
        return None
    return HEADER_V1 + data[i + 1] + CRC_LEN


def _classify(reason: str) -> str:
    text = reason.lower()
    if "crc" in text:
        return "bad_crc"
    if "signature" in text:
        return "bad_signature"
    if "prefix" in text:
        return "bad_prefix"
    return "bad_header"


class SequenceTracker:
    """Counts frames lost in transit from the sequence numbers of each (system, component)."""

    def __init__(self) -> None:
        self._last: dict[tuple[int, int], int] = {}
        self.dropped = 0

    def observe(self, message: Message) -> int:
        """Record one received frame; returns how many frames were missed before it.

        A jump of half the sequence space or more is taken as a duplicate, a reordering or a
        restarted sender, not as loss.
        """
        key = (message.get_srcSystem(), message.get_srcComponent())
        seq = message.get_seq()
        last = self._last.get(key)
        self._last[key] = seq
        if last is None:
            return 0
        gap = (seq - last - 1) % 256
        if gap >= 128:
            return 0
        self.dropped += gap
        return gap


class StreamFramer:
    """Cuts a byte stream (TCP, serial) into whole frames for :meth:`WireCodec.decode`.

    :meth:`feed` returns the whole frames that arrived, back to back, and keeps an incomplete
    last frame (at most one frame long, so the buffer is bounded) for the next call. Bytes
    that cannot start a frame are dropped here and counted as the datagram decoder counts
    them (``bad_prefix`` once per run of junk, also when a run spans reads; ``bad_header``);
    :meth:`take_errors` hands the counts over. The cut follows the decoder's own rules, so
    the decoder sees exactly the frames a datagram of them would hold. A corrupted length
    byte misplaces the next cut and costs the frame after it too, as in the MAVLink
    reference parser.
    """

    def __init__(self) -> None:
        self._pending = b""
        self._in_junk = False  # the last read ended inside a run of junk
        self._errors: dict[str, int] = {}

    @property
    def pending(self) -> int:
        """Bytes held back: the start of a frame not complete yet."""
        return len(self._pending)

    def feed(self, data: bytes) -> bytes:
        buf = self._pending + bytes(data) if self._pending else bytes(data)
        n = len(buf)
        out: list[bytes] = []
        i = 0
        while i < n:
            if buf[i] not in (MAGIC_V1, MAGIC_V2):
                if not (i == 0 and self._in_junk):
                    self._error("bad_prefix")
                i = _next_marker(buf, i + 1)
                self._in_junk = i >= n
                continue
            self._in_junk = False
            total = _frame_length(buf, i)
            if total is None:
                break
            if total < 0:
                self._error("bad_header")
                i = _next_marker(buf, i + 1)
                self._in_junk = i >= n
                continue
            if i + total > n:
                break
            out.append(buf[i : i + total])
            i += total
        self._pending = buf[i:]
        return b"".join(out)

    def _error(self, reason: str) -> None:
        self._errors[reason] = self._errors.get(reason, 0) + 1

    def take_errors(self) -> dict[str, int]:
        """The unusable bytes counted since the last call, by reason."""
        errors, self._errors = self._errors, {}
        return errors

    def reset(self) -> int:
        """Forget a partial frame (the connection closed); returns how many bytes it had."""
        dropped, self._pending, self._in_junk = len(self._pending), b"", False
        return dropped


UDP_MODES = ("udpin", "udpout")
STREAM_MODES = ("tcp", "tcpin", "serial")
MODES = UDP_MODES + STREAM_MODES
DEFAULT_BAUD = 115200
FORMS = "udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or serial:DEVICE[:BAUD]"


@dataclass(frozen=True, slots=True)
class EndpointSpec:
    """Where a MAVLink link goes. ``udpin``/``tcpin`` listen on HOST:PORT (port 0: ephemeral),
    ``udpout``/``tcp`` go to HOST:PORT; for ``serial`` ``host`` is the device and ``port``
    the baud rate (see :attr:`device`, :attr:`baud`)."""

    mode: str  # "udpin" | "udpout" | "tcp" | "tcpin" | "serial"
    host: str
    port: int

    @property
    def stream(self) -> bool:
        """Bytes arrive as a stream (TCP, serial), not as datagrams."""
        return self.mode in STREAM_MODES

    @property
    def listens(self) -> bool:
        """This end waits for the other to come; it learns the peer from valid frames."""
        return self.mode in ("udpin", "tcpin")

    @property
    def device(self) -> str:
        return self.host

    @property
    def baud(self) -> int:
        return self.port

    def __str__(self) -> str:
        return f"{self.mode}:{self.host}:{self.port}"


def parse_endpoint(text: str) -> EndpointSpec:
    """Parse a link description (see FORMS); ValueError naming what was expected."""
    mode, _, rest = text.partition(":")
    if mode not in MODES or not rest:
        raise ValueError(f"endpoint {text!r}: expected {FORMS}")
    if mode == "serial":
        device, _, baud_text = rest.rpartition(":")
        if not device or not baud_text.isdigit():  # no baud given: the whole rest is the device
            device, baud_text = rest, str(DEFAULT_BAUD)
        baud = int(baud_text)
        if not 50 <= baud <= 4_000_000:
            raise ValueError(f"endpoint {text!r}: baud {baud} out of range 50..4000000")
        return EndpointSpec(mode, device, baud)
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host:
        raise ValueError(f"endpoint {text!r}: expected {mode}:HOST:PORT")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"endpoint {text!r}: port {port_text!r} is not a number") from None
    low = 0 if mode in ("udpin", "tcpin") else 1
    if not low <= port <= 65535:
        raise ValueError(f"endpoint {text!r}: port {port} out of range {low}..65535")
    return EndpointSpec(mode, host, port)
