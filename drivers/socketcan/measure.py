"""From the latest-value store to the station's Measurement, through the signal map.

Values arrive in DBC units and leave in SI (the DBC unit says how, see ``dbc.UNITS``);
heading is wrapped to (-pi, pi]. Each Measurement time is the station-clock arrival of the
frame that carried it, each sample time (``*_sample_s``) the frame's bus-side time stamp. The
attitude, fed by up to four frames (heading, yaw rate, roll, pitch: whichever are mapped), has
the oldest arrival as its time (its age covers all of them, so roll or pitch whose frame stops
coming makes the attitude stale rather than holding its last value unaged), and the heading
frame's own arrival and stamp as the heading's (``heading_time_s``, ``attitude_sample_s``: the
sensor checks judge the heading on them; the oldest would repeat while a slower frame waits, and
the heading be judged over 0 s). The DVL's, from up to three frames, takes the older of each.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from cantools.database.can import Database

from drivers.messages import Measurement
from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.dbc import SignalRef
from drivers.socketcan.settings import MEASUREMENT_KINDS, SocketCanSettings
from drivers.socketcan.store import Latest

NAN = math.nan
TWO_PI = 2.0 * math.pi


def _oldest(*times: float) -> float:
    """The oldest of several arrival times; NaN if any of them never arrived."""
    return NAN if not times or any(math.isnan(t) for t in times) else min(times)


def wrap_pi(angle_rad: float) -> float:
    """Wrap to (-pi, pi]."""
    wrapped = math.remainder(angle_rad, TWO_PI)
    return math.pi if wrapped == -math.pi else wrapped


class MeasurementReader:
    def __init__(self, db: Database, settings: SocketCanSettings) -> None:
        self._fields: dict[str, tuple[str, str, float]] = {}  # field -> (message, signal, to SI)
        for field, ref in settings.measurement.refs().items():
            kind = MEASUREMENT_KINDS[field.partition("[")[0]]
            self._fields[field] = (ref.message, ref.signal, dbcmod.si_factor(dbcmod.signal(db, ref), kind))
        self._max_fom = settings.dvl_max_fom_m_s
        self._altitude_max_age_s = settings.altitude_max_age_s
        st = settings.status
        self._status_message = st.message
        self._armed = None if st.armed is None else SignalRef.parse(st.armed).signal
        self._battery = None
        if st.battery_v is not None:
            ref = SignalRef.parse(st.battery_v)
            self._battery = (ref.signal, dbcmod.si_factor(dbcmod.signal(db, ref), "voltage"))
        self._faults = [(name, SignalRef.parse(t).signal) for name, t in st.faults.items()]
        self._armed_faults = [(name, SignalRef.parse(t).signal) for name, t in st.armed_faults.items()]

    def _value(self, snap: Mapping[str, Latest], field: str) -> tuple[float, float]:
        """(SI value, arrival time) of a mapped field; (NaN, NaN) if unmapped or not yet seen."""
        where = self._fields.get(field)
        if where is None:
            return NAN, NAN
        latest = snap.get(where[0])
        if latest is None:
            return NAN, NAN
        return float(latest.values[where[1]]) * where[2], latest.time_s

    def _stamp(self, snap: Mapping[str, Latest], field: str) -> float:
        """The bus-side time stamp of the frame a mapped field came from; NaN if none."""
        where = self._fields.get(field)
        latest = None if where is None else snap.get(where[0])
        return NAN if latest is None else latest.sample_s

    def measurement(self, snap: Mapping[str, Latest]) -> Measurement:
        depth, depth_t = self._value(snap, "depth_m")
        heading, heading_t = self._value(snap, "heading_rad")
        yaw_rate, rate_t = self._value(snap, "yaw_rate_rad_s")
        roll, roll_t = self._value(snap, "roll_rad")
        pitch, pitch_t = self._value(snap, "pitch_rad")
        attitude_t = _oldest(heading_t, *(t for field, t in (("yaw_rate_rad_s", rate_t), ("roll_rad", roll_t),
                                                             ("pitch_rad", pitch_t)) if field in self._fields))
        velocity = tuple(self._value(snap, f"dvl_velocity_m_s[{i}]") for i in range(3))
        dvl_t = _oldest(*(t for _, t in velocity)) if "dvl_velocity_m_s[0]" in self._fields else NAN
        valid_flag, _ = self._value(snap, "dvl_valid")
        fom, _ = self._value(snap, "dvl_fom_m_s")
        valid = not math.isnan(dvl_t)
        if "dvl_valid" in self._fields:
            valid = valid and not math.isnan(valid_flag) and valid_flag != 0.0
        if self._max_fom is not None and "dvl_fom_m_s" in self._fields:
            valid = valid and fom <= self._max_fom
        altitude, altitude_t = self._value(snap, "altitude_m")
        altitude_flag, _ = self._value(snap, "altitude_valid")
        if "altitude_valid" in self._fields and altitude_flag != 1.0:
            altitude = NAN
        if not math.isnan(dvl_t) and not dvl_t - altitude_t <= self._altitude_max_age_s:
            altitude = NAN
        dvl_s = (_oldest(*(self._stamp(snap, f"dvl_velocity_m_s[{i}]") for i in range(3)))
                 if "dvl_velocity_m_s[0]" in self._fields else NAN)
        status = snap.get(self._status_message)
        status_armed = status is not None and self._armed is not None and bool(status.values[self._armed])
        return Measurement(
            depth_m=depth,
            depth_time_s=depth_t,
            heading_rad=NAN if math.isnan(heading) else wrap_pi(heading),
            roll_rad=0.0 if math.isnan(roll) else roll,
            pitch_rad=0.0 if math.isnan(pitch) else pitch,
            yaw_rate_rad_s=yaw_rate,
            attitude_time_s=attitude_t,
            heading_time_s=heading_t,
            dvl_velocity_m_s=tuple(v for v, _ in velocity),  # type: ignore[arg-type]
            dvl_valid=valid,
            altitude_m=altitude,
            dvl_time_s=dvl_t,
            armed=status_armed,
            depth_sample_s=self._stamp(snap, "depth_m"),
            attitude_sample_s=self._stamp(snap, "heading_rad"),
            dvl_sample_s=dvl_s,
        )

    # -- the vehicle status frame ----------------------------------------------------------
    def status_faults(self, values: Mapping[str, float], *, armed: bool) -> list[str]:
        faults = [name for name, sig in self._faults if values.get(sig, 0.0) != 0.0]
        if armed:
            faults += [name for name, sig in self._armed_faults if values.get(sig, 0.0) != 0.0]
        return faults

    def battery_v(self, values: Mapping[str, float]) -> float:
        if self._battery is None:
            return NAN
        return float(values.get(self._battery[0], NAN)) * self._battery[1]

    def vehicle_armed(self, values: Mapping[str, float]) -> bool:
        return self._armed is None or bool(values.get(self._armed, 0.0))
