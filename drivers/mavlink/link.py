"""The link to the vehicle: transport (UDP, TCP or serial), receive thread and the receive path.

:meth:`MavlinkLink.receive_datagram` is the whole receive path (decode, filter, count, store,
answer TIMESYNC); the receive thread calls it for every datagram, or, on a byte stream (TCP,
serial), for every run of whole frames the stream's :class:`~drivers.mavlink.wire.StreamFramer`
cut, and tests call it directly with recorded or random bytes. Bytes from the wire are
untrusted: anything unusable is counted and dropped, never raised.

Address rules: with ``udpin`` (and ``tcpin``, per connection) the vehicle's address is learned
only from bytes holding a valid frame from the vehicle's system id (so a stray datagram or
connection cannot redirect the commands); with ``udpout`` only datagrams from the configured
vehicle address are read at all; ``tcp`` and ``serial`` have one other end. A TCP client
reconnects and a serial port is reopened on their own (:mod:`drivers.mavlink.transport`).
"""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable

from drivers.mavlink import telemetry as tm
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.store import TelemetryStore
from drivers.mavlink.transport import Address, make_transport
from drivers.mavlink.wire import Message, SequenceTracker, StreamFramer, WireCodec, parse_endpoint
from drivers.messages import DriverError

RECV_POLL_S = 0.1
TIMESYNC_PENDING = 32


class MavlinkLink:
    """One MAVLink endpoint toward one vehicle system."""

    def __init__(
        self,
        settings: MavlinkSettings,
        *,
        now: Callable[[], float],
        signing_key: bytes | None = None,
    ) -> None:
        self.settings = settings
        self.endpoint = parse_endpoint(settings.connection)
        self._now = now
        self.codec = WireCodec(
            settings.system_id, settings.component_id, signing_key=signing_key,
            accept_unsigned=settings.accept_unsigned,
        )
        self.store = TelemetryStore(settings)
        self.sequence = SequenceTracker()
        self.counters: Counter[str] = Counter()
        self._counter_lock = threading.Lock()
        self._send_lock = threading.Lock()
        self.transport = make_transport(self.endpoint, self._count)
        self._bound = False
        self._framers: dict[Address | None, StreamFramer] = {}
        self.peer: Address | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._timesync_sent: dict[int, None] = {}
        self._rtt_s: list[float] = []
        self._rtt_lock = threading.Lock()

    # -- lifecycle -----------------------------------------------------------------------
    def bind(self) -> tuple[str, int]:
        """Create and bind the socket or open the port (idempotent); returns the local address
        (a TCP client not connected yet: ``("", 0)``; serial: the device and baud)."""
        ep = self.endpoint
        try:
            local = self.transport.open()
        except OSError as exc:
            what = "cannot open" if ep.mode == "serial" else "cannot bind"
            raise DriverError(f"mavlink connection {ep}: {what} ({exc.strerror or exc})") from None
        if not self._bound and not ep.listens:
            self.peer = self.transport.fixed_peer or (ep.host, ep.port)
        self._bound = True
        return local

    def start(self) -> None:
        """Bind if needed and start the receive thread."""
        self.bind()
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._receive_loop, name="mavlink-rx", daemon=True)
            self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self.transport.close()
        self._bound = False

    def _receive_loop(self) -> None:
        stream = self.endpoint.stream
        while not self._stop.is_set():
            for data, source in self.transport.poll(RECV_POLL_S):
                if stream:
                    data = self._frames(data, source)
                    if not data:
                        continue
                self.receive_datagram(data, source, self._now())

    def _frames(self, data: bytes, source: Address | None) -> bytes:
        """A stream's bytes up to the last whole frame; b"" at a closed connection."""
        if not data:  # closed: its partial frame is lost, and a listening end forgets it
            framer = self._framers.pop(source, None)
            if framer is not None and framer.reset():
                self._count("rx_truncated")
            if self.endpoint.listens and source == self.peer:
                self.peer = None
            return b""
        framer = self._framers.setdefault(source, StreamFramer())
        frames = framer.feed(data)
        for reason, count in framer.take_errors().items():
            self._count(f"rx_{reason}", count)
        return frames

    # -- the receive path ----------------------------------------------------------------
    def receive_datagram(self, data: bytes, addr: tuple[str, int] | None, now_s: float) -> int:
        """Decode one datagram and take its frames in; returns how many were from the vehicle."""
        self._count("rx_datagrams")
        if self.endpoint.mode == "udpout" and addr is not None and addr != self.peer:
            self._count("rx_foreign_datagrams")
            return 0
        result = self.codec.decode(data)
        for reason, count in result.errors.items():
            self._count(f"rx_{reason}", count)
        accepted = 0
        target = self.settings.target_system
        for msg in result.messages:
            if msg.get_srcSystem() != target:
                self._count("rx_other_system")
                continue
            accepted += 1
            self.sequence.observe(msg)
            if not tm.plausible(msg):  # a valid frame carrying values no vehicle can report
                self._count("rx_out_of_range")
                continue
            self.store.update(msg, now_s)
            if msg.get_type() == "TIMESYNC":
                self._timesync(msg)
        if accepted:
            self._count("rx_frames", accepted)
            if self.endpoint.listens and addr is not None and addr != self.peer:
                if self.peer is not None:
                    self._count("vehicle_address_changes")
                self.peer = addr
        return accepted

    def _timesync(self, msg: Message) -> None:
        if msg.tc1 == 0:  # the vehicle asks: answer with our clock (ns), echoing its ts1
            self.send(self.codec.mav.timesync_encode(time.monotonic_ns(), msg.ts1))
            return
        with self._rtt_lock:
            if msg.ts1 in self._timesync_sent:
                del self._timesync_sent[msg.ts1]
                self._rtt_s.append((time.monotonic_ns() - msg.ts1) / 1e9)
                del self._rtt_s[:-16]

    # -- sending -------------------------------------------------------------------------
    def send(self, message: Message) -> bool:
        """Send one message to the vehicle; False (counted) when there is no address or
        connection yet, or the operating system refused it."""
        peer = self.peer
        if not self._bound or peer is None:
            self._count("tx_no_peer")
            return False
        with self._send_lock:  # frames leave in the order they were signed (the receiver drops older timestamps)
            sent = self.transport.send(self.codec.encode(message), peer)
        if not sent:
            return False
        self._count("tx_frames")
        return True

    def send_timesync(self) -> None:
        """Ask the vehicle for a TIMESYNC round trip (answered in the receive path)."""
        stamp = time.monotonic_ns()
        with self._rtt_lock:
            self._timesync_sent[stamp] = None
            while len(self._timesync_sent) > TIMESYNC_PENDING:
                del self._timesync_sent[next(iter(self._timesync_sent))]
        self.send(self.codec.mav.timesync_encode(0, stamp))

    def latency_s(self) -> float:
        """Median of the recent TIMESYNC round trips (s); NaN before the first."""
        with self._rtt_lock:
            if not self._rtt_s:
                return float("nan")
            ordered = sorted(self._rtt_s)
        return ordered[len(ordered) // 2]

    # -- counters ------------------------------------------------------------------------
    def _count(self, name: str, n: int = 1) -> None:
        with self._counter_lock:
            self.counters[name] += n

    def counter_snapshot(self) -> dict[str, int]:
        with self._counter_lock:
            out = dict(self.counters)
        out["rx_dropped"] = self.sequence.dropped
        out["events_dropped"] = self.store.events_dropped
        return out
