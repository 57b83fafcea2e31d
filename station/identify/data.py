"""What identification reads from a log: thruster commands and measured motion, on the
log's own time stamps.

:class:`IdentLog` is the same whatever recorded it (the station's MCAP run log of any
driver, or a MAVLink telemetry log, see :mod:`station.identify.tlog`): each signal is a
series of samples stamped with the time it was measured (seconds), with repeated readings
removed, so a tick that re-logged an old DVL report, a dropped report or a gap in the log
shows as what it is: no new sample.

From an MCAP run log (:func:`from_mcap`):

- commands: ``/thrusters`` ``thrusters[i].command`` (normalised, as written to the driver)
  at each message's log time;
- depth, attitude (roll, pitch, heading, yaw rate) and DVL body velocity: ``/vehicle/measurement``,
  each sample at log time minus the signal's logged age (``depth_age_s``, ``attitude_age_s``,
  ``dvl_age_s``: the time it was measured); DVL rows only where ``dvl_valid``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from station.logging.reader import RunLogError, read_run


class IdentDataError(ValueError):
    """A log cannot be used for identification; the message names the file and what is missing."""


@dataclass(frozen=True)
class Series:
    """Samples of one signal: times (s, increasing) and values (T,) or (T, k)."""

    t_s: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


@dataclass(frozen=True)
class IdentLog:
    """One log, ready for identification. Angles in radians, NED/FRD, SI units.

    commands: normalised thruster commands (T, n) as sent, at their times.
    depth: metres, positive down. attitude: (roll, pitch, heading, yaw_rate) columns.
    dvl: body velocity over ground (u, v, w) m/s, valid reports only (may be empty).
    thruster_names: in the log's order. notes: what the log lacks, in words.
    frame_config: None when the commands went through the vehicle file's thrusters (the
    station's own logs); an ArduSub FRAME_CONFIG when they are motor outputs of that frame
    (telemetry logs: the autopilot mixed them, each servo pushing along its motor's factors).
    """

    source: str
    commands: Series
    depth: Series
    attitude: Series
    dvl: Series
    thruster_names: tuple[str, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)
    frame_config: int | None = None  # ArduSub FRAME_CONFIG: servo n pushes as the frame's motor n

    @property
    def n_thrusters(self) -> int:
        return int(self.commands.values.shape[1]) if self.commands.values.ndim == 2 else 0

    @property
    def duration_s(self) -> float:
        t = self.commands.t_s
        return float(t[-1] - t[0]) if len(t) > 1 else 0.0


def unique_samples(t_s: np.ndarray, values: np.ndarray, resolution_s: float = 1e-4) -> Series:
    """Samples sorted by time with repeats (the same measurement logged on several ticks)
    and non-finite rows removed."""
    t_s = np.asarray(t_s, dtype=float)
    values = np.asarray(values, dtype=float)
    finite = np.isfinite(t_s) & np.all(np.isfinite(values.reshape(len(t_s), -1)), axis=1)
    t_s, values = t_s[finite], values[finite]
    order = np.argsort(t_s, kind="stable")
    t_s, values = t_s[order], values[order]
    if len(t_s) == 0:
        return Series(t_s, values)
    keep = np.concatenate(([True], np.diff(t_s) > resolution_s))
    return Series(t_s[keep], values[keep])


def _float(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return math.nan
    return float(value)


def from_mcap(path: Path | str) -> IdentLog:
    """Read what identification needs from a station run log (any driver).

    Raises IdentDataError naming the file and the topic or field that is missing.
    """
    path = Path(path)
    try:
        run = read_run(path, topics=("/thrusters", "/vehicle/measurement"))
    except (RunLogError, OSError) as exc:
        raise IdentDataError(str(exc)) from None
    thrusters = run.on("/thrusters")
    measurement = run.on("/vehicle/measurement")
    if not thrusters:
        raise IdentDataError(f"{path}: no /thrusters messages: identification needs the thruster commands")
    if not measurement:
        raise IdentDataError(f"{path}: no /vehicle/measurement messages: identification needs the measured motion")
    names = tuple(str(item.get("name", f"T{i + 1}")) for i, item in enumerate(thrusters[0][1].get("thrusters", [])))
    if not names:
        raise IdentDataError(f"{path}: /thrusters has an empty thrusters list")
    n = len(names)
    t_cmd = np.array([t for t, _ in thrusters], dtype=float) / 1e9
    cmd = np.full((len(thrusters), n), math.nan)
    for k, (_, msg) in enumerate(thrusters):
        items = msg.get("thrusters", [])
        if len(items) == n:
            cmd[k] = [_float(item.get("command")) for item in items]
    commands = unique_samples(t_cmd, cmd)
    if len(commands) < 2:
        raise IdentDataError(f"{path}: /thrusters: fewer than two complete messages with finite commands")

    t_log = np.array([t for t, _ in measurement], dtype=float) / 1e9

    def column(key: str) -> np.ndarray:
        return np.array([_float(msg.get(key)) for _, msg in measurement])

    depth = unique_samples(t_log - column("depth_age_s"), column("depth_m"))
    attitude = unique_samples(
        t_log - column("attitude_age_s"),
        np.stack([column(k) for k in ("roll_rad", "pitch_rad", "heading_rad", "yaw_rate_rad_s")], axis=1),
    )
    valid = np.array([msg.get("dvl_valid") is True for _, msg in measurement])
    dvl_t = np.where(valid, t_log - column("dvl_age_s"), math.nan)
    dvl = unique_samples(dvl_t, np.stack([column(k) for k in ("dvl_u_m_s", "dvl_v_m_s", "dvl_w_m_s")], axis=1))
    notes = []
    if len(dvl) == 0:
        notes.append("no valid DVL report: no body velocity for surge and sway")
    if len(depth) == 0:
        notes.append("no depth reading")
    if len(attitude) == 0:
        notes.append("no attitude reading")
    return IdentLog(str(path), commands, depth, attitude, dvl, names, tuple(notes))
