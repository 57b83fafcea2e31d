"""Vehicle physics, thrusters, sensors and environment, plus simulated vehicles that speak
MAVLink or CAN on the wire. Imports nothing of ``station`` or ``drivers``."""
