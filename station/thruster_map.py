"""Thrust (N) -> normalised command and PWM (us), through the inverse bollard thrust curve.

The curve (``vehicle.params.ThrustCurve``) maps a normalised command c in [-1, 1] (PWM =
1500 + 400 c) to thrust T(c), zero through the deadband. The inverse is taken on its two
monotone branches with ``np.interp``:

- thrust 0 -> command 0 exactly (neutral, not the deadband edge);
- thrust > 0 -> on the branch from the upper deadband edge (the last zero-thrust command)
  to full forward, so a tiny positive thrust maps just outside the deadband;
- thrust < 0 -> likewise from the lower deadband edge to full reverse;
- beyond the curve's range -> the end command (+-1).

Dead-band hysteresis (``hysteresis_n`` > 0; off in the station by default, DEADBAND_HYSTERESIS_N):
the plain inverse maps any tiny thrust to a dead-band edge, so a demand that dithers around
zero while holding (sensor noise through the law) flips the ESC between the two edges
(1472 <-> 1528 us on the T200) several times a second. With hysteresis each thruster
remembers the branch (forward or reverse) it is on and leaves it only when the demand goes
beyond ``hysteresis_n`` newtons the other way; a demand on the wrong side of zero but inside
the band is sent as the current branch's dead-band edge, which produces no thrust (the same
zero the dead band would give) and no flip; a demand of exactly 0 N is still neutral. :meth:`ThrusterMap.normalised` is then stateful
(one state per thruster and batch row, reset by :meth:`ThrusterMap.reset` or a change of
shape); with ``hysteresis_n = 0`` it is the stateless inverse above.

A thruster with ``reversed=True`` spins the other way for a positive command, so the thrust
along its direction is T(-c) (the ``vehicle.params`` convention: the flag applies to the command
before the curve). Its command is therefore the curve's inverse with the sign flipped, and
its thrust limits along its direction are those of the curve itself.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence

import numpy as np

from vehicle.params import ThrustCurve

PWM_NEUTRAL_US = 1500
PWM_RANGE_US = 400
PWM_MIN_US = 1100
PWM_MAX_US = 1900
# Off by default, by measurement: holding depth in a 0.1 m/s current without the allocator's
# null-space bias, 0 / 0.5 / 1 / 1.5 / 2 N gave 15 / 4.3 / 1.3 / 0.2 / 0 neutral flips per second
# at worst, but a band is a dead zone per thruster (1.5 N: a pool_box turn overshot by 40 deg),
# and it holds the dead-band edge of the station's curve on the wrong side of zero: against the
# simulated ArduSub in passthrough, whose ESCs are not exactly the file's, 0.5 N broke the
# heading hold (tests/drivers/mavlink/test_mav_closed_loop.py). The null-space bias
# (station.allocation, 2 N) does the work instead on vehicles with a null space; a vehicle
# without one can set a band here (thruster_chain(hysteresis_n=...)).
DEADBAND_HYSTERESIS_N = 0.0
_TINY_N = 1e-9


def _branch(thrust: np.ndarray, command: np.ndarray, edge_command: float) -> tuple[np.ndarray, np.ndarray]:
    """(thrust, command) of one branch starting at (0, edge_command), thrust strictly increasing
    in magnitude; where the curve has a plateau the command closest to the deadband wins."""
    order = np.argsort(np.abs(command - edge_command), kind="stable")
    magnitude = np.abs(thrust[order])
    values, first = np.unique(magnitude, return_index=True)
    commands = command[order][first]
    xp = np.concatenate(([0.0], values[values > 0.0]))
    fp = np.concatenate(([edge_command], commands[values > 0.0]))
    return xp, fp


class ThrusterMap:
    """Inverse thrust curve and PWM map for ``len(reversed)`` identical thrusters."""

    def __init__(
        self,
        curve: ThrustCurve,
        reversed: Sequence[bool],  # noqa: A002 - the params name
        *,
        hysteresis_n: float = 0.0,
    ) -> None:
        if not (np.isfinite(hysteresis_n) and hysteresis_n >= 0.0):
            raise ValueError(f"hysteresis_n = {hysteresis_n!r}: expected a finite band >= 0 N")
        self.hysteresis_n = float(hysteresis_n)
        self._branch: np.ndarray | None = None  # +1 forward, -1 reverse, 0 not chosen yet
        command = np.asarray(curve.command, dtype=float)
        thrust = np.asarray(curve.thrust_n, dtype=float)
        if command.ndim != 1 or command.shape != thrust.shape or command.size < 2:
            raise ValueError(
                f"thrust curve: expected equal-length command and thrust_n tables of at least 2 points, "
                f"got {command.shape} and {thrust.shape}"
            )
        if not (np.all(np.isfinite(command)) and np.all(np.isfinite(thrust))):
            raise ValueError("thrust curve: expected finite numbers")
        if np.any(np.diff(command) <= 0.0):
            raise ValueError("thrust curve: expected command strictly increasing")
        if np.any(np.diff(thrust) < 0.0):
            raise ValueError("thrust curve: expected thrust_n non-decreasing in command")
        if command[0] < -1.0 or command[-1] > 1.0:
            raise ValueError(f"thrust curve: expected commands within [-1, 1], got {command[0]}..{command[-1]}")
        if not (thrust[0] < 0.0 < thrust[-1]):
            raise ValueError("thrust curve: expected reverse (< 0) and forward (> 0) thrust")
        zero = np.flatnonzero(thrust == 0.0)
        if zero.size:
            lower_edge, upper_edge = float(command[zero[0]]), float(command[zero[-1]])
        else:  # no deadband: both branches start where the curve crosses zero
            lower_edge = upper_edge = float(np.interp(0.0, thrust, command))
        positive = thrust > 0.0
        negative = thrust < 0.0
        pos_thrust, pos_command = _branch(thrust[positive], command[positive], upper_edge)
        neg_thrust, neg_command = _branch(thrust[negative], command[negative], lower_edge)
        # one table for np.interp: reverse branch mirrored, then forward; thrust 0 appears
        # twice (lower edge, then upper edge), so 0+ interpolates on the forward branch, 0-
        # on the reverse one, and exactly 0 is masked to command 0 in curve_command
        self._inverse_thrust = np.concatenate((-neg_thrust[::-1], pos_thrust))
        self._inverse_command = np.concatenate((neg_command[::-1], pos_command))
        self.curve = curve
        self.deadband = (lower_edge, upper_edge)
        self.sign = np.where(np.asarray(reversed, dtype=bool), -1.0, 1.0)
        if self.sign.ndim != 1 or self.sign.size == 0:
            raise ValueError("reversed: expected one flag per thruster")
        self.sign.flags.writeable = False
        self._inverse_thrust_list: list[float] = self._inverse_thrust.tolist()
        self._inverse_command_list: list[float] = self._inverse_command.tolist()
        self._sign_list: list[float] = self.sign.tolist()
        # each segment's slope, as np.interp computes it (the same division, done once); the
        # zero-width segment between the two zero-thrust knots is never interpolated on
        xp, fp = self._inverse_thrust_list, self._inverse_command_list
        self._slopes = [(fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]) if xp[j + 1] != xp[j] else math.nan
                        for j in range(len(xp) - 1)]

    @property
    def n_thrusters(self) -> int:
        return int(self.sign.size)

    @property
    def inverse_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(thrust N, command) knots of the curve's inverse, increasing in thrust, as
        ``curve_command`` interpolates them (thrust 0 appears twice: the reverse branch's edge,
        then the forward one's). Copies."""
        return self._inverse_thrust.copy(), self._inverse_command.copy()

    def curve_command(self, thrust_n: np.ndarray) -> np.ndarray:
        """The curve's own inverse (no reversed flag): command in [-1, 1] for thrust (N), any shape."""
        f = np.asarray(thrust_n, dtype=float)
        return np.where(f == 0.0, 0.0, np.interp(f, self._inverse_thrust, self._inverse_command))

    def normalised(self, thrust_n: np.ndarray) -> np.ndarray:
        """Normalised commands (..., n) for thrusts along each thruster's direction (..., n).

        With hysteresis this advances each thruster's branch (see the module docstring).
        :meth:`commands_one` repeats this and :meth:`pwm_us` in floats for one vehicle (the
        same bits, tests/station/test_thruster_map.py): a change here is a change there."""
        f = np.asarray(thrust_n, dtype=float)
        if f.shape[-1:] != (self.n_thrusters,):
            raise ValueError(f"thrust_n: expected shape (..., {self.n_thrusters}), got {f.shape}")
        if self.hysteresis_n > 0.0:
            f = self._hysteresis(f)
        command = np.interp(f, self._inverse_thrust, self._inverse_command)
        return np.where(f == 0.0, 0.0, self.sign * command)  # exactly 0 (not -0) at zero thrust

    def _hysteresis(self, f: np.ndarray) -> np.ndarray:
        """The thrust to invert: ``f`` itself on its branch; +-0 (the branch's dead-band edge)
        where ``f`` is on the other side of zero but within the band."""
        branch = self._branch
        if branch is None or branch.shape != f.shape:
            branch = np.zeros(f.shape)
        h = self.hysteresis_n
        chosen = np.where(branch == 0.0, np.sign(f), branch)  # the first demand picks the branch
        branch = np.where(f > h, 1.0, np.where(f < -h, -1.0, chosen))
        self._branch = branch
        held = np.where(branch > 0.0, np.maximum(f, _TINY_N), np.minimum(f, -_TINY_N))
        # exactly zero stays neutral (a tripped row, an unused thruster); the branch is kept
        return np.where((branch == 0.0) | (f == 0.0), 0.0, held)

    def reset(self) -> None:
        """Forget the branches (hysteresis): the next demand picks them afresh."""
        self._branch = None

    def commands_one(self, thrust_n: Sequence[float]) -> tuple[tuple[float, ...], tuple[int, ...]]:
        """One vehicle's (normalised, pwm_us) tuples for its thrusts (N), in Python floats:
        :meth:`normalised` then :meth:`pwm_us`, the same values bit for bit
        (tests/station/test_thruster_map.py). With hysteresis, or a non-finite thrust, the
        array forms do it."""
        f = list(thrust_n)
        if len(f) != self.n_thrusters:
            raise ValueError(f"thrust_n: expected {self.n_thrusters} values, got {len(f)}")
        total = sum(f)
        if self.hysteresis_n > 0.0 or total - total != 0.0:  # NaN or inf somewhere (or an overflow)
            normalised = self.normalised(np.array(f))
            return tuple(normalised.tolist()), tuple(int(p) for p in self.pwm_us(normalised).tolist())
        xp, fp, slopes = self._inverse_thrust_list, self._inverse_command_list, self._slopes
        low, high = PWM_MIN_US, PWM_MAX_US
        commands = []
        pwm = []
        for x, sign in zip(f, self._sign_list):
            c = 0.0 if x == 0.0 else sign * _interp(x, xp, fp, slopes)
            commands.append(c)
            p = round(PWM_NEUTRAL_US + PWM_RANGE_US * c)  # an int, half to even as np.rint
            p = p if p > low else low
            pwm.append(p if p < high else high)
        return tuple(commands), tuple(pwm)

    @staticmethod
    def pwm_us(normalised: np.ndarray) -> np.ndarray:
        """ESC pulse widths: round(1500 + 400 c), clipped to 1100..1900 us, as integers."""
        pwm = np.rint(PWM_NEUTRAL_US + PWM_RANGE_US * np.asarray(normalised, dtype=float))
        return np.minimum(np.maximum(pwm, PWM_MIN_US), PWM_MAX_US).astype(np.int64)

    def thrust_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(f_min_n, f_max_n), (n,) each: the thrust range along each thruster's direction (N).

        A reversed thruster produces thrust T(-c) along its direction for command c, so over
        c in [-1, 1] its range along the direction is the curve's own range: the limits are
        the same for every thruster.
        """
        lo = np.full(self.n_thrusters, -self.curve.max_reverse_n)
        hi = np.full(self.n_thrusters, self.curve.max_forward_n)
        return lo, hi


def _interp(x: float, xp: list[float], fp: list[float], slopes: list[float]) -> float:
    """np.interp(x, xp, fp) of one finite float, numpy's algorithm (numpy/_core/src/multiarray/
    compiled_base.c, arr_interp): the segment j with xp[j] <= x < xp[j + 1], the end values
    outside, fp[j] on a knot, else slope * (x - xp[j]) + fp[j]; ``slopes[j]`` is
    (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]), numpy's own slope."""
    if x < xp[0]:
        return fp[0]
    if x > xp[-1]:
        return fp[-1]
    j = bisect.bisect_right(xp, x) - 1
    n = len(xp)
    if j >= n - 1:  # x == xp[-1]
        return fp[n - 1]
    if xp[j] == x:
        return fp[j]
    slope = slopes[j]
    value = slope * (x - xp[j]) + fp[j]
    if value != value:
        value = slope * (x - xp[j + 1]) + fp[j + 1]
        if value != value and fp[j] == fp[j + 1]:
            value = fp[j]
    return value
