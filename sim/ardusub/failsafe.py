"""ArduSub's ground-station heartbeat and pilot-input failsafes (ArduSub/failsafe.cpp).

Times are the vehicle's own clock in seconds. The logic follows ``failsafe_gcs_check`` and
``failsafe_pilot_input_check``:

- GCS: never triggers before a heartbeat from SYSID_MYGCS was seen; after FS_GCS_TIMEOUT
  without one it warns (every 30 s) and, if armed, acts once: disarm (2), depth hold (3) or
  surface (4). A fresh heartbeat clears it.
- Pilot input: FS_PILOT_TIMEOUT after the last MANUAL_CONTROL or RC_CHANNELS_OVERRIDE it
  sends "Lost manual control", sets the controls to neutral and (2) disarms, once per loss.
  Like the firmware, the clock of "last input" starts at boot, so a vehicle that never hears
  a pilot reports the loss once, FS_PILOT_TIMEOUT after boot.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

FS_GCS_DISABLED, FS_GCS_WARN, FS_GCS_DISARM, FS_GCS_HOLD, FS_GCS_SURFACE = range(5)
FS_PILOT_DISABLED, FS_PILOT_WARN, FS_PILOT_DISARM = range(3)

SEVERITY_CRITICAL = 2
SEVERITY_WARNING = 4
SEVERITY_INFO = 6

GCS_WARN_PERIOD_S = 30.0


class Action(str, Enum):
    WARN = "warn"
    NEUTRAL = "neutral"
    DISARM = "disarm"
    DEPTH_HOLD = "depth_hold"
    SURFACE = "surface"


@dataclass(frozen=True, slots=True)
class FailsafeSettings:
    """FS_GCS_ENABLE (0 off, 1 warn, 2 disarm, 3 depth hold, 4 surface), FS_GCS_TIMEOUT (s),
    FS_PILOT_INPUT (0 off, 1 warn, 2 disarm), FS_PILOT_TIMEOUT (s, 0.1..3.0 in ArduSub)."""

    gcs_enable: int = FS_GCS_DISARM
    gcs_timeout_s: float = 5.0
    pilot_input: int = FS_PILOT_DISARM
    pilot_timeout_s: float = 3.0

    def __post_init__(self) -> None:
        if self.gcs_enable not in range(5):
            raise ValueError(f"FS_GCS_ENABLE = {self.gcs_enable}: expected 0..4")
        if self.pilot_input not in range(3):
            raise ValueError(f"FS_PILOT_INPUT = {self.pilot_input}: expected 0..2")
        if not self.gcs_timeout_s > 0:
            raise ValueError(f"FS_GCS_TIMEOUT = {self.gcs_timeout_s}: expected > 0 s")
        if not self.pilot_timeout_s > 0:
            raise ValueError(f"FS_PILOT_TIMEOUT = {self.pilot_timeout_s}: expected > 0 s")


@dataclass(frozen=True, slots=True)
class FailsafeEvent:
    """What the vehicle must do now, and the STATUSTEXT it sends about it ("" for none: the
    disarm itself announces "Disarming motors", as in the firmware)."""

    action: Action
    severity: int
    text: str


class Failsafes:
    """Failsafe state of one vehicle; feed it heartbeats and pilot input, ask it each tick."""

    def __init__(self, settings: FailsafeSettings, *, boot_time_s: float = 0.0) -> None:
        self.settings = settings
        self._gcs_last_s: float | None = None
        self._gcs_warned_s: float | None = None
        self._pilot_last_s = boot_time_s
        self.gcs_active = False
        self.pilot_active = False

    @property
    def any_active(self) -> bool:
        return self.gcs_active or self.pilot_active

    def gcs_heartbeat(self, time_s: float) -> None:
        self._gcs_last_s = time_s

    def pilot_input(self, time_s: float) -> None:
        self._pilot_last_s = time_s

    def update(self, time_s: float, armed: bool) -> list[FailsafeEvent]:
        """Check both failsafes at ``time_s``; returns the actions to take now (often none)."""
        return self._check_gcs(time_s, armed) + self._check_pilot(time_s)

    def _check_gcs(self, time_s: float, armed: bool) -> list[FailsafeEvent]:
        s = self.settings
        if not self.gcs_active and s.gcs_enable == FS_GCS_DISABLED:
            return []
        if self._gcs_last_s is None:
            return []
        if time_s - self._gcs_last_s < s.gcs_timeout_s:
            self.gcs_active = False
            return []
        events = []
        if self._gcs_warned_s is None or time_s - self._gcs_warned_s > GCS_WARN_PERIOD_S:
            self._gcs_warned_s = time_s
            events.append(FailsafeEvent(Action.WARN, SEVERITY_WARNING, "MYGCS: heartbeat lost"))
        if self.gcs_active or not armed:
            return events
        self.gcs_active = True
        action = {
            FS_GCS_DISARM: Action.DISARM,
            FS_GCS_HOLD: Action.DEPTH_HOLD,
            FS_GCS_SURFACE: Action.SURFACE,
        }.get(s.gcs_enable)
        if action is not None:
            events.append(FailsafeEvent(action, SEVERITY_CRITICAL, ""))
        return events

    def _check_pilot(self, time_s: float) -> list[FailsafeEvent]:
        s = self.settings
        if s.pilot_input == FS_PILOT_DISABLED:
            self.pilot_active = False
            return []
        if time_s < self._pilot_last_s + s.pilot_timeout_s:
            self.pilot_active = False
            return []
        if self.pilot_active:
            return []
        self.pilot_active = True
        events = [FailsafeEvent(Action.NEUTRAL, SEVERITY_CRITICAL, "Lost manual control")]
        if s.pilot_input == FS_PILOT_DISARM:
            events.append(FailsafeEvent(Action.DISARM, SEVERITY_CRITICAL, ""))
        return events
