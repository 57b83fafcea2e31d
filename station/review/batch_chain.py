"""The batch's thrust chain after the controller as one compiled loop, for speed: the trip
latch, the roll/pitch leveller, the station's allocator and its thruster map.

At 1,000 vehicles these steps of :func:`station.review.batch.run_batch` made ~50 numpy calls
a tick (the allocator's einsums, the saturated rows' group scaling, the null-space bias, the
inverse curve's np.interp): about 0.5 ms. :mod:`station.review.batch_chain_numba` does the
same operations row by row in one call, so the same bits
(tests/station/review/test_batch_chain.py pins it against Allocator.allocate,
ThrusterMap.normalised and level_moments, saturated and tripped rows included).

It reads the allocator's and the map's tables as the station built them (thruster_chain), so
any weights, priority groups and null-space bias are the station's; it stands aside for a
thruster map with dead-band hysteresis (stateful per thruster) and where numba is missing.
"""

from __future__ import annotations

import numpy as np

from sim.batch_kernel import AVAILABLE
from station.allocation import Allocator
from station.control.level import LevelGains
from station.thruster_map import ThrusterMap


def fits(allocator: Allocator, thruster_map: ThrusterMap) -> bool:
    """Whether the compiled chain does exactly what ``allocator`` and ``thruster_map`` do."""
    return AVAILABLE and thruster_map.hysteresis_n == 0.0 and thruster_map.n_thrusters == allocator.n_thrusters


class CompiledChain:
    """The trip latch, leveller (None: off), allocation and thruster map of a batch tick."""

    def __init__(self, allocator: Allocator, thruster_map: ThrusterMap, level: LevelGains | None) -> None:
        if not fits(allocator, thruster_map):
            raise ValueError("CompiledChain: expected a thruster map without hysteresis and numba installed")
        n = allocator.n_thrusters
        self.level_on = level is not None
        gains = level or LevelGains()
        self.level = np.array([gains.roll_kp, gains.roll_kd, gains.pitch_kp, gains.pitch_kd, gains.moment_limit_n_m])
        self.rows = np.ascontiguousarray(allocator.rows, dtype=np.int64)
        self.pinv_t = np.ascontiguousarray(allocator.pseudo_inverse.T)
        groups = allocator.groups
        self.group_sizes = np.array([len(g) for g in groups], dtype=np.int64)
        self.group_rows = np.zeros((len(groups), 6), dtype=np.int64)
        self.group_blocks = np.zeros((len(groups), 6, n))
        for g, columns in enumerate(groups):  # Allocator._group_maps: tau's rows, B_w^+ columns transposed
            self.group_rows[g, : len(columns)] = allocator.rows[columns]
            self.group_blocks[g, : len(columns)] = allocator.pseudo_inverse[:, columns].T
        self.lo, self.hi = np.array(allocator.f_min_n), np.array(allocator.f_max_n)
        self.lo_at, self.hi_at = allocator.saturation_thresholds_n
        self.bias = np.array(allocator.bias)
        self.has_bias = bool(np.any(self.bias != 0.0))
        xp, fp = thruster_map.inverse_table
        self.inverse_thrust, self.inverse_command = xp, fp
        with np.errstate(divide="ignore", invalid="ignore"):  # np.interp's slopes (a repeated 0 N: never used)
            self.slopes = (fp[1:] - fp[:-1]) / (xp[1:] - xp[:-1])
        self.sign = np.array(thruster_map.sign)

    def step(self, force: np.ndarray, attitude: np.ndarray, tripped: np.ndarray) -> tuple[np.ndarray, ...]:
        """(latched force (N, 4), commands (N, n), saturated (N, n)) for the controller's
        ``force`` (N, 4) and the estimator's ``attitude`` (N, 4: roll, pitch, their rates);
        ``tripped`` (N,) latches in place."""
        from station.review import batch_chain_numba  # numba is imported with the first step

        rows, n = force.shape[0], self.lo.shape[0]
        force_out = np.empty((rows, 4))
        commands = np.empty((rows, n))
        saturated = np.empty((rows, n), dtype=np.bool_)
        batch_chain_numba.chain_step(
            np.ascontiguousarray(force, dtype=float), np.ascontiguousarray(attitude, dtype=float), tripped,
            self.level, self.level_on, self.rows, self.pinv_t, self.group_rows, self.group_sizes, self.group_blocks,
            self.lo, self.hi, self.lo_at, self.hi_at, self.bias, self.has_bias, self.inverse_thrust,
            self.inverse_command, self.slopes, self.sign, force_out, commands, saturated,
        )
        return force_out, commands, saturated
