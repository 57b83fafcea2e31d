"""A simulated ArduSub vehicle on the wire, for hardware-in-the-loop tests of the MAVLink driver.

- :mod:`sim.ardusub.vehicle`: :class:`ArduSubVehicle`, the autopilot around a SimVehicle, in
  virtual time (datagrams in, frames out).
- :mod:`sim.ardusub.runner`: the UDP socket and wall-clock pacing (``run_vehicle``).
- :mod:`sim.ardusub.mixer`, :mod:`~sim.ardusub.modes`, :mod:`~sim.ardusub.failsafe`,
  :mod:`~sim.ardusub.streams`, :mod:`~sim.ardusub.telemetry`: ArduSub's behaviour piece by piece.
- :mod:`sim.ardusub.wire`: MAVLink 2 framing per datagram, shared with ``drivers.mavlink``.

Nothing here imports ``station`` or ``drivers``; submodules are imported only when used.
"""
