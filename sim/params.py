"""The vehicle description moved to :mod:`vehicle.params` (shared by station, drivers and sim).

This re-export keeps code written against the old name working; new code imports
``vehicle.params``. The drivers never import it from here (tests/test_layers.py).
"""

from vehicle.params import *  # noqa: F403
