"""A vehicle's description (mass, damping, thrusters) and ArduSub's motor frame tables
(:mod:`vehicle.ardusub_frames`): the vocabulary station, drivers and sim share.

It imports nothing else of ours, so any layer may use it without pointing back up.
"""
