"""A simulated vehicle behind an ArduSub-like MAVLink endpoint, in virtual time.

:class:`ArduSubVehicle` owns no socket and no clock: the caller hands it datagrams
(:meth:`receive`), advances it one autopilot loop at a time (:meth:`step`) and collects the
frames it sends (:meth:`take_outgoing`). :mod:`sim.ardusub.runner` puts it on a UDP socket at
wall-clock pace; tests drive it faster than real time.

What it does, as ArduSub does (reference/ardusub-mavlink.md): system id 1, MAV_TYPE_SUBMARINE,
autopilot ARDUPILOTMEGA, HEARTBEAT at 1 Hz with custom_mode = mode number; the default streams
of :mod:`sim.ardusub.streams`; COMMAND_LONG/COMMAND_INT ARM_DISARM (400), DO_SET_MODE (176),
SET_MESSAGE_INTERVAL (511) and REQUEST_MESSAGE (512), each answered with COMMAND_ACK (other
commands: UNSUPPORTED); PARAM_REQUEST_READ (by name or index) and PARAM_REQUEST_LIST answered
with PARAM_VALUE (:mod:`sim.ardusub.parameters`); the legacy SET_MODE message (ACKed with command = 11, as ArduPilot
does); MANUAL_CONTROL and RC_CHANNELS_OVERRIDE, only from SYSID_MYGCS and only when addressed
to this system; TIMESYNC answered; STATUSTEXT on arm, disarm and failsafe. Commands are taken
from any system id (ArduSub does not filter COMMAND_LONG by sender).

The plant must push as ArduSub's frame says (build it with
:func:`sim.ardusub.frame_plant.build_plant`): the thrusters follow the factor table times the
vehicle's own MOT_n_DIRECTION, never the station's vehicle file.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable

import numpy as np

from drivers.mavlink.wire import WireCodec, mavlink
from sim.ardusub import telemetry
from sim.ardusub.estimate import Estimates
from sim.ardusub.failsafe import SEVERITY_INFO, Action, Failsafes
from sim.ardusub.frame_plant import follows_frame
from sim.ardusub.mixer import PWM_TRIM_US, PilotAxes, factor_table, manual_control_to_rc, mix, output_to_pwm
from sim.ardusub.modes import ALT_HOLD, MANUAL, MODE_NAMES, ModeController, NavState
from sim.ardusub.outputs import ServoOutputs
from sim.ardusub.parameters import parameter_table
from sim.ardusub.rc import RcInputs
from sim.ardusub.settings import N_RC_CHANNELS, N_SERVOS, ArduSubSettings
from sim.ardusub.streams import StreamScheduler
from sim.vehicle import SimVehicle


class ArduSubVehicle:
    """ArduSub-like autopilot around one :class:`sim.vehicle.SimVehicle`."""

    def __init__(
        self,
        plant: SimVehicle,
        settings: ArduSubSettings | None = None,
        *,
        signing_key: bytes | None = None,
        unix_time: Callable[[], float] = time.time,
    ) -> None:
        self.plant = plant
        self.settings = s = settings or ArduSubSettings()
        if not follows_frame(plant.params, s.frame_config, s.resolved_motor_directions()):
            raise ValueError(
                f"the plant's thrusters of {plant.params.name!r} do not push as FRAME_CONFIG {s.frame_config} times "
                "MOT_n_DIRECTION says: build it with sim.ardusub.frame_plant.build_plant"
            )
        self.parameters = parameter_table(s)
        self.codec = WireCodec(s.system_id, s.component_id, signing_key=signing_key, unix_time=unix_time)
        self.dt_s = 1.0 / s.loop_rate_hz
        self._factors = factor_table(s.frame_config)
        self.outputs = ServoOutputs(s, self._factors, plant.params)
        self.streams = StreamScheduler(max_rate_hz=s.loop_rate_hz, start_s=plant.time_s)
        self.failsafes = Failsafes(s.failsafe, boot_time_s=plant.time_s)
        self.modes = ModeController(s.gains)
        self.armed = False
        self.mode = MANUAL
        self.counters: Counter[str] = Counter()
        self.statustexts: list[tuple[float, int, str]] = []
        self.rc = RcInputs(s.rc_override_time_s)
        self._outbox: list[bytes] = []
        self._servo_us = (0,) * N_SERVOS
        self._rc_us: tuple[int, ...] = (0,) * N_RC_CHANNELS
        self._throttle = 0.0
        self.estimates = Estimates(plant, full_v=s.battery_full_v, capacity_mah=s.battery_capacity_mah)
        self._next_heartbeat_s = plant.time_s
        self._next_timesync_s = plant.time_s + s.timesync_period_s
        self._sent_dvl_time_s = -math.inf

    @property
    def motor_directions(self) -> tuple[int, ...]:
        """MOT_n_DIRECTION in use (given, else +1)."""
        return tuple(int(d) for d in self.outputs.directions)

    @property
    def time_s(self) -> float:
        return self.plant.time_s

    @property
    def mode_name(self) -> str:
        return MODE_NAMES.get(self.mode, f"MODE({self.mode})")

    @property
    def servo_us(self) -> tuple[int, ...]:
        return self._servo_us

    # -- receiving -----------------------------------------------------------------------
    def receive(self, datagram: bytes) -> bool:
        """Handle one datagram; True if it held a valid frame from the ground station."""
        result = self.codec.decode(datagram)
        for reason, count in result.errors.items():
            self.counters[f"rx_{reason}"] += count
        from_gcs = False
        gcs = self.settings.gcs_system_id
        for msg in result.messages:
            self.counters["rx_frames"] += 1
            sysid = msg.get_srcSystem()
            if sysid == gcs:
                from_gcs = True
            else:
                self.counters["rx_other_system"] += 1
            self._dispatch(msg, sysid == gcs)
        return from_gcs

    def _dispatch(self, msg: mavlink.MAVLink_message, from_gcs: bool) -> None:
        t = self.time_s
        mtype = msg.get_type()
        own = self.settings.system_id
        if mtype == "HEARTBEAT":
            if from_gcs:
                self.failsafes.gcs_heartbeat(t)
        elif mtype == "MANUAL_CONTROL":
            if from_gcs and msg.target == own:
                rc = manual_control_to_rc(
                    msg.x, msg.y, msg.z, msg.r, gain=self.settings.pilot_gain, throttle_gain=self.settings.throttle_gain
                )
                self.rc.set_many(rc, t)
                self.failsafes.pilot_input(t)
            else:
                self.counters["rx_control_refused"] += 1
        elif mtype == "RC_CHANNELS_OVERRIDE":
            if from_gcs and msg.target_system == own:
                self.rc.apply_override(tuple(getattr(msg, f"chan{c}_raw") for c in range(1, N_RC_CHANNELS + 1)), t)
                self.failsafes.pilot_input(t)
            else:
                self.counters["rx_control_refused"] += 1
        elif mtype in ("COMMAND_LONG", "COMMAND_INT"):
            if msg.target_system in (own, 0):
                self._command(msg)
        elif mtype == "SET_MODE":
            if msg.target_system == own:
                ok = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and self._set_mode(msg.custom_mode)
                result = mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED
                self._ack(mavlink.MAVLINK_MSG_ID_SET_MODE, result, msg)
        elif mtype == "PARAM_REQUEST_READ":
            if msg.target_system == own:
                self._param_read(msg)
        elif mtype == "PARAM_REQUEST_LIST":
            if msg.target_system == own:
                for index in range(len(self.parameters)):
                    self._param_value(index)
        elif mtype == "TIMESYNC":
            if msg.tc1 == 0:
                self._send(self.codec.mav.timesync_encode(int(t * 1e9), msg.ts1))

    # -- parameters ----------------------------------------------------------------------
    def _param_read(self, msg: mavlink.MAVLink_message) -> None:
        names = list(self.parameters)
        if msg.param_index >= 0:
            if msg.param_index < len(names):
                self._param_value(int(msg.param_index))
            return
        raw = msg.param_id
        name = (raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)).split("\x00", 1)[0]
        if name in self.parameters:
            self._param_value(names.index(name))
        else:
            self.counters["param_unknown"] += 1  # ArduPilot does not answer an unknown name

    def _param_value(self, index: int) -> None:
        name = list(self.parameters)[index]
        value, ptype = self.parameters[name]
        self._send(self.codec.mav.param_value_encode(name.encode(), value, ptype, len(self.parameters), index))

    # -- commands ------------------------------------------------------------------------
    def _command(self, msg: mavlink.MAVLink_message) -> None:
        cmd = msg.command
        m = mavlink
        if cmd == m.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1.0:
                self._arm()
            elif msg.param1 == 0.0:
                self._disarm()
            else:
                self._ack(cmd, m.MAV_RESULT_DENIED, msg)
                return
            self._ack(cmd, m.MAV_RESULT_ACCEPTED, msg)
        elif cmd == m.MAV_CMD_DO_SET_MODE:
            ok = bool(int(msg.param1) & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and self._set_mode(int(msg.param2))
            self._ack(cmd, m.MAV_RESULT_ACCEPTED if ok else m.MAV_RESULT_FAILED, msg)
        elif cmd == m.MAV_CMD_SET_MESSAGE_INTERVAL:
            ok = self.streams.set_interval(int(msg.param1), float(msg.param2), self.time_s)
            self._ack(cmd, m.MAV_RESULT_ACCEPTED if ok else m.MAV_RESULT_DENIED, msg)
        elif cmd == m.MAV_CMD_REQUEST_MESSAGE:
            reply = telemetry.encode(self.codec.mav, int(msg.param1), self._snapshot())
            self._ack(cmd, m.MAV_RESULT_ACCEPTED if reply is not None else m.MAV_RESULT_DENIED, msg)
            if reply is not None:
                self._send(reply)
        else:
            self._ack(cmd, m.MAV_RESULT_UNSUPPORTED, msg)

    def _ack(self, command: int, result: int, msg: mavlink.MAVLink_message) -> None:
        self._send(
            self.codec.mav.command_ack_encode(command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent())
        )

    def _arm(self) -> None:
        if not self.armed:
            self.armed = True
            self.modes.reset(self._nav())
            self._text(SEVERITY_INFO, "Arming motors")

    def _disarm(self) -> None:
        if self.armed:
            self.armed = False
            self._text(SEVERITY_INFO, "Disarming motors")

    def _set_mode(self, mode: int) -> bool:
        if mode not in MODE_NAMES:
            return False
        if mode != self.mode:
            self.mode = mode
            self.modes.reset(self._nav())
            self._send(telemetry.heartbeat(self.codec.mav, self._snapshot()))  # as ArduPilot does on a mode change
        return True

    # -- the autopilot loop --------------------------------------------------------------
    def step(self) -> None:
        """One autopilot loop: failsafes, modes, mixer, outputs, physics, sensors, telemetry."""
        t = self.time_s
        for event in self.failsafes.update(t, self.armed):
            if event.text:
                self._text(event.severity, event.text)
            if event.action == Action.NEUTRAL:
                self.rc.neutral(t)
            elif event.action == Action.DISARM or event.action == Action.SURFACE:
                self._disarm()  # SURFACE mode is not simulated: ArduSub disarms when it cannot enter it
            elif event.action == Action.DEPTH_HOLD:
                self._set_mode(ALT_HOLD)
        rc = self._rc_us = self.rc.channels(t)
        sticks = {ch: (rc[ch - 1] or PWM_TRIM_US) for ch in range(1, 7)}
        if self.armed:
            axes = self.modes.update(self.mode, sticks, self._nav(), t, self.dt_s)
            motor_us = output_to_pwm(mix(self._factors, axes, self.outputs.directions))
        else:
            axes = PilotAxes()
            motor_us = np.full(len(self._factors), PWM_TRIM_US)
        self._throttle = axes.throttle
        self._servo_us = self.outputs.servo_us(motor_us, rc)
        self.plant.set_commands(self.outputs.thruster_commands(self._servo_us))
        self.plant.step(self.dt_s)
        self.estimates.take_samples()
        self.estimates.battery(self.dt_s)
        self._telemetry()

    def _nav(self) -> NavState:
        return self.estimates.nav()

    def _snapshot(self) -> telemetry.Snapshot:
        s = self.settings
        est = self.estimates
        nav = est.nav()
        t = self.time_s
        aided = est.aided(t)
        velocity, position = aided if aided is not None else (None, None)
        return telemetry.Snapshot(
            time_s=t,
            armed=self.armed,
            mode=self.mode,
            system_status=self._system_status(),
            nav=nav,
            velocity_ned_m_s=velocity,
            position_ne_m=position,
            servo_us=self._servo_us,
            rc_us=self._rc_us,
            throttle_pct=int(round(50 + 50 * self._throttle)),
            battery_v=est.battery_v,
            battery_a=est.battery_a,
            battery_remaining_pct=est.battery_remaining_pct,
            consumed_mah=est.consumed_mah,
            pressure_pa=telemetry.pressure_pa(nav.depth_m, s.surface_pressure_pa, s.fluid_density_kg_m3),
            temperature_c=s.water_temperature_c,
        )

    def _system_status(self) -> int:
        if self.failsafes.any_active:
            return mavlink.MAV_STATE_CRITICAL
        return mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY

    def _telemetry(self) -> None:
        t = self.time_s
        mav = self.codec.mav
        due = self.streams.due(t)
        send_heartbeat = t + 1e-9 >= self._next_heartbeat_s
        if not due and not send_heartbeat and t < self._next_timesync_s:
            return
        snap = self._snapshot()
        if send_heartbeat:
            period = self.settings.heartbeat_period_s
            self._next_heartbeat_s += period
            if self._next_heartbeat_s <= t:
                self._next_heartbeat_s = t + period
            self._send(telemetry.heartbeat(mav, snap))
        if t >= self._next_timesync_s:
            self._next_timesync_s = t + self.settings.timesync_period_s
            self._send(mav.timesync_encode(0, int(t * 1e9)))
        for msg_id in due:
            if msg_id == mavlink.MAVLINK_MSG_ID_VISION_SPEED_ESTIMATE:
                dvl = self.estimates.dvl
                if dvl is None or dvl.time_s <= self._sent_dvl_time_s:
                    continue
                self._sent_dvl_time_s = dvl.time_s
            msg = telemetry.encode(mav, msg_id, snap)
            if msg is not None:
                self._send(msg)

    # -- sending -------------------------------------------------------------------------
    def _text(self, severity: int, text: str) -> None:
        self.statustexts.append((self.time_s, severity, text))
        self._send(telemetry.statustext(self.codec.mav, severity, text))

    def _send(self, msg: mavlink.MAVLink_message) -> None:
        self._outbox.append(self.codec.encode(msg))
        self.counters["tx_frames"] += 1

    def take_outgoing(self) -> list[bytes]:
        """Frames produced since the last call, oldest first (one frame per datagram)."""
        out, self._outbox = self._outbox, []
        return out

