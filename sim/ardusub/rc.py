"""RC input as the simulated autopilot sees it: RC_CHANNELS_OVERRIDE and MANUAL_CONTROL values
per channel, each valid for RC_OVERRIDE_TIME after it was set (there is no RC receiver, so a
lapsed channel has no signal at all, reported as 0).

RC_CHANNELS_OVERRIDE semantics (MAVLink, ArduPilot RC_Channels::set_override): channels 1-8:
65535 = leave as is, 0 = release; channels 9-18: 0 or 65535 = leave as is, 65534 = release.
"""

from __future__ import annotations

from collections.abc import Mapping

from sim.ardusub.mixer import PWM_TRIM_US
from sim.ardusub.settings import N_RC_CHANNELS

IGNORE_LOW = 65535
IGNORE_HIGH = (0, 65535)
RELEASE_HIGH = 65534


class RcInputs:
    """Overridden RC channels (1-based) with the time each was last set (vehicle seconds)."""

    def __init__(self, override_time_s: float) -> None:
        self.override_time_s = override_time_s
        self._values: dict[int, tuple[int, float]] = {}

    def set_many(self, values: Mapping[int, int], time_s: float) -> None:
        for channel, value in values.items():
            self._values[channel] = (int(value), time_s)

    def apply_override(self, raw: tuple[int, ...], time_s: float) -> None:
        """Take the 18 chanN_raw fields of an RC_CHANNELS_OVERRIDE."""
        for channel, value in enumerate(raw, start=1):
            if channel <= 8:
                if value == IGNORE_LOW:
                    continue
                if value == 0:
                    self._values.pop(channel, None)
                    continue
            else:
                if value in IGNORE_HIGH:
                    continue
                if value == RELEASE_HIGH:
                    self._values.pop(channel, None)
                    continue
            self._values[channel] = (int(value), time_s)

    def neutral(self, time_s: float) -> None:
        """set_neutral_controls(): every channel to trim (1500), as after a pilot-input failsafe."""
        self.set_many({ch: PWM_TRIM_US for ch in range(1, N_RC_CHANNELS + 1)}, time_s)

    def channels(self, time_s: float) -> tuple[int, ...]:
        """Pulse width (us) of channels 1..18 now; 0 where nothing valid is set."""
        out = []
        for channel in range(1, N_RC_CHANNELS + 1):
            entry = self._values.get(channel)
            out.append(entry[0] if entry is not None and time_s - entry[1] < self.override_time_s else 0)
        return tuple(out)
