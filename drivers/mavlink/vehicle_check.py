"""The station's vehicle file against the vehicle's own parameters: which way each ESC pushes.

In passthrough (``output = "passthrough"``) the station drives each thruster's ESC by its RC
channel and the vehicle file alone decides the sign of every pulse. The vehicle knows better:
SERVOn_FUNCTION says which RC channel reaches servo n (RCINc = 50 + c), FRAME_CONFIG which
factor row belongs to servo n, and MOT_n_DIRECTION how that motor is wired, so a pulse above
1500 us on servo n pushes along ``row_n * MOT_n_DIRECTION`` (:mod:`vehicle.ardusub_frames`).

:func:`check_passthrough` compares, per thruster, that push with the one the file expects (its
``direction``, negated when ``reversed``): the same way round is ``ok``; exactly the other way
round (push and every moment the factors name) is ``opposite`` and the fix is the other
``reversed`` value; a push across the row or a moment against it is ``geometry`` (the thruster
does not sit where the motor does: ``thruster_channels`` or the ESC wiring), and a channel that
reaches no motor servo is ``unmapped``. Pure functions of the file and the parameter values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

from vehicle.ardusub_frames import (
    FRAMES,
    Row,
    factor_rows,
    frame_name,
    function_name,
    pulse_push,
    push_words,
    rcin_function,
    turns,
)
from vehicle.params import VehicleParams

N_CHECKED = 8  # MOT_1..8_DIRECTION and SERVO1..8_FUNCTION (the largest tabulated frame has 8 motors)
PARAM_NAMES: tuple[str, ...] = (
    "FRAME_CONFIG",
    *(f"MOT_{n}_DIRECTION" for n in range(1, N_CHECKED + 1)),
    *(f"SERVO{n}_FUNCTION" for n in range(1, N_CHECKED + 1)),
)
ALIGNED_COS = 0.5  # |cos| of the angle between the two pushes needed to call them the same line
MOMENT_EPS = 1e-6

Verdict = Literal["ok", "opposite", "geometry", "unmapped"]


@dataclass(frozen=True, slots=True)
class ThrusterCheck:
    """One thruster of the file against the servo its channel reaches.

    file_push: the FRD unit vector the file says a pulse above 1500 us pushes along
    (direction, negated when reversed); vehicle_push: the same from the vehicle's
    parameters, None when the channel reaches no motor.
    """

    index: int
    name: str
    channel: int
    servo: int | None
    motor_direction: int | None
    reversed: bool
    file_push: tuple[float, float, float]
    vehicle_push: tuple[float, float, float] | None
    verdict: Verdict
    reason: str = ""

    @property
    def corrected_line(self) -> str:
        """The ``reversed = ...`` line that makes the file agree (for ``opposite``)."""
        return f"reversed = {'false' if self.reversed else 'true'}"

    def text(self, frame_config: int) -> str:
        where = f"{self.name} on RC{self.channel}"
        file_says = (f"the file says a pulse above 1500 us pushes it {push_words(self.file_push)} "
                     f"(direction with reversed = {str(self.reversed).lower()}: {_vec(self.file_push)})")
        if self.vehicle_push is None or self.servo is None:
            return f"{where}: {self.reason}"
        vehicle_says = (f"the vehicle says {push_words(self.vehicle_push)} ({_vec(self.vehicle_push)}: "
                        f"SERVO{self.servo} = {frame_name(frame_config)} motor {self.servo}, "
                        f"MOT_{self.servo}_DIRECTION = {self.motor_direction:+d})")
        head = f"{where} -> SERVO{self.servo}: {file_says}; {vehicle_says}"
        if self.verdict == "ok":
            return f"{head}: as the file says"
        if self.verdict == "opposite":
            return f"{head}: opposite; correct the file's [[thrusters]] {self.name}: {self.corrected_line}"
        return f"{head}: {self.reason}"


@dataclass(frozen=True, slots=True)
class VehicleCheck:
    """The comparison as a whole: frame-level problems and one entry per thruster."""

    frame_config: int | None
    problems: tuple[str, ...]
    thrusters: tuple[ThrusterCheck, ...]

    @property
    def consistent(self) -> bool:
        return not self.problems and all(t.verdict == "ok" for t in self.thrusters)

    def blockers(self) -> tuple[str, ...]:
        """One readable line per reason arming must be refused (empty when consistent)."""
        fc = self.frame_config if self.frame_config is not None else -1
        return self.problems + tuple(t.text(fc) for t in self.thrusters if t.verdict != "ok")

    def lines(self) -> list[str]:
        """Every thruster, agreeing or not, then the frame-level problems."""
        fc = self.frame_config if self.frame_config is not None else -1
        return [t.text(fc) for t in self.thrusters] + list(self.problems)

    def corrected_lines(self) -> list[str]:
        return [f"{t.name}: {t.corrected_line}" for t in self.thrusters if t.verdict == "opposite"]


def _vec(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x + 0.0:+.2f}" for x in v) + ")"  # + 0.0: no "-0.00"


def _int_param(params: Mapping[str, float], name: str) -> int | None:
    value = params.get(name)
    if value is None or not math.isfinite(value) or value != round(value):
        return None
    return int(round(value))


def missing(params: Mapping[str, float], names: Sequence[str] = PARAM_NAMES) -> list[str]:
    return [n for n in names if n not in params]


def _cross(r: Sequence[float], e: Sequence[float]) -> tuple[float, float, float]:
    return (r[1] * e[2] - r[2] * e[1], r[2] * e[0] - r[0] * e[2], r[0] * e[1] - r[1] * e[0])


def compare_thruster(
    position_m: Sequence[float], file_push: tuple[float, float, float], row: Row, motor_direction: int
) -> tuple[Verdict, str]:
    """``ok``/``opposite``/``geometry`` for a thruster at ``position_m`` whose pulse above 1500 us
    pushes along ``file_push`` (per the file), driving the motor of ``row``."""
    vehicle = pulse_push(row, motor_direction)
    norm = math.sqrt(sum(x * x for x in file_push))
    cos = sum(a * b for a, b in zip(file_push, vehicle)) / norm if norm > 0 else 0.0
    if abs(cos) < ALIGNED_COS:
        return "geometry", (
            "the two pushes are not along one line, no `reversed` flag fixes that: check thruster_channels "
            "(which RC channel drives which thruster) and the ESC wiring"
        )
    sign = 1.0 if cos > 0 else -1.0
    moment = _cross(position_m, file_push)
    for axis, want, got in zip(("roll", "pitch", "yaw"), turns(row), moment):
        if want != 0.0 and not (got * sign * want * motor_direction > MOMENT_EPS):
            return "geometry", (
                f"the file's thruster {'turns' if abs(got) > MOMENT_EPS else 'does not turn'} the vehicle in {axis} "
                f"{'against' if abs(got) > MOMENT_EPS else 'as'} the motor's factors say: it does not sit where "
                "this motor does; check thruster_channels and the ESC wiring"
            )
    return ("ok" if sign > 0 else "opposite"), ""


def check_passthrough(
    vehicle: VehicleParams, thruster_channels: Sequence[int], params: Mapping[str, float]
) -> VehicleCheck:
    """The file's thrusters on ``thruster_channels`` against FRAME_CONFIG, MOT_n_DIRECTION and
    SERVOn_FUNCTION as the vehicle reports them (missing names count as problems)."""
    problems: list[str] = []
    absent = missing(params)
    if absent:
        problems.append(f"vehicle parameters not read: {', '.join(absent)}")
    frame = _int_param(params, "FRAME_CONFIG")
    rows: tuple[Row, ...] = ()
    if frame is None:
        if "FRAME_CONFIG" in params:
            problems.append(f"FRAME_CONFIG = {params['FRAME_CONFIG']}: expected an integer frame number")
    elif frame not in FRAMES:
        problems.append(
            f"FRAME_CONFIG = {frame} ({frame_name(frame)}): the station knows the thruster directions of "
            "1 (VECTORED) and 2 (VECTORED_6DOF) only"
        )
    else:
        rows = factor_rows(frame)
        if len(rows) != vehicle.n_thrusters:
            problems.append(
                f"FRAME_CONFIG = {frame} ({frame_name(frame)}) has {len(rows)} motors, vehicle file "
                f"{vehicle.name!r} {vehicle.n_thrusters} thrusters"
            )
    servo_functions = {n: _int_param(params, f"SERVO{n}_FUNCTION") for n in range(1, len(rows) + 1)}
    directions: dict[int, int] = {}
    for n in range(1, len(rows) + 1):
        name = f"MOT_{n}_DIRECTION"
        d = _int_param(params, name)
        if d in (-1, 1):
            directions[n] = d
        elif name in params:
            problems.append(f"{name} = {params[name]}: expected -1 or 1")
    checks = []
    for i, (thruster, channel) in enumerate(zip(vehicle.thrusters, thruster_channels, strict=True)):
        sign = -1.0 if thruster.reversed else 1.0
        file_push = (thruster.direction[0] * sign, thruster.direction[1] * sign, thruster.direction[2] * sign)
        servos = [n for n, f in servo_functions.items() if f is not None and rcin_function(f) == channel]
        base = dict(index=i, name=thruster.name, channel=channel, reversed=thruster.reversed, file_push=file_push)
        if not rows:
            continue
        if len(servos) != 1:
            listing = ", ".join(
                f"SERVO{n}_FUNCTION = {f} ({function_name(f)})" if f is not None else f"SERVO{n}_FUNCTION unknown"
                for n, f in servo_functions.items()
            )
            reason = (f"RC{channel} reaches {'no' if not servos else len(servos)} motor servos "
                      f"({listing}): expected exactly one SERVOn_FUNCTION = RCIN{channel} ({50 + channel})")
            checks.append(ThrusterCheck(**base, servo=None, motor_direction=None,  # type: ignore[arg-type]
                                        vehicle_push=None, verdict="unmapped", reason=reason))
            continue
        servo = servos[0]
        direction = directions.get(servo)
        if direction is None:
            continue  # reported above as missing or invalid
        row = rows[servo - 1]
        verdict, reason = compare_thruster(thruster.position_m, file_push, row, direction)
        checks.append(ThrusterCheck(**base, servo=servo, motor_direction=direction,  # type: ignore[arg-type]
                                    vehicle_push=pulse_push(row, direction), verdict=verdict, reason=reason))
    return VehicleCheck(frame, tuple(problems), tuple(checks))


def check_manual_control(params: Mapping[str, float]) -> VehicleCheck:
    """With MANUAL_CONTROL output ArduSub's mixer must reach the ESCs: a motor servo set to RCIN
    passthrough would follow the RC overrides ArduSub makes of the sticks instead. Parameters
    not (yet) read are not a problem here."""
    frame = _int_param(params, "FRAME_CONFIG")
    problems = []
    n = len(FRAMES[frame]) if frame in FRAMES else N_CHECKED
    for servo in range(1, n + 1):
        f = _int_param(params, f"SERVO{servo}_FUNCTION")
        if f is not None and rcin_function(f) is not None:
            problems.append(
                f"SERVO{servo}_FUNCTION = {f} ({function_name(f)}): with output = manual_control ArduSub's "
                f"mixer must drive the ESCs (Motor{servo} = {32 + servo}); for RCIN passthrough set output = passthrough"
            )
    return VehicleCheck(frame, tuple(problems), ())
