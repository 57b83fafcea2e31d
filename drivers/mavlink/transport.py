"""The bytes under a MAVLink link: UDP, TCP (client or server) or a serial port.

One interface for all of them, used by the driver's link (:mod:`drivers.mavlink.link`) and by
the simulated vehicle's runner (:mod:`sim.ardusub.runner`):

- :meth:`Transport.open` creates the socket or opens the port (for a TCP client, and for a
  serial port that went away, the connection is (re)made by :meth:`poll`);
- :meth:`Transport.poll` waits up to a timeout and returns what arrived, as
  ``(bytes, source)`` chunks; a stream transport (TCP, serial) reports a closed connection
  as ``(b"", source)`` so the caller can drop that source's partial frame;
- :meth:`Transport.send` writes one frame to a peer (a datagram address, or a connection's
  source key); False when there is nobody to send to.

Who the peer is, is the caller's rule (learned from valid frames for ``udpin`` and
``tcpin``; fixed for ``udpout``, ``tcp`` and ``serial``, see :attr:`Transport.fixed_peer`).
Everything that goes wrong with the operating system is counted through ``count`` and never
raised from poll or send: a link comes back on its own when the other end does (a TCP
client reconnects, a serial port is reopened, every ``RECONNECT_S``).
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable, Mapping
from typing import Protocol

from drivers.mavlink.wire import EndpointSpec

Address = tuple[str, int]
Chunk = tuple[bytes, Address | None]
MAX_DATAGRAM = 65535
MAX_READ = 4096
MAX_CLIENTS = 8  # tcpin: connections kept at once; more are refused (counted)
RECONNECT_S = 0.5  # between attempts to (re)connect a TCP client or reopen a serial port
CONNECT_TIMEOUT_S = 1.0
SERIAL_WRITE_TIMEOUT_S = 0.05


class Transport(Protocol):
    spec: EndpointSpec

    @property
    def fixed_peer(self) -> Address | None: ...

    def open(self) -> Address: ...

    def poll(self, timeout_s: float) -> list[Chunk]: ...

    def send(self, frame: bytes, peer: Address) -> bool: ...


    def close(self) -> None: ...


def _loopback(host: str) -> bool:
    return host in ("localhost",) or host.startswith("127.")


class UdpTransport:
    """``udpin`` binds HOST:PORT; ``udpout`` binds an ephemeral port and talks to HOST:PORT."""

    def __init__(self, spec: EndpointSpec, count: Callable[[str], None]) -> None:
        self.spec = spec
        self._count = count
        self._sock: socket.socket | None = None
        self._peer: Address | None = None

    @property
    def fixed_peer(self) -> Address | None:
        return self._peer

    def open(self) -> Address:
        if self._sock is None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                if self.spec.mode == "udpin":
                    sock.bind((self.spec.host, self.spec.port))
                else:
                    self._peer = (socket.gethostbyname(self.spec.host), self.spec.port)
                    sock.bind(("127.0.0.1" if _loopback(self._peer[0]) else "0.0.0.0", 0))
            except OSError:
                sock.close()
                raise
            sock.setblocking(False)
            self._sock = sock
        host, port = self._sock.getsockname()[:2]
        return host, port


    def poll(self, timeout_s: float) -> list[Chunk]:
        sock = self._sock
        if sock is None:
            return []
        try:
            ready, _, _ = select.select([sock], [], [], timeout_s)
        except (OSError, ValueError):  # closed under us
            return []
        out: list[Chunk] = []
        while ready:
            try:
                data, addr = sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:  # e.g. ICMP port unreachable reported on a later recv
                self._count("rx_socket_errors")
                if len(out) > 1000:
                    break
                continue
            out.append((data, (addr[0], addr[1])))
        return out

    def send(self, frame: bytes, peer: Address) -> bool:
        sock = self._sock
        if sock is None:
            return False
        try:
            sock.sendto(frame, peer)
        except OSError:
            self._count("tx_socket_errors")
            return False
        return True

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class _Stream:
    """One connected byte stream (a TCP socket or a serial port) with a send lock, so frames
    sent from several threads never interleave."""

    def __init__(self, fileno: int, read: Callable[[], bytes | None], write: Callable[[bytes], None],
                 close: Callable[[], None]) -> None:
        self.fileno = fileno
        self.read = read
        self.write = write
        self.close = close
        self.lock = threading.Lock()


class TcpClientTransport:
    """``tcp:HOST:PORT``: connect to a listening end (ArduSub SITL and many bridges on 5760);
    reconnects every ``RECONNECT_S`` while the other end is away."""

    def __init__(self, spec: EndpointSpec, count: Callable[[str], None]) -> None:
        self.spec = spec
        self._count = count
        self._conn: _Stream | None = None
        self._next_attempt = 0.0
        self._closed = threading.Event()
        self._ever_connected = False
        self._peer: Address | None = None

    @property
    def fixed_peer(self) -> Address | None:
        return self._peer if self._conn is not None else None

    def open(self) -> Address:
        self._closed.clear()
        self._connect()  # at once if the other end is there; else poll() keeps trying
        return ("", 0) if self._conn is None else self._local

    def _connect(self) -> None:
        now = time.monotonic()
        if self._conn is not None or now < self._next_attempt:
            return
        self._next_attempt = now + RECONNECT_S
        try:
            sock = socket.create_connection((self.spec.host, self.spec.port), timeout=CONNECT_TIMEOUT_S)
        except OSError:
            self._count("tcp_connect_failures")
            return
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.settimeout(None)
        sock.setblocking(False)
        self._local = sock.getsockname()[:2]
        peer = sock.getpeername()
        self._peer = (peer[0], peer[1])
        self._conn = _socket_stream(sock)
        self._count("tcp_reconnects" if self._ever_connected else "tcp_connects")
        self._ever_connected = True


    def poll(self, timeout_s: float) -> list[Chunk]:
        if self._closed.is_set():
            return []
        self._connect()
        conn = self._conn
        if conn is None:
            self._closed.wait(min(timeout_s, max(0.0, self._next_attempt - time.monotonic())))
            return []
        return _read_streams({conn.fileno: (conn, self._peer)}, timeout_s, self._lost, self._count)

    def _lost(self, source: Address | None) -> None:
        if self._conn is not None:
            self._conn.close()
            self._conn = None
            self._count("tcp_disconnects")

    def send(self, frame: bytes, peer: Address) -> bool:
        conn = self._conn
        if conn is None:
            self._count("tx_not_connected")
            return False
        return _write(conn, frame, self._count)

    def close(self) -> None:
        self._closed.set()
        if self._conn is not None:
            self._conn.close()
            self._conn = None


class TcpServerTransport:
    """``tcpin:HOST:PORT``: listen and accept up to ``MAX_CLIENTS`` connections; each one's
    bytes are a source of their own (the caller learns which one is the peer from valid frames,
    as with ``udpin``, so a stray connection cannot take the link)."""

    def __init__(self, spec: EndpointSpec, count: Callable[[str], None]) -> None:
        self.spec = spec
        self._count = count
        self._server: socket.socket | None = None
        self._clients: dict[int, tuple[_Stream, Address]] = {}
        self._by_address: dict[Address, _Stream] = {}
        self._lock = threading.Lock()

    @property
    def fixed_peer(self) -> Address | None:
        return None

    def open(self) -> Address:
        if self._server is None:
            server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                server.bind((self.spec.host, self.spec.port))
                server.listen(MAX_CLIENTS)
            except OSError:
                server.close()
                raise
            server.setblocking(False)
            self._server = server
        host, port = self._server.getsockname()[:2]
        return host, port


    def poll(self, timeout_s: float) -> list[Chunk]:
        server = self._server
        if server is None:
            return []
        with self._lock:
            streams: dict[int, tuple[_Stream, Address | None]] = {fd: (c, a) for fd, (c, a) in self._clients.items()}
        try:
            ready, _, _ = select.select([server.fileno(), *streams], [], [], timeout_s)
        except (OSError, ValueError):
            return []
        if server.fileno() in ready:
            self._accept(server)
        readable = {fd: pair for fd, pair in streams.items() if fd in ready}
        return _read_streams(readable, None, self._lost, self._count) if readable else []

    def _accept(self, server: socket.socket) -> None:
        try:
            sock, addr = server.accept()
        except OSError:
            return
        if len(self._clients) >= MAX_CLIENTS:
            sock.close()
            self._count("tcp_refused")
            return
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.setblocking(False)
        stream = _socket_stream(sock)
        address = (addr[0], addr[1])
        with self._lock:
            self._clients[stream.fileno] = (stream, address)
            self._by_address[address] = stream
        self._count("tcp_connects")

    def _lost(self, source: Address | None) -> None:
        with self._lock:
            stream = self._by_address.pop(source, None) if source is not None else None
            if stream is not None:
                self._clients.pop(stream.fileno, None)
        if stream is not None:
            stream.close()
            self._count("tcp_disconnects")

    def send(self, frame: bytes, peer: Address) -> bool:
        with self._lock:
            stream = self._by_address.get(peer)
        if stream is None:
            self._count("tx_not_connected")
            return False
        return _write(stream, frame, self._count)

    def connected(self, peer: Address) -> bool:
        with self._lock:
            return peer in self._by_address

    def close(self) -> None:
        with self._lock:
            clients = list(self._clients.values())
            self._clients.clear()
            self._by_address.clear()
        for stream, _ in clients:
            stream.close()
        if self._server is not None:
            self._server.close()
            self._server = None


class SerialTransport:
    """``serial:DEVICE[:BAUD]``: a flight controller on USB (pyserial, raw 8N1, no flow
    control); the port is reopened every ``RECONNECT_S`` after it goes away (unplugged)."""

    def __init__(self, spec: EndpointSpec, count: Callable[[str], None]) -> None:
        self.spec = spec
        self._count = count
        self._port: _Stream | None = None
        self._next_attempt = 0.0
        self._closed = threading.Event()
        self._ever_open = False

    @property
    def fixed_peer(self) -> Address | None:
        return (self.spec.device, self.spec.baud) if self._port is not None else None

    def open(self) -> Address:
        self._closed.clear()
        if self._port is None:
            self._port = self._open_port()  # the first open raises: a wrong device is a config error
            self._ever_open = True
        return self.spec.device, self.spec.baud

    def _open_port(self) -> _Stream:
        import serial  # pyserial

        try:
            port = serial.Serial(self.spec.device, self.spec.baud, timeout=0, write_timeout=SERIAL_WRITE_TIMEOUT_S,
                                 exclusive=True)
        except (serial.SerialException, ValueError) as exc:
            raise OSError(str(exc)) from None

        def read() -> bytes:
            try:
                return bytes(port.read(max(1, port.in_waiting)))
            except (serial.SerialException, OSError):
                return b""

        def write(data: bytes) -> None:
            try:
                port.write(data)
            except (serial.SerialException, serial.SerialTimeoutException) as exc:
                raise OSError(str(exc)) from None

        return _Stream(port.fileno(), read, write, port.close)

    def _reopen(self) -> None:
        now = time.monotonic()
        if self._port is not None or now < self._next_attempt:
            return
        self._next_attempt = now + RECONNECT_S
        try:
            self._port = self._open_port()
        except OSError:
            self._count("serial_open_failures")
            return
        self._count("serial_reopens")


    def poll(self, timeout_s: float) -> list[Chunk]:
        if self._closed.is_set():
            return []
        self._reopen()
        port = self._port
        if port is None:
            self._closed.wait(min(timeout_s, max(0.0, self._next_attempt - time.monotonic())))
            return []
        return _read_streams({port.fileno: (port, self.fixed_peer)}, timeout_s, self._lost, self._count)

    def _lost(self, source: Address | None) -> None:
        if self._port is not None:
            self._port.close()
            self._port = None
            self._count("serial_lost")

    def send(self, frame: bytes, peer: Address) -> bool:
        port = self._port
        if port is None:
            self._count("tx_not_connected")
            return False
        return _write(port, frame, self._count)

    def close(self) -> None:
        self._closed.set()
        if self._port is not None:
            self._port.close()
            self._port = None


def _socket_stream(sock: socket.socket) -> _Stream:
    def read() -> bytes | None:  # None: nothing to read; b"": closed
        try:
            return sock.recv(MAX_READ)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            return b""

    def write(data: bytes) -> None:
        view = memoryview(data)
        deadline = time.monotonic() + CONNECT_TIMEOUT_S
        while view:
            try:
                sent = sock.send(view)
            except (BlockingIOError, InterruptedError):
                if time.monotonic() > deadline:
                    raise OSError("send buffer full") from None
                select.select([], [sock], [], 0.01)
                continue
            view = view[sent:]

    def close() -> None:
        try:
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        sock.close()

    return _Stream(sock.fileno(), read, write, close)


def _read_streams(
    streams: Mapping[int, tuple[_Stream, Address | None]],
    timeout_s: float | None,
    lost: Callable[[Address | None], None],
    count: Callable[[str], None],
) -> list[Chunk]:
    """Read every stream that is readable within ``timeout_s`` (None: all are known to be)."""
    if timeout_s is not None:
        try:
            ready, _, _ = select.select(list(streams), [], [], timeout_s)
        except (OSError, ValueError):
            return []
    else:
        ready = list(streams)
    out: list[Chunk] = []
    for fd in ready:
        stream, source = streams[fd]
        data = stream.read()
        if data is None:  # nothing after all
            continue
        if not data:  # closed by the other end (or the device went away)
            lost(source)
            out.append((b"", source))
            continue
        out.append((data, source))
    return out


def _write(stream: _Stream, frame: bytes, count: Callable[[str], None]) -> bool:
    with stream.lock:
        try:
            stream.write(frame)
        except OSError:
            count("tx_socket_errors")
            return False
    return True


AnyTransport = UdpTransport | TcpClientTransport | TcpServerTransport | SerialTransport


def make_transport(spec: EndpointSpec, count: Callable[[str], None]) -> AnyTransport:
    """The transport for an endpoint (see :func:`drivers.mavlink.wire.parse_endpoint`)."""
    if spec.mode in ("udpin", "udpout"):
        return UdpTransport(spec, count)
    if spec.mode == "tcp":
        return TcpClientTransport(spec, count)
    if spec.mode == "tcpin":
        return TcpServerTransport(spec, count)
    if spec.mode == "serial":
        return SerialTransport(spec, count)
    raise ValueError(f"{spec}: no transport for mode {spec.mode!r}")
