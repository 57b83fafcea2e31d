"""Servo outputs of the simulated autopilot and the wiring from servos to the plant's thrusters
(see :mod:`sim.ardusub.settings` for SERVOn_FUNCTION, wiring and MOT_n_DIRECTION)."""

from __future__ import annotations

import numpy as np

from sim.ardusub.mixer import PWM_RANGE_US, PWM_TRIM_US
from sim.ardusub.settings import MOTOR_FUNCTION_BASE, N_SERVOS, RCIN_FUNCTION_BASE, ArduSubSettings
from vehicle.params import VehicleParams

N_MOTOR_FUNCTIONS = 12
N_RCIN_FUNCTIONS = 16


def is_motor(function: int) -> bool:
    return MOTOR_FUNCTION_BASE <= function < MOTOR_FUNCTION_BASE + N_MOTOR_FUNCTIONS


def is_rcin(function: int) -> bool:
    return RCIN_FUNCTION_BASE <= function < RCIN_FUNCTION_BASE + N_RCIN_FUNCTIONS


class ServoOutputs:
    """SERVOn_FUNCTION routing and the servo -> thruster wiring, checked against the vehicle."""

    def __init__(self, settings: ArduSubSettings, factors: np.ndarray, vehicle: VehicleParams) -> None:
        self.functions = settings.resolved_servo_functions()
        n_thr = vehicle.n_thrusters
        self.n_thrusters = n_thr
        self.wiring = settings.wiring if settings.wiring is not None else tuple(range(min(len(self.functions), n_thr)))
        n_motors = len(factors)
        used = {f - MOTOR_FUNCTION_BASE for f in self.functions if is_motor(f)}
        if used and n_motors != n_thr:
            raise ValueError(
                f"FRAME_CONFIG {settings.frame_config} has {n_motors} motors but the vehicle has "
                f"{n_thr} thrusters: expected FRAME_CONFIG 1 for 6 thrusters, 2 for 8"
            )
        if any(m >= n_motors for m in used):
            raise ValueError(f"SERVOn_FUNCTION names motor {max(used) + 1}, the frame has {n_motors}")
        if len(self.wiring) > len(self.functions):
            raise ValueError(f"wiring has {len(self.wiring)} entries for {len(self.functions)} servo outputs")
        if any(not 0 <= t < n_thr for t in self.wiring) or len(set(self.wiring)) != len(self.wiring):
            raise ValueError(f"wiring = {self.wiring}: expected distinct thruster indices 0..{n_thr - 1}")
        self.directions = self._directions(settings, factors, vehicle)

    def _directions(self, settings: ArduSubSettings, factors: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
        """MOT_n_DIRECTION: as given, else +1 (the firmware default)."""
        directions = np.ones(len(factors))
        if settings.motor_directions is not None:
            given = settings.motor_directions[: len(factors)]
            directions[: len(given)] = given
        return directions

    def servo_us(self, motor_us: np.ndarray, rc_us: tuple[int, ...]) -> tuple[int, ...]:
        """Pulse width of each of the 16 servo outputs (0 = no pulse)."""
        out = [0] * N_SERVOS
        for servo, function in enumerate(self.functions):
            if is_motor(function):
                out[servo] = int(motor_us[function - MOTOR_FUNCTION_BASE])
            elif is_rcin(function):
                out[servo] = rc_us[function - RCIN_FUNCTION_BASE]
        return tuple(out)

    def thruster_commands(self, servo_us: tuple[int, ...]) -> np.ndarray:
        """Normalised ESC command of each vehicle-file thruster, (pulse - 1500) / 400; 0 without a pulse."""
        commands = np.zeros(self.n_thrusters)
        for servo, thruster in enumerate(self.wiring):
            pulse = servo_us[servo]
            commands[thruster] = 0.0 if pulse <= 0 else (pulse - PWM_TRIM_US) / PWM_RANGE_US
        return commands
