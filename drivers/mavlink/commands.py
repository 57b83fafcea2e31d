"""Commands that must be acknowledged: COMMAND_LONG with COMMAND_ACK, retries and timeouts.

Arming and disarming take effect with the vehicle's COMMAND_ACK: ArduSub acknowledges only
after it armed (SITL about 20 ms after the command), while its HEARTBEAT comes at 1 Hz, so the
accepted ACK itself marks the vehicle armed (or disarmed) in the store and thrust may follow at
once; the next heartbeat then confirms it, and one that says otherwise is the driver's
``vehicle_disarmed`` fault. Mode changes are confirmed twice: the ACK must say ACCEPTED and the
heartbeat must show the new mode. Every failure is a :class:`drivers.messages.DriverError`
that says what was asked, what came back and what to check.
"""

from __future__ import annotations

from collections.abc import Callable

from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.store import VehicleStatus
from drivers.mavlink.telemetry import MODE_NUMBERS
from drivers.mavlink.wire import mavlink
from drivers.messages import DriverError

ARM_DISARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
DO_SET_MODE = mavlink.MAV_CMD_DO_SET_MODE
SET_MESSAGE_INTERVAL = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL


def command_name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"command {command}"


def result_name(result: int) -> str:
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return f"{entry.name} ({result})" if entry is not None else f"result {result}"


class CommandClient:
    """Sends commands to the vehicle system and waits for their acknowledgement.

    ``link_lost()`` (optional) ends every wait early: once the link is declared lost no ACK is
    coming, and a station that waits inside its tick should not wait for nothing.
    """

    def __init__(self, link: MavlinkLink, *, link_lost: Callable[[], bool] | None = None) -> None:
        self.link = link
        self._link_lost = link_lost
        s = link.settings
        self.timeout_s = s.command_timeout_s
        self.retries = s.command_retries
        self.state_timeout_s = s.state_timeout_s

    def command_long(self, command: int, *params: float) -> int:
        """Send ``command`` until acknowledged; returns the MAV_RESULT. DriverError when no
        COMMAND_ACK arrives after all attempts."""
        s = self.link.settings
        padded = (list(params) + [0.0] * 7)[:7]
        store = self.link.store
        for attempt in range(self.retries):
            since = store.ack_count()
            msg = self.link.codec.mav.command_long_encode(
                s.target_system, s.target_component, command, attempt, *padded
            )
            self.link.send(msg)
            ack = store.wait_ack(command, since, self.timeout_s, self._link_lost)
            if ack is not None:
                return ack.result
            if self._link_lost is not None and self._link_lost():
                raise DriverError(
                    f"no COMMAND_ACK for {command_name(command)}: the link to system {s.target_system} is lost "
                    f"(nothing received for over {s.link_timeout_s:g} s)"
                )
        raise DriverError(
            f"no COMMAND_ACK for {command_name(command)} from system {s.target_system} on {s.connection} "
            f"after {self.retries} attempts of {self.timeout_s:.1f} s: is the vehicle connected and is "
            f"its MAV_GCS_SYSID (older firmware: SYSID_MYGCS) {s.system_id}?"
        )

    def require_accepted(self, command: int, what: str, *params: float) -> None:
        result = self.command_long(command, *params)
        if result != mavlink.MAV_RESULT_ACCEPTED:
            raise DriverError(f"{what} refused by the vehicle: COMMAND_ACK {result_name(result)}")

    def set_message_interval(self, msg_id: int, rate_hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL (param1 message id, param2 interval in us), ACK checked."""
        name = mavlink.mavlink_map[msg_id].msgname if msg_id in mavlink.mavlink_map else str(msg_id)
        self.require_accepted(SET_MESSAGE_INTERVAL, f"{name} at {rate_hz:g} Hz", msg_id, 1e6 / rate_hz)

    def request_message_interval(self, msg_id: int, rate_hz: float) -> None:
        """The same request without waiting (used to re-request a slow stream)."""
        self.send_once(SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate_hz)

    def send_once(self, command: int, *params: float) -> None:
        """Send a COMMAND_LONG without waiting for its acknowledgement."""
        s = self.link.settings
        padded = (list(params) + [0.0] * 7)[:7]
        self.link.send(self.link.codec.mav.command_long_encode(s.target_system, s.target_component, command, 0, *padded))

    def arm(self) -> None:
        """Arm; returns as soon as the vehicle's COMMAND_ACK says ACCEPTED (the store then shows it armed)."""
        self.require_accepted(ARM_DISARM, "arming", 1.0)
        self.link.store.set_armed_by_ack(True)

    def disarm(self) -> None:
        self.require_accepted(ARM_DISARM, "disarming", 0.0)
        self.link.store.set_armed_by_ack(False)

    def set_mode(self, name: str) -> None:
        """MAV_CMD_DO_SET_MODE (param1 CUSTOM_MODE_ENABLED, param2 ArduSub mode number), then the
        heartbeat's custom_mode must show it."""
        number = MODE_NUMBERS[name]
        self.require_accepted(DO_SET_MODE, f"mode {name}", mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        self._await(lambda st: st.custom_mode == number, f"mode {name} acknowledged but the heartbeat does not show it")

    def _await(self, predicate: Callable[[VehicleStatus], bool], failure: str) -> None:
        if not self.link.store.wait_for(predicate, self.state_timeout_s, self._link_lost):
            status: VehicleStatus = self.link.store.status()
            raise DriverError(
                f"{failure} after {self.state_timeout_s:.1f} s (last heartbeat: armed={status.armed}, "
                f"mode={status.mode or 'none'})"
            )
