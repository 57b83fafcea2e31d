"""SocketCAN driver: a CAN-bus ROV through a DBC-described protocol, over python-can.

Receive: a python-can Notifier thread feeds the latest-value store; :meth:`read` turns the
store into a Measurement (SI units, NED/FRD) without touching the bus. Send: the thruster
frames every tick (neutral unless armed), a station heartbeat, arm requests that wait for
the vehicle's acknowledgement and disarm requests that never block the tick. Health
(:mod:`drivers.socketcan.health`): a silent vehicle, a missing vehicle heartbeat,
vehicle-reported faults, bus-off, an error-frame burst and failing sends are faults, so the
station fails safe. Neutral frames go out on open, disarm, close and process exit.
"""

from __future__ import annotations

import atexit
import errno
import math
import time
import weakref
from collections.abc import Callable, Mapping
from typing import Any

import can

from drivers.base import DriverBase
from drivers.messages import DriverError, Health, Measurement, ThrusterCommands
from drivers.socketcan import dbc as dbcmod
from drivers.socketcan import socketcand_link
from drivers.socketcan.candump import CandumpTap
from drivers.socketcan.codec import RxCodec, ThrusterFrames
from drivers.socketcan.dbc import SignalRef
from drivers.socketcan.dronecan_out import RawCommandFrames
from drivers.socketcan.handshake import ArmHandshake, StationHeartbeat
from drivers.socketcan.health import LinkState, RateMeter, arm_blockers, assess, rate_floors_hz
from drivers.socketcan.measure import MeasurementReader
from drivers.socketcan.settings import SocketCanSettings
from drivers.socketcan.store import FrameStore
from vehicle.params import VehicleParams

ARM_RESEND_S = 0.25  # an unanswered arm/disarm request is repeated (same token) this often
FLOWN_ON = ("depth_m", "heading_rad", "roll_rad", "pitch_rad", "yaw_rate_rad_s")  # rate-checked before arming


