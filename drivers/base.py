"""The one seam between the station and a vehicle.

A driver owns everything vehicle-specific: message ids, scaling, channel maps. The station
sees only :class:`Driver`. Lifecycle, after ros2_control: constructed (configured), open
(telemetry flows, commands are neutral), armed (commands reach the thrusters).
"""

from __future__ import annotations

from types import TracebackType
from typing import Protocol, Self, runtime_checkable

from drivers.messages import Health, Measurement, ThrusterCommands


@runtime_checkable
class Driver(Protocol):
    """What the station needs from a vehicle link.

    ``read`` never blocks for long: it returns the latest values the driver holds.
    ``write`` is called once per tick; a driver sends neutral unless it is armed.
    ``now`` is the station clock (seconds) the driver stamps measurements with.
    """

    n_thrusters: int

    def open(self) -> None: ...

    def read(self, now_s: float) -> Measurement: ...

    def write(self, commands: ThrusterCommands) -> None: ...

    def arm(self) -> None: ...

    def disarm(self) -> None: ...

    def health(self, now_s: float) -> Health: ...

    def close(self) -> None: ...

    def __enter__(self) -> Driver: ...

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None: ...


class DriverBase:
    """Optional mixin: the context manager and the armed gate, so backends stay small."""

    n_thrusters: int
    armed: bool = False

    def __enter__(self) -> Self:
        self.open()  # type: ignore[attr-defined]
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()  # type: ignore[attr-defined]
