"""MAVLink driver for ArduSub vehicles (``driver = "mavlink"``).

- :mod:`~drivers.mavlink.driver`: :class:`MavlinkDriver`, the Driver protocol.
- :mod:`~drivers.mavlink.settings`: the ``[driver]`` table (:class:`MavlinkSettings`).
- :mod:`~drivers.mavlink.link`: socket, receive thread, receive path.
- :mod:`~drivers.mavlink.store`: latest-value store with receipt times.
- :mod:`~drivers.mavlink.commands`: COMMAND_LONG with ACKs (arm, mode, message intervals).
- :mod:`~drivers.mavlink.output`: RC override passthrough and MANUAL_CONTROL scaling.
- :mod:`~drivers.mavlink.params`: FRAME_CONFIG, MOT_n_DIRECTION, SERVOn_FUNCTION read in the
  background (PARAM_REQUEST_READ); :mod:`~drivers.mavlink.vehicle_check`: those against the
  vehicle file (the arm blockers of passthrough, ``rov-station vehicle-params``).
- :mod:`~drivers.mavlink.health`, :mod:`~drivers.mavlink.service`, :mod:`~drivers.mavlink.signing`.

MAVLink 2 and the ardupilotmega dialect throughout; the framing and codec are
:mod:`drivers.mavlink.wire` (the simulated vehicles in ``sim.ardusub`` use it from here).
"""

from drivers.mavlink.driver import MavlinkDriver
from drivers.mavlink.settings import MavlinkSettings

__all__ = ["MavlinkDriver", "MavlinkSettings"]