class SocketCanDriver(DriverBase):
    """A vehicle on a CAN bus (socketcan, virtual, socketcand, or any python-can interface)."""

    Settings = SocketCanSettings

    def __init__(
        self,
        settings: Mapping[str, object] | SocketCanSettings | None = None,
        *,
        vehicle: VehicleParams,
        now: Callable[[], float],
    ) -> None:
        if isinstance(settings, SocketCanSettings):
            self.settings = settings
        else:
            self.settings = SocketCanSettings.model_validate(dict(settings or {}))
        s = self.settings
        self.n_thrusters = vehicle.n_thrusters
        self._now = now
        self.armed = False
        db = dbcmod.load_dbc(s.dbc_file)
        c = s.commands
        thruster_refs = [SignalRef.parse(t) for t in c.thrusters]
        try:
            if s.output == "dronecan":
                d = s.dronecan
                self._thrusters: ThrusterFrames | RawCommandFrames = RawCommandFrames(
                    self.n_thrusters, node_id=d.node_id, priority=d.priority, esc_index=d.esc_index
                )
            else:
                self._thrusters = ThrusterFrames(db, thruster_refs, self.n_thrusters, s.counter_signal)
        except ValueError as exc:
            raise DriverError(f"socketcan driver: {exc}") from None
        self._heartbeat_frames = StationHeartbeat(db, c.heartbeat_state, s.counter_signal, s.heartbeat_period_s)
        self._arming = ArmHandshake(db, c)
        tx = {self._heartbeat_frames.message_name, self._arming.request_message,
              *(r.message for r in thruster_refs)}
        self._codec = RxCodec(db, tx, s.counter_signal)
        self._reader = MeasurementReader(db, s)
        flown_on = {s.status.message} | {
            ref.message for field, ref in s.measurement.refs().items()
            if field.partition("[")[0] in FLOWN_ON}
        self._rates = RateMeter(rate_floors_hz({name: dbcmod.cycle_time_s(db.get_message_by_name(name))
                                                for name in sorted(flown_on)}, s.rate_floor), s.rate_window_s)
        self._bus: can.BusABC | None = None
        self._notifier: can.Notifier | None = None
        self._store: FrameStore | None = None
        self._tap: CandumpTap | None = None
        self._last_hb_s = -math.inf
        self._armed_since_seq = 0  # status sequence number when the arm was acknowledged
        self._tx: dict[str, int] = {"tx_frames": 0, "tx_errors": 0, "tx_consecutive_errors": 0}
        self._latency_s = math.nan
        self._events: list[tuple[float, str, str]] = []
        self._last_faults: tuple[str, ...] = ()
        self._cached: tuple[int, Measurement] = (-1, Measurement())
        self._atexit: Callable[[], None] | None = None
        self._pending_disarm: tuple[int, int, float, float] | None = None  # token, seq0, sent, last sent
        self._server_closed = False

    # -- lifecycle -----------------------------------------------------------------------
    def open(self) -> None:
        if self._bus is not None:
            return
        s = self.settings
        kwargs: dict[str, Any] = {"interface": s.interface, "channel": s.channel}
        if s.bitrate is not None:
            kwargs["bitrate"] = s.bitrate
        if s.interface == "socketcand":
            socketcand_link.quiet_partial_reads()
            problem = socketcand_link.probe(s.host, s.port)
            if problem is not None:
                raise DriverError(
                    f"socketcan driver: no socketcand server at {s.host}:{s.port} ({problem}); start socketcand "
                    f"on the vehicle's machine or `rov-station sim-vehicle can --serve {s.host}:{s.port}`"
                )
            kwargs.update(host=s.host, port=s.port, tcp_tune=True)
        where = f"{s.interface} bus {s.channel!r}" + (f" at {s.host}:{s.port}" if s.interface == "socketcand" else "")
        try:
            self._bus = can.Bus(**kwargs)
        except (can.CanError, OSError, ValueError) as exc:
            code = getattr(exc, "errno", None)
            if code == errno.EAFNOSUPPORT:
                reason = ("this kernel has no SocketCAN support (Errno 97); on the topside use "
                          "interface = \"socketcand\" to reach a bus served over TCP")
            elif code == errno.ENODEV:
                reason = f"no CAN interface {s.channel!r} on this machine (ip link show; bring it up first)"
            else:
                reason = str(exc)
            raise DriverError(f"socketcan driver: cannot open {where}: {reason}") from None
        if s.candump is not None:
            self._tap = CandumpTap(s.candump, s.channel)
        self._store = FrameStore(self._codec, self._now, tap=self._tap)
        self._notifier = can.Notifier(self._bus, [self._store], timeout=0.1)
        ref = weakref.ref(self)

        def neutral_at_exit() -> None:
            driver = ref()
            if driver is not None:
                driver._send_neutral()

        self._atexit = neutral_at_exit
        atexit.register(neutral_at_exit)
        self._send_neutral()

    def close(self) -> None:
        if self._bus is None:
            return
        self.armed = False
        self._send_neutral()
        self._send(self._arming.frame(False))
        if self._notifier is not None:
            self._notifier.stop(timeout=1.0)
        self._bus.shutdown()
        if self._tap is not None:
            self._tap.close()
        if self._atexit is not None:
            atexit.unregister(self._atexit)
        self._bus = None
        self._notifier = None

    # -- the protocol --------------------------------------------------------------------
    def read(self, now_s: float) -> Measurement:
        store = self._require_store()
        version, cached = self._cached
        if store.version != version:
            cached = self._reader.measurement(store.snapshot())
            self._cached = (store.version, cached)
        return cached

    def write(self, commands: ThrusterCommands) -> None:
        self._require_store()
        if len(commands.normalised) != self.n_thrusters:
            self._send_neutral()
            raise DriverError(
                f"socketcan driver: expected {self.n_thrusters} thruster commands, got {len(commands.normalised)}"
            )
        if self.armed:
            try:
                frames = self._thrusters.frames(commands.normalised, commands.pwm_us)
            except ValueError as exc:
                self._send_neutral()
                raise DriverError(f"socketcan driver: {exc}; sent neutral") from None
        else:
            frames = self._thrusters.neutral()
        for frame in frames:
            self._send(frame)
        self._heartbeat_if_due()
        self._follow_disarm()

    def arm(self) -> None:
        """Arm through the request/acknowledgement handshake. Blocks (on the store's condition,
        at most ``arm_timeout_s`` for each step) until the vehicle is heard, fresh frames and a
        fresh status, then until it acknowledges; raises DriverError with the reason if not."""
        store = self._require_store()
        s = self.settings

        def heard(st: FrameStore) -> bool:
            now = self._now()
            status = st.latest(s.status.message)
            return (now - st.last_valid_s <= s.link_timeout_s and status is not None
                    and now - status.time_s <= s.status_timeout_s)

        if not store.wait_until(heard, s.arm_timeout_s):
            link_age = self._now() - store.last_valid_s
            if not link_age <= s.link_timeout_s:  # also NaN: never heard
                raise DriverError("socketcan driver: cannot arm: no valid frame from the vehicle"
                                  + ("" if math.isnan(link_age) else f" for {link_age:.2f} s"))
            raise DriverError(f"socketcan driver: cannot arm: no {s.status.message} from the vehicle "
                              f"within {s.status_timeout_s:g} s")
        self._send_neutral()
        armed, result = self._request_arm()
        if not armed or result != "ACCEPTED" and result != "0":
            raise DriverError(f"socketcan driver: the vehicle refused to arm: {result}")
        status = store.latest(self.settings.status.message)
        self._armed_since_seq = 0 if status is None else status.seq
        self.armed = True
        self._heartbeat()
        self._event("info", "vehicle armed (acknowledged)")

    def disarm(self) -> None:
        """Thrust stops at once (neutral setpoints, heartbeat DISARMED) and a disarm request
        goes out; it never blocks the tick. Its acknowledgement is followed up on each
        :meth:`write`: the request is repeated every ``ARM_RESEND_S`` until the vehicle answers
        or ``arm_timeout_s`` passes (station clock), with an event either way."""
        self.armed = False
        if self._bus is None:
            return
        self._send_neutral()
        token, seq0 = self._arming.new_request(self._require_store())
        self._send(self._arming.frame(False))
        self._pending_disarm = (token, seq0, self._now(), self._now())

    def health(self, now_s: float) -> Health:
        if self._store is None or self._bus is None:
            return Health(ok=False, link_age_s=math.inf, faults=("closed",), counters=self._counters(),
                          arm_blockers=("the CAN bus is not open",))
        s = self.settings
        store = self._store
        link = LinkState(self.armed, self._armed_since_seq, self._tx["tx_consecutive_errors"])
        faults, link_age, battery_v = assess(store, self._reader, s, now_s, link)
        if "link_lost" in faults and s.interface == "socketcand" and not self._server_closed:
            self._server_closed = socketcand_link.connection_closed(self._bus)
            if self._server_closed and self._notifier is not None:
                self._notifier.stop(timeout=1.0)  # python-can's client would spin on the dead socket
                self._event("error", f"socketcand server {s.host}:{s.port} closed the connection")
        if self._server_closed:
            faults.append("socketcand_closed")
        result = tuple(faults)
        self._rates.update(store, now_s)
        blockers = arm_blockers(store, s, now_s, self._rates)
        if result != self._last_faults:
            appeared = [f for f in result if f not in self._last_faults]
            cleared = [f for f in self._last_faults if f not in result]
            if appeared:
                self._event("warning", "CAN faults: " + ", ".join(appeared))
            if cleared:
                self._event("info", "CAN faults cleared: " + ", ".join(cleared))
            self._last_faults = result
        return Health(
            ok=not result,
            link_age_s=link_age,
            faults=result,
            counters=self._counters(),
            battery_v=battery_v,
            latency_s=self._latency_s,
            detail=store.last_exception,
            arm_blockers=tuple(blockers),
        )

    def signal_ages_s(self, now_s: float) -> dict[str, float]:
        """Age (s, station clock) of every DBC signal received so far, by ``MESSAGE.Signal``:
        also the signals no Measurement field carries (battery current, fault bits, ...)."""
        return {f"{name}.{signal}": now_s - latest.time_s
                for name, latest in self._require_store().snapshot().items() for signal in latest.values}

    def drain_events(self) -> list[tuple[float, str, str]]:
        """Events since the last call, as (station time, level, text), for the run log."""
        events, self._events = self._events, []
        return events

    @property
    def store(self) -> FrameStore:
        """The latest-value store (open drivers only)."""
        return self._require_store()

    @property
    def tx_frames(self) -> int:
        return self._tx["tx_frames"]

    # -- internals -----------------------------------------------------------------------
    def _require_store(self) -> FrameStore:
        if self._store is None or self._bus is None:
            raise DriverError("socketcan driver is not open")
        return self._store

    def _send(self, frame: can.Message) -> bool:
        if self._bus is None:
            return False
        frame.channel = self.settings.channel
        frame.is_rx = False
        frame.timestamp = time.time()
        try:
            self._bus.send(frame, timeout=0.05)
        except (can.CanError, OSError) as exc:
            self._tx["tx_errors"] += 1
            self._tx["tx_consecutive_errors"] += 1
            if self._tx["tx_consecutive_errors"] == self.settings.tx_fail_limit:
                self._event("error", f"CAN send failing: {exc}")
            return False
        self._tx["tx_frames"] += 1
        self._tx["tx_consecutive_errors"] = 0
        if self._tap is not None:
            self._tap(frame)
        return True

    def _send_neutral(self) -> None:
        if self._bus is None:
            return
        for frame in self._thrusters.neutral():
            self._send(frame)
        self._heartbeat()

    def _heartbeat_if_due(self) -> None:
        if self._now() - self._last_hb_s >= self._heartbeat_frames.period_s - 1e-9:
            self._heartbeat()

    def _heartbeat(self) -> None:
        self._last_hb_s = self._now()
        self._send(self._heartbeat_frames.frame(self.armed))

    def _request_arm(self) -> tuple[bool, str]:
        """Send an arm request and wait (wall clock, on the store's condition) for its answer."""
        store = self._require_store()
        self._pending_disarm = None
        token, seq0 = self._arming.new_request(store)
        timeout = self.settings.arm_timeout_s
        start = time.monotonic()
        deadline = start + timeout
        while True:
            self._send(self._arming.frame(True))
            remaining = deadline - time.monotonic()
            if store.wait_until(lambda st: self._arming.answer(st, token, seq0) is not None,
                                min(ARM_RESEND_S, max(remaining, 0.0))):
                break
            if time.monotonic() >= deadline:
                raise DriverError(
                    f"socketcan driver: no {self._arming.ack_message} for the arm request within {timeout:g} s"
                )
        self._latency_s = time.monotonic() - start
        answer = self._arming.answer(store, token, seq0)
        assert answer is not None
        return answer

    def _follow_disarm(self) -> None:
        if self._pending_disarm is None:
            return
        token, seq0, sent_s, last_s = self._pending_disarm
        now = self._now()
        answer = self._arming.answer(self._require_store(), token, seq0)
        if answer is not None:
            self._pending_disarm = None
            armed, result = answer
            if armed:
                self._event("error", f"the vehicle is still armed after a disarm request: {result}")
            else:
                self._event("info", "vehicle disarmed (acknowledged)")
        elif now - sent_s > self.settings.arm_timeout_s:
            self._pending_disarm = None
            self._event("warning", f"no {self._arming.ack_message} for the disarm request within "
                                   f"{self.settings.arm_timeout_s:g} s; thrusters are held neutral")
        elif now - last_s >= ARM_RESEND_S:
            self._send(self._arming.frame(False))
            self._pending_disarm = (token, seq0, sent_s, now)

    def _event(self, level: str, text: str) -> None:
        self._events.append((self._now(), level, text))

    def _counters(self) -> dict[str, int]:
        """Monotonic counts: the store's receive counters and the sends."""
        counts = {} if self._store is None else self._store.counters()
        counts.update(tx_frames=self._tx["tx_frames"], tx_errors=self._tx["tx_errors"])
        return counts
