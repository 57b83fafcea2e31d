"""ArduSub's motor factor tables, and which way each motor pushes for a pulse above 1500 us.

Source: ArduPilot/ardupilot ``libraries/AP_Motors/AP_Motors6DOF.cpp``, ``setup_motors()``
(``add_motor_raw_6dof(motor, roll, pitch, yaw, throttle, forward, lateral, testing_order)``),
unchanged across ArduSub 4.x; ArduSub SITL (``libraries/SITL/SIM_Submarine.cpp``) uses the same
tables as its thruster geometry. A copy of the numbers lives in ``tests/data/ardusub/`` and a
test holds this module to it.

Conventions (FRD body frame), as SITL turns a row into a push: ``linear = (forward, lateral,
-throttle)`` and ``rotational = (roll, pitch, yaw)``; so a positive output of motor 1 of
VECTORED_6DOF pushes aft and to starboard and turns the vehicle to starboard, and every
vertical (throttle factor -1) pushes down.

Passthrough (SERVOn_FUNCTION = RCINn, 51..66): the RC pulse goes to servo n untouched, the
mixer and MOT_n_DIRECTION bypassed. ArduSub multiplies a motor's output by MOT_n_DIRECTION
(+1/-1) before it becomes a pulse so that "output > 0" pushes along the table row on the real
vehicle; a pulse above 1500 us on servo n therefore pushes along ``row_n * MOT_n_DIRECTION``.
Pure data and arithmetic, shared by the MAVLink driver (which checks passthrough directions with
it) and the simulated ArduSub (whose thrusters push by it); it imports nothing of ours.
"""

from __future__ import annotations

import math

FACTOR_COLUMNS = ("roll", "pitch", "yaw", "throttle", "forward", "lateral")
Row = tuple[float, float, float, float, float, float]

# SUB_FRAME_VECTORED (FRAME_CONFIG = 1): standard BlueROV2, 6 thrusters.
VECTORED: tuple[Row, ...] = (
    (0.0, 0.0, 1.0, 0.0, -1.0, 1.0),
    (0.0, 0.0, -1.0, 0.0, -1.0, -1.0),
    (0.0, 0.0, -1.0, 0.0, 1.0, 1.0),
    (0.0, 0.0, 1.0, 0.0, 1.0, -1.0),
    (1.0, 0.0, 0.0, -1.0, 0.0, 0.0),
    (-1.0, 0.0, 0.0, -1.0, 0.0, 0.0),
)
# SUB_FRAME_VECTORED_6DOF (FRAME_CONFIG = 2): BlueROV2 Heavy, 8 thrusters.
VECTORED_6DOF: tuple[Row, ...] = (
    (0.0, 0.0, 1.0, 0.0, -1.0, 1.0),
    (0.0, 0.0, -1.0, 0.0, -1.0, -1.0),
    (0.0, 0.0, -1.0, 0.0, 1.0, 1.0),
    (0.0, 0.0, 1.0, 0.0, 1.0, -1.0),
    (1.0, -1.0, 0.0, -1.0, 0.0, 0.0),
    (-1.0, -1.0, 0.0, -1.0, 0.0, 0.0),
    (1.0, 1.0, 0.0, -1.0, 0.0, 0.0),
    (-1.0, 1.0, 0.0, -1.0, 0.0, 0.0),
)
FRAMES: dict[int, tuple[Row, ...]] = {1: VECTORED, 2: VECTORED_6DOF}
# AP_Motors6DOF.h sub_frame_t
FRAME_NAMES = {0: "BLUEROV1", 1: "VECTORED", 2: "VECTORED_6DOF", 3: "VECTORED_6DOF_90DEG",
               4: "SIMPLEROV_3", 5: "SIMPLEROV_4", 6: "SIMPLEROV_5", 7: "CUSTOM"}

# SERVOn_FUNCTION values (ArduPilot SRV_Channel::Aux_servo_function_t)
MOTOR_FUNCTION_BASE = 33  # Motor1 .. Motor12 = 33 .. 44
RCIN_FUNCTION_BASE = 51  # RCIN1 .. RCIN16 = 51 .. 66
N_MOTOR_FUNCTIONS = 12
N_RCIN_FUNCTIONS = 16


def frame_name(frame_config: int) -> str:
    return FRAME_NAMES.get(frame_config, f"FRAME_CONFIG {frame_config}")


def factor_rows(frame_config: int) -> tuple[Row, ...]:
    """The motor factor rows of a FRAME_CONFIG value; ValueError for a frame not tabulated here."""
    try:
        return FRAMES[frame_config]
    except KeyError:
        raise ValueError(
            f"FRAME_CONFIG = {frame_config} ({frame_name(frame_config)}): expected 1 (VECTORED) or 2 (VECTORED_6DOF)"
        ) from None


def motor_function(function: int) -> int | None:
    """The motor number (1-based) of a SERVOn_FUNCTION Motor1..Motor12, else None."""
    n = function - MOTOR_FUNCTION_BASE + 1
    return n if 1 <= n <= N_MOTOR_FUNCTIONS else None


def rcin_function(function: int) -> int | None:
    """The RC channel (1-based) of a SERVOn_FUNCTION RCIN1..RCIN16, else None."""
    n = function - RCIN_FUNCTION_BASE + 1
    return n if 1 <= n <= N_RCIN_FUNCTIONS else None


def function_name(function: int) -> str:
    """SERVOn_FUNCTION as ArduPilot names it: 33 -> "Motor1", 51 -> "RCIN1", 0 -> "Disabled"."""
    if (m := motor_function(function)) is not None:
        return f"Motor{m}"
    if (c := rcin_function(function)) is not None:
        return f"RCIN{c}"
    return "Disabled" if function == 0 else f"function {function}"


def push(row: Row) -> tuple[float, float, float]:
    """The FRD unit vector a positive output of the motor pushes along: (forward, lateral, -throttle)."""
    x, y, z = row[4], row[5], -row[3]
    norm = math.sqrt(x * x + y * y + z * z)
    if norm == 0.0:
        raise ValueError(f"motor factors {row}: no linear push")
    return x / norm, y / norm, z / norm


def turns(row: Row) -> tuple[float, float, float]:
    """The (roll, pitch, yaw) factors: the signs of the moments (K, M, N) of a positive output."""
    return row[0], row[1], row[2]


def pulse_push(row: Row, direction: int) -> tuple[float, float, float]:
    """Where a pulse above 1500 us pushes in passthrough: the row's push times MOT_n_DIRECTION."""
    x, y, z = push(row)
    return x * direction, y * direction, z * direction


def push_words(vector: tuple[float, float, float], threshold: float = 0.2) -> str:
    """A push vector in words: "aft and to starboard", "down"."""
    names = (("forward", "aft"), ("to starboard", "to port"), ("down", "up"))
    words = [pos if v > 0 else neg for v, (pos, neg) in zip(vector, names) if abs(v) >= threshold]
    return " and ".join(words) or "nowhere"
