"""The run log: one MCAP file per run, JSON messages with JSON Schema, for Foxglove.

- :class:`RunLog` (``writer.py``): the threaded, never-blocking writer.
- ``TOPICS``, :func:`validate` (``schemas.py``): the topic schemas, the loop's contract;
  ``VIEWER_TOPICS`` / ``CHANNELS``: the viewer-safe form that goes into files and over a
  live WebSocket (``viewer_schema.py`` ports the viewers' schema reader).
- :func:`read_run`, :func:`recover` (``reader.py``): reading a log back, rescuing a killed one.
- ``layout.py``: generates the shipped Foxglove layout in ``configs/foxglove/``.
"""

from station.logging.foxglove_messages import quaternion_from_rpy
from station.logging.reader import RunData, RunLogError, read_run, recover
from station.logging.schemas import CHANNELS, TOPICS, VIEWER_TOPICS, ChannelSpec, validate
from station.logging.writer import RunLog

__all__ = [
    "CHANNELS",
    "TOPICS",
    "VIEWER_TOPICS",
    "ChannelSpec",
    "RunData",
    "RunLog",
    "RunLogError",
    "quaternion_from_rpy",
    "read_run",
    "recover",
    "validate",
]
