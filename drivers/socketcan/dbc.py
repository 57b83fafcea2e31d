"""The vehicle's CAN protocol as data: loading a DBC file and naming its signals.

A signal is named ``"MESSAGE.Signal"`` (:class:`SignalRef`). Physical values come from the
DBC's factor and offset; the DBC's unit string says how to reach SI (``deg`` -> rad,
``cm`` -> m, ...), so a vehicle whose DBC reports heading in degrees and one that reports
it in radians need no code change, only a different file.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import cantools
from cantools.database.can import Database, Message, Signal

SHIPPED_DBC_DIR = Path(__file__).resolve().parents[2] / "configs" / "can"

# physical kind -> {DBC unit string: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 0.01, "mm": 0.001},
    "angle": {"deg": math.pi / 180.0, "rad": 1.0},
    "angular_rate": {"deg/s": math.pi / 180.0, "rad/s": 1.0},
    "velocity": {"m/s": 1.0, "cm/s": 0.01, "mm/s": 0.001},
    "voltage": {"V": 1.0, "mV": 0.001},
    "flag": {"": 1.0},
    "any": {},
}

# how a thruster setpoint signal's unit maps the station's command onto it
THRUSTER_UNITS = {"": "normalised", "%": "percent", "us": "pwm_us"}


class DbcError(ValueError):
    """A DBC file or a signal name in the mapping is wrong; the text says what was expected."""


@dataclass(frozen=True, slots=True)
class SignalRef:
    """One signal of one DBC message, written ``"MESSAGE.Signal"`` in configuration."""

    message: str
    signal: str

    @classmethod
    def parse(cls, text: str) -> SignalRef:
        message, dot, signal = text.partition(".")
        if not dot or not message or not signal or "." in signal:
            raise DbcError("expected 'MESSAGE.Signal', e.g. 'DEPTH.Depth'")
        return cls(message, signal)

    def __str__(self) -> str:
        return f"{self.message}.{self.signal}"


def dbc_path(name_or_path: str, base_dir: Path | None = None) -> Path:
    """Resolve a DBC name: a bare name (``rov``) is the shipped ``configs/can/rov.dbc``
    (or under ``$ROV_STATION_CONFIGS/can``); anything else is a path, relative ones taken
    from ``base_dir`` when given, else from the working directory."""
    path = Path(name_or_path)
    if not path.suffix and len(path.parts) == 1:
        configs = os.environ.get("ROV_STATION_CONFIGS")
        root = Path(configs) / "can" if configs else SHIPPED_DBC_DIR
        return root / f"{name_or_path}.dbc"
    if not path.is_absolute() and base_dir is not None:
        return base_dir / path
    return path


def load_dbc(path: Path | str) -> Database:
    """Load and check a DBC file (cached by path and modification time)."""
    path = Path(path)
    try:
        mtime = path.stat().st_mtime_ns
    except FileNotFoundError:
        raise DbcError(f"{path}: DBC file does not exist") from None
    return _load(str(path.resolve()), mtime)


@lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int) -> Database:
    try:
        db = cantools.database.load_file(path, database_format="dbc", strict=True)
    except Exception as exc:  # cantools raises several types for a bad file
        raise DbcError(f"{path}: not a valid DBC file: {exc}") from None
    if not isinstance(db, Database):
        raise DbcError(f"{path}: expected a CAN database")
    return db


def message(db: Database, name: str) -> Message:
    try:
        return db.get_message_by_name(name)
    except KeyError:
        known = ", ".join(m.name for m in db.messages)
        raise DbcError(f"expected a message of the DBC, one of: {known}") from None


def signal(db: Database, ref: SignalRef) -> Signal:
    msg = message(db, ref.message)
    try:
        return msg.get_signal_by_name(ref.signal)
    except KeyError:
        known = ", ".join(s.name for s in msg.signals)
        raise DbcError(f"expected a signal of message {ref.message}, one of: {known}") from None


def unit_of(sig: Signal) -> str:
    return (sig.unit or "").strip()


def si_factor(sig: Signal, kind: str) -> float:
    """Factor from the signal's physical unit to SI for a quantity of ``kind``."""
    if kind == "any":
        return 1.0
    units = UNITS[kind]
    unit = unit_of(sig)
    if unit not in units:
        allowed = ", ".join(repr(u) for u in units)
        raise DbcError(f"the DBC gives it unit {unit!r}: expected a {kind.replace('_', ' ')} unit, one of {allowed}")
    return units[unit]


def thruster_unit(sig: Signal) -> str:
    """How a thruster signal is fed: 'normalised' ([-1, 1]), 'percent' or 'pwm_us'."""
    unit = unit_of(sig)
    if unit not in THRUSTER_UNITS:
        allowed = ", ".join(repr(u) for u in THRUSTER_UNITS)
        raise DbcError(f"the DBC gives it unit {unit!r}: expected a thruster setpoint unit, one of {allowed}")
    return THRUSTER_UNITS[unit]


def physical_range(sig: Signal) -> tuple[float, float]:
    """The signal's [minimum, maximum] from the DBC; where the DBC leaves a bound open
    (cantools reads ``[0|0]`` as open), what the signal's raw bits can carry."""
    if sig.is_signed:
        raw_lo, raw_hi = -(2 ** (sig.length - 1)), 2 ** (sig.length - 1) - 1
    else:
        raw_lo, raw_hi = 0, 2**sig.length - 1
    a, b = raw_lo * sig.scale + sig.offset, raw_hi * sig.scale + sig.offset
    lo = min(a, b) if sig.minimum is None else sig.minimum
    hi = max(a, b) if sig.maximum is None else sig.maximum
    return float(lo), float(hi)


def initial_value(sig: Signal) -> float:
    """The signal's DBC start value (GenSigStartValue) in physical units, 0 where it has none.

    Computed from the raw start value: cantools gives ``Signal.initial`` as the choice (a
    ``NamedSignalValue``, not a number) when the start value is one of the signal's choices.
    """
    if sig.raw_initial is None:
        return 0.0
    return float(sig.raw_initial * sig.scale + sig.offset)


def cycle_time_s(msg: Message) -> float | None:
    """The DBC's GenMsgCycleTime of a message, in seconds, when it declares one."""
    return None if not msg.cycle_time else msg.cycle_time / 1000.0
