"""rov-station: the topside control station (loop, control, allocation, safety, logging, CLI)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("rov-station")
except PackageNotFoundError:  # running from a source tree that was never installed
    __version__ = "0.0.0+source"
