"""Frames in and out, through the DBC: classification of received frames and encoders with
rolling counters for the frames the station sends.

Bytes from the bus are untrusted. :meth:`RxCodec.classify` sorts every received frame into
exactly one :class:`RxKind`; only ``OK`` frames reach the latest-value store.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from enum import Enum
from typing import cast

import can
from cantools.database.can import Database, Message

from drivers.socketcan import dbc as dbcmod
from drivers.socketcan.dbc import SignalRef


class RxKind(str, Enum):
    """What became of one received frame; the value is its Health counter name."""

    OK = "rx_frames"
    UNKNOWN_ID = "rx_unknown_id"
    UNEXPECTED_ID = "rx_unexpected_id"  # an id the station itself sends, from someone else
    BAD_LENGTH = "rx_bad_length"
    OUT_OF_RANGE = "rx_out_of_range"
    STALE_COUNTER = "rx_stale_counter"
    DECODE_ERROR = "rx_decode_error"
    ERROR_FRAME = "rx_error_frames"
    REMOTE_FRAME = "rx_remote_frames"


class RollingCounter:
    """A rolling counter of ``bits`` bits: a frame is fresh when its counter advanced by
    1 .. half the range since the last fresh one (frames may be lost in between); a repeat
    or a step backwards is stale. The first value is always fresh."""

    __slots__ = ("_last", "_modulo", "_max_step")

    def __init__(self, bits: int) -> None:
        self._modulo = 1 << bits
        self._max_step = max(1, self._modulo // 2)
        self._last: int | None = None

    def accept(self, value: int) -> bool:
        value = int(value) % self._modulo
        if self._last is not None:
            step = (value - self._last) % self._modulo
            if not 1 <= step <= self._max_step:
                return False
        self._last = value
        return True


@dataclass(frozen=True, slots=True)
class _RxSpec:
    message: Message
    counter: str | None
    ranges: tuple[tuple[str, float, float], ...]  # physical bounds, widened by half a step


class RxCodec:
    """Decodes the frames the vehicle sends (every DBC message the station does not send)."""

    def __init__(self, db: Database, tx_messages: Iterable[str], counter_signal: str) -> None:
        tx = set(tx_messages)
        self._tx_ids = {(m.frame_id, bool(m.is_extended_frame)) for m in db.messages if m.name in tx}
        self._specs: dict[tuple[int, bool], _RxSpec] = {}
        self._counters: dict[str, RollingCounter] = {}
        for m in db.messages:
            if m.name in tx:
                continue
            names = {s.name for s in m.signals}
            counter = counter_signal if counter_signal in names else None
            ranges = []
            for s in m.signals:
                lo, hi = dbcmod.physical_range(s)
                slack = abs(s.scale) / 2
                ranges.append((s.name, lo - slack, hi + slack))
            self._specs[(m.frame_id, bool(m.is_extended_frame))] = _RxSpec(m, counter, tuple(ranges))
            if counter is not None:
                self._counters[m.name] = RollingCounter(m.get_signal_by_name(counter).length)

    @property
    def message_names(self) -> list[str]:
        return [spec.message.name for spec in self._specs.values()]

    def classify(self, msg: can.Message) -> tuple[RxKind, str, dict[str, float]]:
        """(kind, message name or "", physical signal values) of one received frame."""
        if msg.is_error_frame:
            return RxKind.ERROR_FRAME, "", {}
        if msg.is_remote_frame:
            return RxKind.REMOTE_FRAME, "", {}
        key = (msg.arbitration_id, bool(msg.is_extended_id))
        spec = self._specs.get(key)
        if spec is None:
            kind = RxKind.UNEXPECTED_ID if key in self._tx_ids else RxKind.UNKNOWN_ID
            return kind, "", {}
        name = spec.message.name
        data = bytes(msg.data)
        if len(data) != spec.message.length or msg.is_fd:
            return RxKind.BAD_LENGTH, name, {}
        try:
            # decode_choices=False: every value is a number (cantools types it as a choice name too)
            values = cast("dict[str, float]", spec.message.decode(data, decode_choices=False, scaling=True, allow_excess=False))
        except Exception:  # cantools raises several types for bytes it cannot decode
            return RxKind.DECODE_ERROR, name, {}
        for signal, lo, hi in spec.ranges:
            value = values[signal]
            if not (lo <= value <= hi):  # also rejects NaN from float signals
                return RxKind.OUT_OF_RANGE, name, {}
        if spec.counter is not None and not self._counters[name].accept(int(values[spec.counter])):
            return RxKind.STALE_COUNTER, name, {}
        return RxKind.OK, name, values


class FrameEncoder:
    """Encodes one DBC message; signals not given keep their DBC initial value (or 0,
    clipped into range), values are clipped into the DBC range, the rolling counter (if the
    message has one) advances by one per frame."""

    def __init__(self, message: Message, counter_signal: str | None) -> None:
        self.message = message
        names = {s.name for s in message.signals}
        self._counter = counter_signal if counter_signal in names else None
        self._modulo = 1 << message.get_signal_by_name(self._counter).length if self._counter else 1
        self._count = 0
        self._ranges = {s.name: dbcmod.physical_range(s) for s in message.signals}
        self._defaults = {s.name: self.clip(s.name, dbcmod.initial_value(s)) for s in message.signals}

    def clip(self, signal: str, value: float) -> float:
        lo, hi = self._ranges[signal]
        return min(max(value, lo), hi)

    def encode(self, values: Mapping[str, float]) -> can.Message:
        data = dict(self._defaults)
        for name, value in values.items():
            data[name] = self.clip(name, value)
        if self._counter is not None:
            data[self._counter] = self._count
            self._count = (self._count + 1) % self._modulo
        payload = self.message.encode(data, scaling=True, strict=False)
        return can.Message(
            arbitration_id=self.message.frame_id,
            is_extended_id=bool(self.message.is_extended_frame),
            data=payload,
        )


def choice_value(message: Message, signal: str, choice: str, fallback: int) -> int:
    """The number the DBC gives to ``choice`` (e.g. ``ARMED``) of a signal, or ``fallback``."""
    choices: Mapping[int, object] = message.get_signal_by_name(signal).choices or {}
    for number, name in choices.items():
        if str(name) == choice:
            return int(number)
    return fallback


def choice_name(message: Message, signal: str, value: float) -> str:
    choices: Mapping[int, object] = message.get_signal_by_name(signal).choices or {}
    name = choices.get(int(value))
    return str(name) if name is not None else str(int(value))


@dataclass(frozen=True, slots=True)
class _ThrusterSlot:
    encoder: int  # index into ThrusterFrames._encoders
    signal: str
    feed: str  # normalised | percent | pwm_us


class ThrusterFrames:
    """One setpoint signal per thruster, grouped into their DBC frames."""

    def __init__(self, db: Database, refs: Sequence[SignalRef], n_thrusters: int, counter_signal: str) -> None:
        if n_thrusters > len(refs):
            raise ValueError(
                f"commands.thrusters names {len(refs)} signals but the vehicle has {n_thrusters} thrusters"
            )
        self._encoders: list[FrameEncoder] = []
        by_message: dict[str, int] = {}
        self._slots: list[_ThrusterSlot] = []
        for ref in refs[:n_thrusters]:
            if ref.message not in by_message:
                by_message[ref.message] = len(self._encoders)
                self._encoders.append(FrameEncoder(dbcmod.message(db, ref.message), counter_signal))
            sig = dbcmod.signal(db, ref)
            self._slots.append(_ThrusterSlot(by_message[ref.message], ref.signal, dbcmod.thruster_unit(sig)))
        self.message_names = tuple(by_message)

    def frames(self, normalised: Sequence[float], pwm_us: Sequence[int]) -> list[can.Message]:
        values: list[dict[str, float]] = [{} for _ in self._encoders]
        for i, slot in enumerate(self._slots):
            c = float(normalised[i])
            if not math.isfinite(c):
                raise ValueError(f"thruster {i} command is {c}: expected a finite number in [-1, 1]")
            if slot.feed == "normalised":
                v = c
            elif slot.feed == "percent":
                v = 100.0 * c
            else:
                v = float(pwm_us[i])
            values[slot.encoder][slot.signal] = v
        return [enc.encode(v) for enc, v in zip(self._encoders, values)]

    def neutral(self) -> list[can.Message]:
        n = len(self._slots)
        return self.frames((0.0,) * n, (1500,) * n)
