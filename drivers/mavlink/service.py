"""A ground station's background duties, on their own thread.

- HEARTBEAT (MAV_TYPE_GCS) every ``heartbeat_period_s`` from our system id: ArduSub's GCS
  failsafe watches heartbeats from SYSID_MYGCS.
- TIMESYNC request every ``timesync_period_s``; the receive path measures the round trip.
- Stream watchdog every ``rate_check_period_s``: a requested message that arrived below
  ``rate_tolerance`` of its rate over the last period is requested again.
- Parameter reads (:class:`drivers.mavlink.params.ParamFetch`), when given: the requests that
  are due go out from here.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from drivers.mavlink.commands import CommandClient
from drivers.mavlink.health import low_rates
from drivers.mavlink.link import MavlinkLink
from drivers.mavlink.params import ParamFetch
from drivers.mavlink.settings import message_id
from drivers.mavlink.wire import mavlink


class GcsService:
    def __init__(
        self, link: MavlinkLink, commands: CommandClient, *, now: Callable[[], float], params: ParamFetch | None = None
    ) -> None:
        self.link = link
        self.commands = commands
        self.params = params
        self._wake = threading.Event()
        self._now = now
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.low: list[str] = []
        self.rerequests = 0
        self._watch_from: float | None = None

    def start(self) -> None:
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="mavlink-gcs", daemon=True)
            self._thread.start()

    def watch_rates(self) -> None:
        """Start the stream watchdog (after the rates were requested once): the first check
        comes one full period later, so it measures only the requested rates."""
        self._watch_from = time.monotonic()

    def wake(self) -> None:
        """Look at the duties now (a parameter fetch was just started)."""
        self._wake.set()

    def stop(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def send_heartbeat(self) -> None:
        self.link.send(
            self.link.codec.mav.heartbeat_encode(
                mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
            )
        )

    def check_rates(self) -> list[str]:
        """Re-request every requested stream that came in too slowly; returns their names."""
        s = self.link.settings
        measured = self.link.store.rates_hz(self._now(), s.rate_check_period_s)
        low = low_rates(s.message_rates_hz, measured, s.rate_tolerance)
        for name in low:
            self.commands.request_message_interval(message_id(name), s.message_rates_hz[name])
            self.rerequests += 1
        self.low = low
        return low

    def _run(self) -> None:
        s = self.link.settings
        start = time.monotonic()
        due = {"heartbeat": start, "timesync": start, "rates": start + s.rate_check_period_s}
        periods = {"heartbeat": s.heartbeat_period_s, "timesync": s.timesync_period_s, "rates": s.rate_check_period_s}
        while True:
            now = time.monotonic()
            for name, when in due.items():
                if now >= when:
                    if name == "heartbeat":
                        self.send_heartbeat()
                    elif name == "timesync":
                        self.link.send_timesync()
                    elif self._watch_from is not None and now - self._watch_from >= periods["rates"]:
                        self.check_rates()
                    following = when + periods[name]
                    due[name] = following if following > now else now + periods[name]
            wait_s = min(due.values()) - time.monotonic()
            if self.params is not None:
                self.params.poll()
                wait_s = min(wait_s, self.params.due_in_s())
            self._wake.wait(max(0.0, wait_s))
            self._wake.clear()
            if self._stop.is_set():
                return
