"""The simulated vehicle's side of ``configs/can/rov.dbc``: sensor samples to frames, station
frames to commands. The vehicle speaks the reference protocol by its message and signal
names (the station's side maps them from configuration; this side is one fixed vehicle).

Independent of the station's driver on purpose: it is the other end of the wire.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import can
import cantools
from cantools.database.can import Database, Message

from sim.sensors import AttitudeSample, DepthSample, DvlSample

DEFAULT_DBC = Path(__file__).resolve().parents[2] / "configs" / "can" / "rov.dbc"
COUNTER = "Counter"
THRUSTER_FRAMES = (("THR_CMD_1_4", ("T1", "T2", "T3", "T4")), ("THR_CMD_5_8", ("T5", "T6", "T7", "T8")))
HEARTBEAT = "STATION_HEARTBEAT"
ARM_REQUEST = "ARM_REQUEST"
ARM_ACK = "ARM_ACK"
STATUS = "VEHICLE_STATUS"
ACK_RESULTS = ("ACCEPTED", "REJECTED_LEAK", "REJECTED_FAULT", "REJECTED_NO_HEARTBEAT", "REJECTED_BUSY")


def load(path: Path | str = DEFAULT_DBC) -> Database:
    db = cantools.database.load_file(str(path), database_format="dbc", strict=True)
    assert isinstance(db, Database)
    return db


def _bounds(message: Message) -> dict[str, tuple[float, float]]:
    out = {}
    for s in message.signals:
        if s.is_signed:
            raw = (-(2 ** (s.length - 1)), 2 ** (s.length - 1) - 1)
        else:
            raw = (0, 2**s.length - 1)
        lo = raw[0] * s.scale + s.offset if s.minimum is None else s.minimum
        hi = raw[1] * s.scale + s.offset if s.maximum is None else s.maximum
        out[s.name] = (float(lo), float(hi))
    return out


class Encoder:
    """One message with its rolling counter; values clipped into the DBC range."""

    def __init__(self, message: Message) -> None:
        self.message = message
        self._bounds = _bounds(message)
        self._has_counter = COUNTER in self._bounds
        self._modulo = 1 << message.get_signal_by_name(COUNTER).length if self._has_counter else 1
        self._count = 0

    def encode(self, values: Mapping[str, float]) -> can.Message:
        data = {name: 0.0 for name in self._bounds}
        for name, value in values.items():
            lo, hi = self._bounds[name]
            data[name] = min(max(0.0 if math.isnan(value) else value, lo), hi)
        if self._has_counter:
            data[COUNTER] = self._count
            self._count = (self._count + 1) % self._modulo
        return can.Message(
            arbitration_id=self.message.frame_id,
            is_extended_id=bool(self.message.is_extended_frame),
            data=self.message.encode(data, strict=False),
        )


class Counter:
    """Rolling counter check: fresh when it advanced by 1 .. half the range."""

    def __init__(self, bits: int) -> None:
        self._modulo = 1 << bits
        self._last: int | None = None

    def accept(self, value: float) -> bool:
        v = int(value) % self._modulo
        if self._last is not None and not 1 <= (v - self._last) % self._modulo <= self._modulo // 2:
            return False
        self._last = v
        return True


class SensorFrames:
    """Sensor samples (sim time, SI) to the DBC's sensor frames (DBC units)."""

    def __init__(self, db: Database) -> None:
        self._enc = {name: Encoder(db.get_message_by_name(name))
                     for name in ("DEPTH", "ATTITUDE", "DVL_VELOCITY", "DVL_ALTITUDE", STATUS)}

    def frames(self, sample: DepthSample | AttitudeSample | DvlSample) -> list[can.Message]:
        if isinstance(sample, DepthSample):
            return [self._enc["DEPTH"].encode({"Depth": sample.depth_m})]
        if isinstance(sample, AttitudeSample):
            heading_deg = math.degrees(sample.heading_rad) % 360.0
            return [self._enc["ATTITUDE"].encode({
                "Heading": 0.0 if round(heading_deg, 2) >= 360.0 else heading_deg,
                "YawRate": math.degrees(sample.yaw_rate_rad_s),
                "Roll": math.degrees(sample.roll_rad),
                "Pitch": math.degrees(sample.pitch_rad),
            })]
        u, v, w = sample.velocity_m_s
        fom = sample.fom_m_s if sample.valid and math.isfinite(sample.fom_m_s) else math.inf
        altitude_known = math.isfinite(sample.altitude_m)
        return [
            self._enc["DVL_VELOCITY"].encode({
                "VelX": u, "VelY": v, "VelZ": w, "Fom": fom, "Valid": float(sample.valid),
            }),
            self._enc["DVL_ALTITUDE"].encode({
                "Altitude": sample.altitude_m if altitude_known else 0.0, "Valid": float(altitude_known),
            }),
        ]

    def status(self, values: Mapping[str, float]) -> can.Message:
        return self._enc[STATUS].encode(values)
