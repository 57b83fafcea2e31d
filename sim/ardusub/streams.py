"""Telemetry stream scheduling with ArduSub's default rates and SET_MESSAGE_INTERVAL semantics.

Default rates are ArduSub's SRn_* stream-group defaults (ArduPilot
libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp, Sub column): EXTRA1 (ATTITUDE) and EXTRA2
(VFR_HUD) 10 Hz, POSITION (GLOBAL_POSITION_INT, LOCAL_POSITION_NED) and EXTRA3 (BATTERY_STATUS,
SYSTEM_TIME) 3 Hz, EXTENDED_STATUS (SYS_STATUS), RC_CHANNELS (SERVO_OUTPUT_RAW, RC_CHANNELS) and
RAW_SENSORS (SCALED_PRESSURE, SCALED_PRESSURE2) 2 Hz. HEARTBEAT is always 1 Hz.

MAV_CMD_SET_MESSAGE_INTERVAL: interval > 0 us sets that message's period, 0 restores the
default, -1 stops it. Rates are capped at the vehicle's loop rate.
"""

from __future__ import annotations

from collections.abc import Mapping

from drivers.mavlink.wire import mavlink

HEARTBEAT_PERIOD_S = 1.0

DEFAULT_RATES_HZ: dict[int, float] = {
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: 10.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 3.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 3.0,
    mavlink.MAVLINK_MSG_ID_BATTERY_STATUS: 3.0,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 3.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 2.0,
    mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 2.0,
    mavlink.MAVLINK_MSG_ID_RC_CHANNELS: 2.0,
    mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE: 2.0,
    mavlink.MAVLINK_MSG_ID_SCALED_PRESSURE2: 2.0,
}

# Streamable on request only (default 0 Hz): the DVL's velocity as the DVL extension feeds it.
ON_REQUEST: frozenset[int] = frozenset({mavlink.MAVLINK_MSG_ID_VISION_SPEED_ESTIMATE})


class StreamScheduler:
    """Which telemetry messages are due at a given vehicle time."""

    def __init__(
        self,
        *,
        defaults_hz: Mapping[int, float] = DEFAULT_RATES_HZ,
        max_rate_hz: float = 100.0,
        start_s: float = 0.0,
    ) -> None:
        self._defaults = dict(defaults_hz)
        self._max_rate_hz = max_rate_hz
        self._period_s: dict[int, float] = {}
        self._next_s: dict[int, float] = {}
        for msg_id, rate in self._defaults.items():
            self._set_rate(msg_id, rate, start_s)

    @property
    def streamable(self) -> frozenset[int]:
        return frozenset(self._defaults) | ON_REQUEST

    def rate_hz(self, msg_id: int) -> float:
        period = self._period_s.get(msg_id)
        return 0.0 if period is None else 1.0 / period

    def set_interval(self, msg_id: int, interval_us: float, now_s: float) -> bool:
        """Apply a SET_MESSAGE_INTERVAL request; False if this vehicle cannot send that message."""
        if msg_id not in self.streamable:
            return False
        if interval_us < 0:
            self._set_rate(msg_id, 0.0, now_s)
        elif interval_us == 0:
            self._set_rate(msg_id, self._defaults.get(msg_id, 0.0), now_s)
        else:
            self._set_rate(msg_id, 1e6 / interval_us, now_s)
        return True

    def _set_rate(self, msg_id: int, rate_hz: float, now_s: float) -> None:
        if rate_hz <= 0:
            self._period_s.pop(msg_id, None)
            self._next_s.pop(msg_id, None)
            return
        period = 1.0 / min(rate_hz, self._max_rate_hz)
        self._period_s[msg_id] = period
        self._next_s[msg_id] = now_s + period

    def due(self, now_s: float) -> list[int]:
        """Message ids due at ``now_s``; each is scheduled one period on (catching up at most once)."""
        out = []
        for msg_id, next_s in self._next_s.items():
            if now_s + 1e-9 >= next_s:
                out.append(msg_id)
                period = self._period_s[msg_id]
                following = next_s + period
                self._next_s[msg_id] = following if following > now_s else now_s + period
        return out
