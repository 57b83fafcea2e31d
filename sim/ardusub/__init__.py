"""A simulated ArduSub vehicle on the wire, for hardware-in-the-loop tests of the MAVLink driver.

- :mod:`sim.ardusub.vehicle`: :class:`ArduSubVehicle`, the autopilot around a SimVehicle, in
  virtual time (datagrams in, frames out).
- :mod:`sim.ardusub.runner`: the UDP socket and wall-clock pacing (``run_vehicle``).
- :mod:`sim.ardusub.mixer`, :mod:`~sim.ardusub.modes`, :mod:`~sim.ardusub.failsafe`,
  :mod:`~sim.ardusub.streams`, :mod:`~sim.ardusub.telemetry`: ArduSub's behaviour piece by piece.
The MAVLink 2 framing is the driver's own, :mod:`drivers.mavlink.wire`: a simulated vehicle
speaks the protocol, it does not define it. Nothing here imports ``station``, and nothing of
``drivers`` but that codec; submodules are imported only when used.
"""
