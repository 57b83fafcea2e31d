"""A socketcand-protocol TCP server: a python-can bus served to clients over TCP.

The server side of the ASCII protocol that python-can's ``socketcand`` interface speaks
(see ``can/interfaces/socketcand/socketcand.py`` and linux-can/socketcand):

    server: < hi >                      client: < open CHANNEL >
    server: < ok >                      client: < rawmode >
    server: < ok >
    then, both ways:
    server: < frame ID SEC.USEC DATAHEX >    (ID: 3 hex digits standard, 8 extended)
    server: < error ID SEC.USEC >            (error frames)
    client: < send ID LEN B0 B1 ... >        (bytes in hex, LEN in hex)
    client: < echo >  -> server: < echo >

Each client gets its own connection to the bus (``bus_factory``), so what one client sends
reaches the vehicle and every other client, as on a wire. Bytes from a client are
untrusted: a malformed command is counted and ignored.

python-can's client reads each handshake reply with a single ``recv`` and compares it
exactly, so frames must not follow ``< ok >`` into that read: the server streams frames to a
client only after the client has sent its first command in raw mode (or after
``stream_grace_s`` for a client that only listens).
"""

from __future__ import annotations

import socket
import socketserver
import threading
import time
from collections import deque
from collections.abc import Callable

import can

MAX_PENDING = 4096  # bytes of an unterminated command before it is thrown away


def format_frame(msg: can.Message) -> str:
    """One bus frame as the server sends it."""
    ts = msg.timestamp or time.time()
    sec = int(ts)
    usec = min(int(round((ts - sec) * 1e6)), 999_999)
    can_id = f"{msg.arbitration_id & 0x1FFFFFFF:08X}" if msg.is_extended_id else f"{msg.arbitration_id & 0x7FF:03X}"
    if msg.is_error_frame:
        return f"< error {msg.arbitration_id & 0x1FFFFFFF:08X} {sec}.{usec:06d} >"
    return f"< frame {can_id} {sec}.{usec:06d} {bytes(msg.data).hex().upper()} >"


def parse_send(command: str) -> can.Message | None:
    """``< send ID LEN B0 .. >`` -> a frame, or None when it is not a valid send command."""
    parts = command[1:-1].split()
    if len(parts) < 3 or parts[0] != "send":
        return None
    id_text, len_text, data_text = parts[1], parts[2], parts[3:]
    try:
        can_id = int(id_text, 16)
        length = int(len_text, 16)
        data = bytes(int(b, 16) for b in data_text)
    except ValueError:
        return None
    extended = len(id_text) > 3
    if can_id < 0 or can_id > (0x1FFFFFFF if extended else 0x7FF) or not 0 <= length <= 8 or length != len(data):
        return None
    return can.Message(arbitration_id=can_id, is_extended_id=extended, data=data)


def split_commands(buffer: str) -> tuple[list[str], str]:
    """Complete ``< ... >`` commands in ``buffer`` and the unfinished rest."""
    commands: list[str] = []
    while True:
        start = buffer.find("<")
        if start < 0:
            return commands, ""
        end = buffer.find(">", start)
        if end < 0:
            rest = buffer[start:]
            return commands, "" if len(rest) > MAX_PENDING else rest
        commands.append(buffer[start : end + 1])
        buffer = buffer[end + 1 :]


class _CommandReader:
    """Commands from a client socket, one at a time (None once the client has gone)."""

    def __init__(self, sock: socket.socket) -> None:
        self._sock = sock
        self._pending = ""
        self._ready: deque[str] = deque()

    def next(self) -> str | None:
        while not self._ready:
            try:
                chunk = self._sock.recv(4096)
            except OSError:
                return None
            if not chunk:
                return None
            commands, self._pending = split_commands(self._pending + chunk.decode("ascii", errors="replace"))
            self._ready.extend(commands)
        return self._ready.popleft()


class SocketcandServer:
    """Serves ``channel`` of a bus on ``host:port`` (``port=0``: an ephemeral port)."""

    def __init__(
        self,
        bus_factory: Callable[[], can.BusABC],
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        channel: str = "rov0",
        stream_grace_s: float = 0.5,
    ) -> None:
        self.bus_factory = bus_factory
        self.channel = channel
        self.stream_grace_s = stream_grace_s
        self.counts = {"clients": 0, "commands": 0, "bad_commands": 0, "frames_in": 0, "frames_out": 0}
        self._lock = threading.Lock()
        self._clients: set[socket.socket] = set()
        server = self

        class Handler(socketserver.BaseRequestHandler):
            def handle(self) -> None:
                server._serve_client(self.request)

        class Server(socketserver.ThreadingTCPServer):
            daemon_threads = True
            allow_reuse_address = True

        self._server = Server((host, port), Handler)
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> tuple[str, int]:
        host, port = self._server.server_address[:2]
        return str(host), int(port)

    def start(self) -> tuple[str, int]:
        self._thread = threading.Thread(target=self._server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="socketcand-server", daemon=True)
        self._thread.start()
        return self.address

    def stop(self) -> None:
        """Stop accepting and close every client connection."""
        self._server.shutdown()
        self._server.server_close()
        with self._lock:
            clients = list(self._clients)
        for sock in clients:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        if self._thread is not None:
            self._thread.join(timeout=2.0)

    def _count(self, key: str, n: int = 1) -> None:
        with self._lock:
            self.counts[key] += n

    # -- one client --------------------------------------------------------------------------
    def _serve_client(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._count("clients")
        with self._lock:
            self._clients.add(sock)
        try:
            self._client_session(sock)
        finally:
            with self._lock:
                self._clients.discard(sock)

    def _client_session(self, sock: socket.socket) -> None:
        send_lock = threading.Lock()

        def send(text: str) -> bool:
            try:
                with send_lock:
                    sock.sendall(text.encode("ascii"))
                return True
            except OSError:
                return False

        reader = _CommandReader(sock)
        next_command = reader.next

        if not send("< hi >"):
            return
        opened = next_command()
        if opened is None:
            return
        words = opened[1:-1].split()
        if words[:1] != ["open"] or words[1:] != [self.channel]:
            self._count("bad_commands")
            send(f"< error could not open bus {' '.join(words[1:])!r}: this server has {self.channel!r} >")
            return
        send("< ok >")
        mode = next_command()
        if mode is None or mode[1:-1].split() != ["rawmode"]:
            self._count("bad_commands")
            send("< error expected rawmode >")
            return
        send("< ok >")
        streaming = threading.Event()
        grace_until = time.monotonic() + self.stream_grace_s

        def forward(msg: can.Message) -> None:
            if not streaming.is_set():
                if time.monotonic() < grace_until:
                    return
                streaming.set()
            if send(format_frame(msg)):
                self._count("frames_out")

        bus = self.bus_factory()
        notifier = can.Notifier(bus, [forward], timeout=0.1)
        try:
            while (command := next_command()) is not None:
                self._count("commands")
                streaming.set()
                words = command[1:-1].split()
                if words[:1] == ["send"]:
                    frame = parse_send(command)
                    if frame is None:
                        self._count("bad_commands")
                        continue
                    try:
                        bus.send(frame)
                        self._count("frames_in")
                    except can.CanError:
                        self._count("bad_commands")
                elif words == ["echo"]:
                    send("< echo >")
                else:
                    self._count("bad_commands")
        finally:
            notifier.stop(timeout=1.0)
            bus.shutdown()
            try:
                sock.close()
            except OSError:
                pass
