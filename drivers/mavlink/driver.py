"""MAVLink driver: a real ArduSub ROV (or the simulated one) behind the station's Driver protocol.

Lifecycle: ``open()`` binds the socket, starts the receive and ground-station threads, waits for
the vehicle's heartbeat, requests the configured message rates (each COMMAND_ACK checked) and
sets the configured mode; it also starts reading, in the background, the vehicle parameters
that say which way each ESC pushes (:mod:`drivers.mavlink.vehicle_check`). ``read()`` returns
the latest values; ``write()`` is called every tick and always sends (neutral unless armed), so
ArduSub's RC override timeout and pilot-input failsafe never lapse while the station runs.
``arm()``/``disarm()`` return with the vehicle's accepted COMMAND_ACK (thrust may follow at
the next write; the heartbeat confirms it within a second, else it is a ``vehicle_disarmed``
fault). ``close()`` sends neutral, disarms if this driver armed the vehicle, and stops the
threads.

``health().arm_blockers`` names every reason arming must be refused: in passthrough, vehicle
parameters not read yet or contradicting the vehicle file's thruster directions, ``reversed``
flags or ``thruster_channels`` (with the corrected ``reversed`` line); with MANUAL_CONTROL, a
motor servo the mixer does not reach.

Thrust is refused (neutral sent) unless the station armed through this driver *and* the
vehicle says armed (its accepted COMMAND_ACK, then its heartbeat): in passthrough the autopilot
forwards the RC channels to the ESCs even when disarmed, so this gate is the only one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

from drivers.base import DriverBase
from drivers.mavlink.commands import ARM_DISARM, CommandClient
from drivers.mavlink.health import build_health, rates_text
from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.output import (
    MANUAL_NEUTRAL,
    FullScaleWrench,
    ManualControlScaler,
    derived_full_scale,
    neutral_rc_override,
    rc_override_channels,
)
from drivers.mavlink.params import ParamFetch, ParamState
from drivers.mavlink.service import GcsService
from drivers.mavlink.settings import MavlinkSettings
from drivers.mavlink.signing import load_signing_key
from drivers.mavlink.store import VehicleStatus
from drivers.mavlink.vehicle_check import PARAM_NAMES, VehicleCheck, check_manual_control, check_passthrough
from drivers.messages import DriverError, Health, Measurement, ThrusterCommands
from vehicle.params import VehicleParams

CLOSE_NEUTRAL_REPEATS = 3
RATES_REFRESH_S = 0.5  # health() recomputes the message rates at most this often


class MavlinkDriver(DriverBase):
    """ArduSub over MAVLink 2 on UDP. See the module docstring and the README (In the pool)."""

    Settings = MavlinkSettings

    def __init__(
        self,
        settings: Mapping[str, object] | MavlinkSettings | None = None,
        *,
        vehicle: VehicleParams,
        now: Callable[[], float],
    ) -> None:
        if isinstance(settings, MavlinkSettings):
            self.settings = settings
        else:
            self.settings = MavlinkSettings.model_validate(dict(settings or {}))
        s = self.settings
        self.vehicle = vehicle
        self.n_thrusters = vehicle.n_thrusters
        self._now = now
        if s.output == "passthrough":
            assert s.thruster_channels is not None
            if len(s.thruster_channels) != self.n_thrusters:
                raise ValueError(
                    f"driver.thruster_channels = {list(s.thruster_channels)}: expected {self.n_thrusters} "
                    f"channels, one per thruster of vehicle {vehicle.name!r}"
                )
        derived = derived_full_scale(vehicle, s.pilot_gain)
        fs = s.full_scale
        self.full_scale = FullScaleWrench(
            surge_n=fs.surge_n or derived.surge_n,
            sway_n=fs.sway_n or derived.sway_n,
            heave_n=fs.heave_n or derived.heave_n,
            yaw_n_m=fs.yaw_n_m or derived.yaw_n_m,
        )
        self._scaler = ManualControlScaler(
            self.full_scale, shaping=s.manual_control_shaping, vehicle=vehicle, pilot_gain=s.pilot_gain
        )
        key = load_signing_key(s.signing_key_file) if s.signing_key_file else None
        self.link = MavlinkLink(s, now=now, signing_key=key)
        self.commands = CommandClient(self.link, link_lost=lambda: self._open and not self._link_alive())
        self.params = ParamFetch(self.link, PARAM_NAMES, timeout_s=s.param_timeout_s, retries=s.param_retries)
        self.service = GcsService(self.link, self.commands, now=now, params=self.params)
        self._blockers_key: tuple[int, int, bool] | None = None
        self._blockers: tuple[str, ...] = ()
        self.armed = False
        self._open = False
        self.writes = 0
        self._rates_seen: dict[str, float] | None = None
        self._rates_text = ""

    # -- lifecycle -----------------------------------------------------------------------
    def bind(self) -> tuple[str, int]:
        """Bind the socket without waiting for the vehicle (``open`` does this first); returns
        the local address, useful with an ephemeral port (``udpin:127.0.0.1:0``)."""
        return self.link.bind()

    def open(self) -> None:
        s = self.settings
        if self._open:
            return
        self.link.start()
        self.service.start()
        try:
            if not self.link.endpoint.listens:
                self.service.send_heartbeat()  # a listening vehicle learns our address from it
            if not self.link.store.wait_for(lambda st: not math.isnan(st.heartbeat_time_s), s.connect_timeout_s):
                raise DriverError(
                    f"no HEARTBEAT from system {s.target_system} on {s.connection} within "
                    f"{s.connect_timeout_s:g} s: check the tether, the BlueOS endpoint, the address and "
                    f"(for a listening vehicle) that its MAV_GCS_SYSID (SYSID_MYGCS on older firmware) "
                    f"is {s.system_id}"
                )
            self.params.start()  # answered in the background while the rates are set up
            self.service.wake()
            for msg_id, rate in s.rate_ids().items():
                self.commands.set_message_interval(msg_id, rate)
            self.service.watch_rates()
            if s.mode is not None:
                self.commands.set_mode(s.mode)
        except BaseException:
            self._shutdown()
            raise
        self._open = True

    def close(self) -> None:
        if self._open:
            armed_by_us, self.armed = self.armed, False
            for _ in range(CLOSE_NEUTRAL_REPEATS):
                self._send_neutral()
            if armed_by_us and self.link.store.status().armed and self._link_alive():
                try:
                    self.commands.disarm()
                except DriverError:
                    pass  # the vehicle's own failsafes take over once we stop sending
        self._shutdown()

    def _shutdown(self) -> None:
        self.service.stop()
        self.link.close()
        self._open = False

    # -- the protocol --------------------------------------------------------------------
    def read(self, now_s: float) -> Measurement:
        return self.link.store.measurement()

    def write(self, commands: ThrusterCommands) -> None:
        if len(commands.pwm_us) != self.n_thrusters:
            raise DriverError(f"{len(commands.pwm_us)} thruster commands for {self.n_thrusters} thrusters")
        self.writes += 1
        if not self.thrust_allowed:
            self._send_neutral()
            return
        s = self.settings
        mav = self.link.codec.mav
        if s.output == "passthrough":
            assert s.thruster_channels is not None
            channels = rc_override_channels(commands.pwm_us, s.thruster_channels)
            self.link.send(mav.rc_channels_override_encode(s.target_system, s.target_component, *channels))
        else:
            x, y, z, r = self._scaler.axes(commands.wrench)
            self.link.send(mav.manual_control_encode(s.target_system, x, y, z, r, 0))

    @property
    def thrust_allowed(self) -> bool:
        """Armed by the station through this driver and armed by the vehicle's own account (its
        accepted arming ACK, then every heartbeat)."""
        return self.armed and self.link.store.status().armed

    def _send_neutral(self) -> None:
        s = self.settings
        mav = self.link.codec.mav
        if s.output == "passthrough":
            assert s.thruster_channels is not None
            channels = neutral_rc_override(s.thruster_channels)
            self.link.send(mav.rc_channels_override_encode(s.target_system, s.target_component, *channels))
        else:
            self.link.send(mav.manual_control_encode(s.target_system, *MANUAL_NEUTRAL, 0))

    def arm(self) -> None:
        self._require_open("arm")
        self._send_neutral()
        self.commands.arm()
        self.armed = True

    def disarm(self) -> None:
        self.armed = False
        self._send_neutral()
        if not self._open:
            return
        if not self._link_alive():
            self.commands.send_once(ARM_DISARM, 0.0)  # in case it still hears us
            raise DriverError(
                f"cannot confirm disarming: nothing from the vehicle for over {self.settings.link_timeout_s:g} s "
                "(its GCS and pilot-input failsafes disarm it once our heartbeat and commands stop)"
            )
        self.commands.disarm()

    def _link_alive(self) -> bool:
        last = self.link.store.last_rx_s
        return not math.isnan(last) and self._now() - last <= self.settings.link_timeout_s

    def set_mode(self, name: str) -> None:
        """Switch the vehicle's flight mode (MANUAL, STABILIZE, ALT_HOLD) and confirm it."""
        self._require_open("set the mode")
        self.commands.set_mode(name)

    def health(self, now_s: float) -> Health:
        s = self.settings
        status = self.link.store.status()
        counters = self.link.counter_snapshot()
        counters["rate_rerequests"] = self.service.rerequests
        counters["writes"] = self.writes
        rates = self.link.store.rates_hz(now_s, s.rate_check_period_s, max_age_s=RATES_REFRESH_S)
        if rates is not self._rates_seen:  # a fresh computation: format it once
            self._rates_seen, self._rates_text = rates, rates_text(s.message_rates_hz, rates)
        return build_health(
            settings=s,
            now_s=now_s,
            last_rx_s=self.link.store.last_rx_s,
            status=status,
            counters=counters,
            rates=self._rates_text,
            low=list(self.service.low),
            armed_by_us=self.armed,
            latency_s=self.link.latency_s(),
            arm_blockers=self._arm_blockers(),
        )

    def _arm_blockers(self) -> tuple[str, ...]:
        key = self.params.key()
        if key != self._blockers_key:
            self._blockers_key = key
            state = self.params.state()
            if self.settings.output == "passthrough":
                blocker = state.blocker()
                self._blockers = (blocker,) if blocker else self.vehicle_check(state).blockers()
            else:
                self._blockers = check_manual_control(state.values).blockers()
        return self._blockers

    # -- the vehicle's parameters --------------------------------------------------------
    def param_state(self) -> ParamState:
        """FRAME_CONFIG, MOT_n_DIRECTION and SERVOn_FUNCTION as read so far."""
        return self.params.state()

    def wait_params(self, timeout_s: float) -> ParamState:
        """Wait until those parameters are read or their requests timed out (never call it from
        the tick: the tick reads ``health().arm_blockers``)."""
        return self.params.wait(timeout_s)

    def vehicle_check(self, state: ParamState | None = None) -> VehicleCheck:
        """The vehicle file against the parameters read (passthrough: per thruster; MANUAL_CONTROL:
        that the mixer reaches every motor servo)."""
        values = (state or self.params.state()).values
        if self.settings.output == "passthrough":
            assert self.settings.thruster_channels is not None
            return check_passthrough(self.vehicle, self.settings.thruster_channels, values)
        return check_manual_control(values)

    # -- beyond the protocol -------------------------------------------------------------
    def drain_events(self) -> list[tuple[float, str, str]]:
        """STATUSTEXT received since the last call: (station time s, level, text), the level one
        of fatal, error, warning, info, debug (from MAV_SEVERITY: "Lost manual control" is
        CRITICAL -> error, "MYGCS: heartbeat lost" WARNING -> warning)."""
        return self.link.store.drain_events()

    def status(self) -> VehicleStatus:
        """Armed bit, mode, system status, battery and servo outputs as last reported."""
        return self.link.store.status()

    def message_rates_hz(self, window_s: float = 2.0) -> dict[str, float]:
        return self.link.store.rates_hz(self._now(), window_s)

    def _require_open(self, what: str) -> None:
        if not self._open:
            raise DriverError(f"cannot {what}: the MAVLink driver is not open")

    def __repr__(self) -> str:
        return f"MavlinkDriver({self.settings.connection!r}, output={self.settings.output!r})"

