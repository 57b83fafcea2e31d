"""The 6-DOF batch plant's RK4 steps as one compiled loop (numba), for speed.

:meth:`sim.rigid_body_rhs.RigidBodyRhs.stacked` and :func:`sim.integrate.rk4_step_stacked`
step the (12, N) state with ~150 numpy calls per right-hand side, each making a temporary
array; at 1,000 vehicles that was most of :meth:`sim.batch.BatchPlant.step`'s time. The
compiled loop (:mod:`sim.batch_rk4_numba`) runs the same equations for one vehicle at a time
in scalar locals, all of a tick's RK4 sub-steps and yaw wraps in one call. Every operation
is the numpy path's, on the same operands in the same order (no fast-math, so no
reassociation or fused multiply-add), and numba's sin and cos are the C library's, as
numpy's float64 sin and cos are on x86-64 without AVX-512: the same bits
(tests/sim/test_batch_kernel.py holds them equal; the numpy path stays the reference and
the fallback). This module lays out each batch's constants for it and decides whether it
can run.

Only the plain 6-DOF right-hand side is compiled (no floor contact, not the 4-DOF model:
those batches keep the numpy path). Without numba ``AVAILABLE`` is False and
:class:`sim.batch.BatchPlant` steps with numpy. The compiled code is cached in
``sim/__pycache__`` (``cache=True``): the first step in a clean checkout compiles it (about
3 s), later processes load it (about 0.35 s, plus 0.35 s to import numba); docs/bench.md.

Units: state [north, east, down (m), roll, pitch, yaw (rad), u, v, w (m/s), p, q, r (rad/s)];
wrench (N, N m); current (m/s, NED); step (s).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import numpy as np

from sim.batch_kernel_layout import (
    COL_B_ARM,
    COL_BUOYANCY,
    COL_G_ARM,
    COL_INV_HEIGHT,
    COL_K,
    COL_LIN,
    COL_MASS,
    COL_MINV,
    COL_MUNK,
    COL_QUAD,
    COL_R_G,
    COL_ROT,
    COL_WEIGHT,
    CONSTANT_ROWS,
    FLAGS,
)
from sim.rigid_body_rhs import RigidBodyRhs

# numba is a declared dependency; without it the batch steps with numpy (the same bits). It is
# imported with the compiled step, on the first KernelPlant: importing it costs ~0.35 s, which
# a station, or a process that never steps a 6-DOF batch, need not pay.
AVAILABLE = importlib.util.find_spec("numba") is not None



class KernelPlant:
    """The constants of one batch's :class:`RigidBodyRhs` laid out for the compiled step."""

    __slots__ = ("constants", "flags", "minv_mask")

    def __init__(self, rhs: RigidBodyRhs, has_current: bool) -> None:
        if not rhs.batch:
            raise ValueError("KernelPlant: expected a batch right-hand side ((N,) constants)")
        n = np.shape(rhs._weight)[0]
        c = np.zeros((CONSTANT_ROWS, n))

        def put(row: int, values: Sequence[Any]) -> None:
            for i, v in enumerate(values):
                c[row + i] = np.broadcast_to(np.asarray(v, dtype=float), (n,))

        put(COL_K, rhs._k)
        put(COL_ROT, rhs._rot)
        put(COL_MUNK, rhs._munk)
        put(COL_LIN, rhs._lin)
        put(COL_QUAD, rhs._quad)
        put(COL_MASS, (rhs._m,))
        put(COL_R_G, rhs._r_g)
        put(COL_WEIGHT, (rhs._weight,))
        put(COL_BUOYANCY, (rhs._buoyancy,))
        put(COL_INV_HEIGHT, (rhs._inv_height,))
        put(COL_G_ARM, rhs._g_arm)
        put(COL_B_ARM, rhs._b_arm)
        # M^-1 as the numpy path's sparse rows: the entries kept (non-zero for some vehicle),
        # summed left to right, the first one starting the sum
        mask = np.zeros((6, 6), dtype=np.int64)
        for i, row in enumerate(rhs._minv):
            for j, coefficient in row:
                mask[i, j] = 1
                c[COL_MINV + 6 * i + j] = np.broadcast_to(np.asarray(coefficient, dtype=float), (n,))
        self.constants = np.ascontiguousarray(c.T)  # (N, rows): a vehicle's constants side by side
        self.minv_mask = mask
        arm_x, arm_y, arm_z = rhs._arms
        self.flags = np.array(
            [rhs._has_r_g, arm_x, arm_y, arm_z, rhs._surface, has_current, rhs._minv_diag is not None],
            dtype=np.int64,
        )

    def step(self, y: np.ndarray, wrenches: np.ndarray, current: np.ndarray | None, h: float) -> None:
        """Advance ``y`` (12, N) in place by ``len(wrenches)`` RK4 steps of ``h`` (s), the
        wrench ``wrenches[k]`` (count, N, 6) held over step k, yaw wrapped after each."""
        cur = _NO_CURRENT if current is None else current
        if cur.shape[1] != y.shape[1]:
            cur = np.zeros((3, y.shape[1]))
        compiled().rk4_steps(y, np.ascontiguousarray(wrenches), np.ascontiguousarray(cur), float(h),
                             self.constants, self.minv_mask, self.flags)


_NO_CURRENT = np.zeros((3, 0))


def compiled() -> ModuleType:
    """:mod:`sim.batch_rk4_numba`, imported (with numba) on first use."""
    from sim import batch_rk4_numba

    return batch_rk4_numba


def warm_up() -> float:
    """Load the compiled step now (compiling it if ``sim/__pycache__`` has no copy for this
    machine), so that no timed step pays for it; returns the seconds that took (0.0 without
    numba). Once per process: later calls return at once."""
    if not AVAILABLE:
        return 0.0
    import time

    start = time.perf_counter()
    y = np.zeros((12, 1))
    y[2] = 1.0
    flags = np.zeros(FLAGS, dtype=np.int64)
    compiled().rk4_steps(y, np.zeros((1, 1, 6)), np.zeros((3, 1)), 0.01, np.ones((1, CONSTANT_ROWS)),
               np.eye(6, dtype=np.int64), flags)
    return time.perf_counter() - start
