"""A simulated ROV on a CAN bus, behind ``configs/can/rov.dbc``.

The physics is a :class:`sim.vehicle.SimVehicle`; this class is its electronics: sensor
frames at the sensors' own rates, a status/heartbeat frame, thruster setpoints applied only
while armed, arm/disarm requests answered with an acknowledgement, and its own safety: no
thruster frame within ``command_timeout_s`` -> neutral; no station heartbeat within
``heartbeat_timeout_s`` -> disarm. Time is the plant's sim time; :meth:`step` is called by
a runner (real time, :mod:`sim.can_vehicle.runner`) or by a test (lockstep). Received frames
are handled on the bus Notifier's thread, so an arm request is answered between steps.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, cast

import can
import numpy as np

from sim.can_vehicle import protocol as p
from sim.can_vehicle.dronecan_esc import RawCommandReceiver
from sim.vehicle import SimVehicle

FAULTS = ("FaultThruster", "FaultSensor", "FaultOvertemp")


@dataclass(frozen=True, slots=True)
class CanVehicleSettings:
    dbc_path: Path = p.DEFAULT_DBC
    command_timeout_s: float = 0.5
    heartbeat_timeout_s: float = 1.0
    status_period_s: float | None = None  # None: the DBC's cycle time of VEHICLE_STATUS
    status_delay_s: float = 0.0  # > 0: the first status this long after the station is first heard (a slow boot)
    thruster_input: Literal["dbc", "dronecan"] = "dbc"
    esc_index: tuple[int, ...] | None = None  # dronecan: ESC index per thruster
    battery_v: float = 16.0  # open-circuit pack voltage
    battery_resistance_ohm: float = 0.02
    amps_per_newton: float = 0.35  # crude T200 current draw per newton of thrust at 16 V


class CanVehicle:
    def __init__(self, plant: SimVehicle, bus: can.BusABC, settings: CanVehicleSettings = CanVehicleSettings()) -> None:
        self.plant = plant
        self.bus = bus
        self.settings = settings
        db = p.load(settings.dbc_path)
        self._sensors = p.SensorFrames(db)
        self._ack = p.Encoder(db.get_message_by_name(p.ARM_ACK))
        n = plant.n_thrusters
        self.n_thrusters = n
        self._thruster_msgs: dict[tuple[int, bool], tuple[str, tuple[int, ...], tuple[str, ...]]] = {}
        for name, signals in p.THRUSTER_FRAMES:
            idx = tuple(i for i in range(len(signals)) if int(signals[i][1:]) - 1 < n)
            if idx:
                m = db.get_message_by_name(name)
                self._thruster_msgs[(m.frame_id, False)] = (name, tuple(int(signals[i][1:]) - 1 for i in idx),
                                                            tuple(signals[i] for i in idx))
        self._messages = {(m.frame_id, bool(m.is_extended_frame)): m for m in db.messages}
        self._counters = {m.name: p.Counter(m.get_signal_by_name(p.COUNTER).length)
                          for m in db.messages if p.COUNTER in {s.name for s in m.signals}}
        self._dronecan = (RawCommandReceiver(n, settings.esc_index)
                          if settings.thruster_input == "dronecan" else None)
        period = settings.status_period_s
        if period is None:
            cycle = db.get_message_by_name(p.STATUS).cycle_time
            period = cycle / 1000.0 if cycle else 0.1
        self._status_period_s = period
        # with a status delay, no status until the station is heard (then the delay runs)
        self._next_status_s = math.inf if settings.status_delay_s > 0 else 0.0
        self._lock = threading.Lock()
        self._tx_lock = threading.Lock()
        self._cmd = np.zeros(n)
        self._cmd_time: dict[str, float] = {name: -math.inf for name, _, _ in self._thruster_msgs.values()}
        self._hb_time = -math.inf
        self.armed = False
        self.leak = False
        self.faults: set[str] = set()
        self.muted = False  # True: the vehicle stops talking (tests of link loss)
        self.command_timed_out = True
        self.heartbeat_lost = True
        self.counts: dict[str, int] = {k: 0 for k in (
            "rx_frames", "rx_thruster", "rx_heartbeat", "rx_arm", "rx_dronecan", "rx_ignored",
            "rx_bad", "rx_stale", "tx_frames", "tx_errors")}
        self._rx_cond = threading.Condition()
        self._notifier: can.Notifier | None = None
        self.on_event: Callable[[str], None] | None = None

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        if self._notifier is None:
            self._notifier = can.Notifier(self.bus, [self._on_frame], timeout=0.1)

    def stop(self) -> None:
        with self._lock:
            self.armed = False
            self._cmd[:] = 0.0
        self.plant.set_commands(np.zeros(self.n_thrusters))
        if self._notifier is not None:
            self._notifier.stop(timeout=1.0)
            self._notifier = None

    # -- state ---------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.plant.time_s

    @property
    def applied_commands(self) -> np.ndarray:
        """What the thrusters are being told now (neutral unless armed and commanded)."""
        return self.plant.commands

    def wait_received(self, total: int, timeout_s: float) -> bool:
        """Block until at least ``total`` frames have been received (lockstep harnesses)."""
        with self._rx_cond:
            return self._rx_cond.wait_for(lambda: self.counts["rx_frames"] >= total, timeout=timeout_s)

    # -- the step --------------------------------------------------------------------------
    def step(self, dt_s: float) -> None:
        """Apply the commands (or neutral), advance the physics, emit what became due."""
        t = self.plant.time_s
        s = self.settings
        with self._lock:
            self.command_timed_out = any(t - c > s.command_timeout_s for c in self._cmd_time.values())
            self.heartbeat_lost = t - self._hb_time > s.heartbeat_timeout_s
            if self.armed and self.heartbeat_lost:
                self.armed = False
                self._emit_event("station heartbeat lost: disarmed")
            drive = self.armed and not self.command_timed_out
            commands = self._cmd.copy() if drive else np.zeros(self.n_thrusters)
        self.plant.set_commands(commands)
        self.plant.step(dt_s)
        frames = [f for sample in self.plant.poll_sensors() for f in self._sensors.frames(sample)]
        if math.isinf(self._next_status_s) and self.counts["rx_frames"] > 0:
            self._next_status_s = self.plant.time_s + s.status_delay_s
        if self.plant.time_s + 1e-9 >= self._next_status_s:
            self._next_status_s = max(self._next_status_s + self._status_period_s, self.plant.time_s)
            frames.append(self._status_frame())
        for frame in frames:
            self._send(frame)

    def _status_frame(self) -> can.Message:
        current_a = self.settings.amps_per_newton * float(np.sum(np.abs(self.plant.thrust_n)))
        values = {
            "Armed": float(self.armed),
            "Leak": float(self.leak),
            "CommandTimeout": float(self.command_timed_out),
            "HeartbeatLost": float(self.heartbeat_lost),
            "BatteryVoltage": self.settings.battery_v - self.settings.battery_resistance_ohm * current_a,
            "BatteryCurrent": current_a,
        }
        values.update({f: float(f in self.faults) for f in FAULTS})
        return self._sensors.status(values)

    def send_error_frame(self, error_class: int) -> None:
        """Put a SocketCAN-style error frame on the bus (e.g. 0x40 bus-off), for tests."""
        self._send(can.Message(arbitration_id=error_class, is_error_frame=True, data=bytes(8)), force=True)

    def _send(self, frame: can.Message, force: bool = False) -> None:
        if self.muted and not force:
            return
        try:
            self.bus.send(frame, timeout=0.05)
            key = "tx_frames"
        except (can.CanError, OSError):
            key = "tx_errors"
        with self._tx_lock:  # the step thread and the receive thread (acks) both send
            self.counts[key] += 1

    # -- received frames (Notifier thread) ---------------------------------------------------
    def _on_frame(self, msg: can.Message) -> None:
        try:
            self._handle(msg)
        finally:
            with self._rx_cond:
                self.counts["rx_frames"] += 1
                self._rx_cond.notify_all()

    def _handle(self, msg: can.Message) -> None:
        if msg.is_error_frame or msg.is_remote_frame:
            self.counts["rx_ignored"] += 1
            return
        if self._dronecan is not None and msg.is_extended_id:
            cmd = self._dronecan.feed(msg)
            if cmd is not None:
                self.counts["rx_dronecan"] += 1
                with self._lock:
                    self._cmd[:] = cmd
                    t = self.plant.time_s
                    for name in self._cmd_time:
                        self._cmd_time[name] = t
            return
        m = self._messages.get((msg.arbitration_id, bool(msg.is_extended_id)))
        if m is None or m.name not in (*self._cmd_time, p.HEARTBEAT, p.ARM_REQUEST):
            self.counts["rx_ignored"] += 1
            return
        if len(msg.data) != m.length:
            self.counts["rx_bad"] += 1
            return
        try:
            # decode_choices=False: every value is a number (cantools types it as a choice name too)
            values = cast("dict[str, float]", m.decode(bytes(msg.data), decode_choices=False))
        except Exception:  # cantools raises several types
            self.counts["rx_bad"] += 1
            return
        counter = self._counters.get(m.name)
        if counter is not None and not counter.accept(values[p.COUNTER]):
            self.counts["rx_stale"] += 1
            return
        if m.name == p.HEARTBEAT:
            self.counts["rx_heartbeat"] += 1
            with self._lock:
                self._hb_time = self.plant.time_s
                self.heartbeat_lost = False
        elif m.name == p.ARM_REQUEST:
            self.counts["rx_arm"] += 1
            self._arm_request(bool(values["Request"]), int(values["Token"]))
        elif self._dronecan is not None:
            self.counts["rx_ignored"] += 1  # DBC setpoints while the ESCs listen to DroneCAN
        else:
            self.counts["rx_thruster"] += 1
            name, index, signals = self._thruster_msgs[(msg.arbitration_id, False)]
            with self._lock:
                for i, sig in zip(index, signals):
                    self._cmd[i] = float(values[sig])
                self._cmd_time[name] = self.plant.time_s

    def _arm_request(self, arm: bool, token: int) -> None:
        with self._lock:
            if not arm:
                self.armed, result = False, "ACCEPTED"
            elif self.leak:
                result = "REJECTED_LEAK"
            elif self.faults:
                result = "REJECTED_FAULT"
            elif self.plant.time_s - self._hb_time > self.settings.heartbeat_timeout_s:
                result = "REJECTED_NO_HEARTBEAT"
            else:
                if not self.armed:
                    self._cmd[:] = 0.0
                self.armed, result = True, "ACCEPTED"
            armed = self.armed
        self._emit_event(f"{'arm' if arm else 'disarm'} request {token}: {result}")
        self._send(self._ack.encode({"Armed": float(armed), "Result": float(p.ACK_RESULTS.index(result)),
                                     "Token": float(token)}))

    def _emit_event(self, text: str) -> None:
        if self.on_event is not None:
            self.on_event(text)
