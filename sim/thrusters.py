"""Thrusters: normalised command -> thrust (N) -> body wrench.

Chain per thruster: the command is clipped to [-1, 1]; the ``reversed`` flag negates it (a
propeller or ESC of the other hand); a first-order lag with the thruster's time constant
acts on that *command* (the motor speed cannot jump); the static T200 bollard curve maps
the lagged command to thrust (``np.interp`` over the table, deadband included), saturating
at the table's ends. The wrench is tau = B f with B the (6, n) allocation matrix.

Lagging the command rather than the thrust keeps the curve's deadband and its nonlinearity
in the transient (a step from 0 to 0.5 does not produce thrust until the lagged command
leaves the deadband). The lag is integrated exactly for a command held over the step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from vehicle.params import ThrustCurve, ThrusterParams


def curve_thrust(command: ArrayLike, curve: ThrustCurve) -> np.ndarray:
    """Static thrust (N) of the curve at a normalised command, any shape; saturates at the
    table's ends (np.interp holds the end values)."""
    return np.asarray(np.interp(np.asarray(command, dtype=float), curve.command, curve.thrust_n))


def lag_response(
    start: ArrayLike, target: ArrayLike, elapsed_s: ArrayLike, time_constant_s: ArrayLike
) -> np.ndarray:
    """Exact first-order lag under a held target: target + (start - target) exp(-t / tau)."""
    start, target = np.asarray(start, dtype=float), np.asarray(target, dtype=float)
    return target + (start - target) * np.exp(-np.asarray(elapsed_s) / np.asarray(time_constant_s))


class ThrusterBank:
    """The n thrusters of one vehicle, or of N vehicles sharing a layout (batch shape (N, n)).

    State: the lagged command of each thruster (normalised, after the reversed flag).
    """

    def __init__(
        self,
        thrusters: Sequence[ThrusterParams],
        curve: ThrustCurve,
        allocation: np.ndarray,
        *,
        batch: int | None = None,
        time_constants_s: np.ndarray | None = None,
    ) -> None:
        n = len(thrusters)
        allocation = np.asarray(allocation, dtype=float)
        if allocation.shape != (6, n):
            raise ValueError(f"allocation matrix has shape {allocation.shape}: expected (6, {n})")
        self.curve = curve
        self.allocation = allocation
        self._allocation_t = np.ascontiguousarray(allocation.T)
        self._curve_command = np.asarray(curve.command, dtype=float)
        self._curve_thrust = np.asarray(curve.thrust_n, dtype=float)
        self._shape = (n,) if batch is None else (batch, n)
        self._sign = np.where([t.reversed for t in thrusters], -1.0, 1.0)
        tc = (
            np.array([t.time_constant_s for t in thrusters], dtype=float)
            if time_constants_s is None
            else time_constants_s
        )
        self._tc = np.broadcast_to(np.asarray(tc, dtype=float), self._shape).copy()
        if np.any(self._tc <= 0.0):
            raise ValueError("thruster time constants must be > 0 s")
        self._commands = np.zeros(self._shape)
        self._target = np.zeros(self._shape)  # after the reversed flag
        self._lagged = np.zeros(self._shape)
        self._decay_key: tuple[float, int] | None = None
        self._decay_mid = self._decay_end = np.ones(self._shape)

    @property
    def commands(self) -> np.ndarray:
        """The commands last set, clipped to [-1, 1], before the reversed flag."""
        return self._commands.copy()

    @property
    def lagged_command(self) -> np.ndarray:
        """The lagged command each thruster is at now (after the reversed flag)."""
        return self._lagged.copy()

    @property
    def thrust_n(self) -> np.ndarray:
        """Thrust (N) along each thruster's direction now."""
        return np.interp(self._lagged, self._curve_command, self._curve_thrust)

    def set_commands(self, normalised: ArrayLike) -> None:
        if type(normalised) is tuple and len(self._shape) == 1:  # one vehicle: a driver's command tuple
            self._set_one(normalised)
            return
        cmd = np.asarray(normalised, dtype=float)
        if cmd.shape != self._shape:
            raise ValueError(f"commands have shape {cmd.shape}: expected {self._shape}")
        if not np.all(np.isfinite(cmd)):
            raise ValueError("commands contain NaN or infinity: expected finite values in [-1, 1]")
        self._commands = np.minimum(np.maximum(cmd, -1.0), 1.0)  # = np.clip for finite values, cheaper
        self._target = self._commands * self._sign

    def _set_one(self, normalised: tuple[float, ...]) -> None:
        """set_commands for one vehicle in floats: the same checks and the same values
        (np.maximum / np.minimum against -1 and 1 keep x when it is within, a tie included;
        times the sign, +-1.0, exact either way)."""
        if len(normalised) != self._shape[0]:
            raise ValueError(f"commands have shape ({len(normalised)},): expected {self._shape}")
        clipped = []
        for x in normalised:
            x = float(x)
            if not math.isfinite(x):
                raise ValueError("commands contain NaN or infinity: expected finite values in [-1, 1]")
            clipped.append(-1.0 if x < -1.0 else (1.0 if x > 1.0 else x))
        self._commands = commands = np.array(clipped)
        self._target = commands * self._sign

    def advance(self, step_s: float, count: int) -> np.ndarray:
        """Advance ``count`` steps of ``step_s`` under the held command.

        Returns the wrench (count, ..., 6) to hold over each step: the thrust evaluated at
        the lagged command in the middle of the step (second-order accurate for the lag).
        """
        if self._decay_key != (step_s, count):  # the same split recurs every tick: cache exp()
            mid = ((np.arange(count) + 0.5) * step_s).reshape((count,) + (1,) * len(self._shape))
            self._decay_mid = lag_response(1.0, 0.0, mid, self._tc)
            self._decay_end = lag_response(1.0, 0.0, count * step_s, self._tc)
            self._decay_key = (step_s, count)
        target = self._target
        gap = self._lagged - target
        lagged_mid = target + gap * self._decay_mid
        self._lagged = target + gap * self._decay_end
        thrust = np.interp(lagged_mid, self._curve_command, self._curve_thrust)
        if len(self._shape) == 1:  # one vehicle
            return thrust @ self._allocation_t
        # a batch: einsum, not @, so each vehicle gets the same bits whatever the batch size (a
        # BLAS matmul's result depends on the shape in the last bit)
        return np.einsum("...j,ji->...i", thrust, self._allocation_t)
