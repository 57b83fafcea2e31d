"""A vehicle's description (mass, damping, thrusters): the vocabulary station, drivers and sim share.

It imports nothing else of ours, so any layer may use it without pointing back up.
"""
