"""Thrust allocation: body wrench tau [X, Y, Z, K, M, N] -> thrust per thruster (N).

    tau = B f,   B (6, n) with columns [e_i; r_i x e_i],   f along each thruster's direction

Unsaturated, f = B_w^+ tau with the weighted pseudo-inverse B_w^+ = W^-1/2 (B W^-1/2)^+,
which minimises sum_i w_i f_i^2 among the thrusts that give tau (a larger weight uses that
thruster less). It is computed once at construction. ``dof_mask`` selects the rows that are
allocated (the DOF the law commands and the vehicle can control); the achieved wrench
B f is reported on all six.

Saturation keeps the wrench direction: the whole thrust vector is scaled by the largest
factor in [0, 1] that keeps every thruster inside [f_min_i, f_max_i]. Limits are thrust along
each thruster's direction, f_min_i <= 0 <= f_max_i and may be asymmetric (a T200 gives about
78 % of its forward thrust in reverse); the caller gives them in that frame, already
accounting for a thruster whose ``reversed`` flag makes its positive thrust come from a
negative command (see ``station.thruster_map.ThrusterMap.thrust_limits``).

With ``priority`` (groups of DOF names, highest first, e.g. (("z", "n"), ("x", "y"))), the
first group is allocated and scaled alone, then each next group, scaled as one, fills the
thrust margin the earlier groups left. Allocated DOF named in no group join the first group.

Null-space bias (``null_bias_n`` > 0): a vehicle with more thrusters than allocated rows (the
Heavy: 8 thrusters, 6 rows) has thrust patterns that produce no wrench at all. Holding
station, every thrust is near zero and the T200 dead band makes a demand that dithers about
zero flip the ESC between the dead-band edges several times a second. Adding a null-space
pattern of +-``null_bias_n`` newtons on every thruster that takes part in one moves each
thruster's working point off zero, so a dither smaller than the bias never crosses neutral,
and changes no wrench. The pattern is the reduced row echelon basis of the null space (on the
Heavy: one horizontal and one vertical pattern, with entries +-1), each scaled to a largest
entry of 1, summed, and times ``null_bias_n``; it is scaled down (to nothing if need be)
where a thruster has not the room for it, so it never takes thrust from the wrench.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drivers.positional import positional_maker
from vehicle.params import DOF_NAMES

_LIMIT_RTOL = 1e-9
# np.einsum without optimize is a dispatch wrapper around this very function (numpy/_core/
# einsumfunc.py: ``return c_einsum(*operands, **kwargs)``): called directly, the same kernel on
# the same operands, so the same bits, ~1 us cheaper a call (two a tick); np.einsum itself
# where a numpy lacks it
try:
    from numpy._core.multiarray import c_einsum as _einsum
except ImportError:  # pragma: no cover - a numpy without it
    _einsum = np.einsum
# the scale of every feasible one-vehicle allocation: one shared read-only 0-d array (a fresh
# np.ones(()) cost ~1 us a tick)
_UNIT_SCALE = np.ones(())
_UNIT_SCALE.flags.writeable = False
# the station's default (station.runtime.thruster_chain); chosen by measurement, see
# docs/results.md (dead band)
NULL_BIAS_N = 2.0


@dataclass(frozen=True, slots=True)
class Allocation:
    """Result of one allocation, for a batch shape (...).

    thrust_n: (..., n) thrust along each thruster's direction, N, always within its limits.
    achieved: (..., 6) wrench B thrust_n, [X, Y, Z] in N, [K, M, N] in N m.
    saturated: (..., n) True where a thruster is at one of its limits.
    scale: (...,) factor applied to the demand, 1 when feasible; with priority groups, the
        smallest factor of any group.
    """

    thrust_n: np.ndarray
    achieved: np.ndarray
    saturated: np.ndarray
    scale: np.ndarray


# positional constructor (drivers.positional): one a tick on the one-vehicle path
_make_allocation = positional_maker(Allocation)


def _rowwise(x: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """x (..., j) times matrix (j, i), row by row: each row's product is the same to the last
    bit however many rows x has (a BLAS matmul's is not: its kernel depends on the shape, so a
    vehicle flown alone and in a batch drifted apart; tests/station/review/test_review_batch.py).
    One wrench (1-D, the station's loop) gets the bits of a batch row."""
    return _einsum("...j,ji->...i", x, matrix)


def _feasible_scale(base: np.ndarray, step: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Largest a in [0, 1] with lo <= base + a step <= hi for every thruster (last axis).

    base must already lie within [lo, hi]. :meth:`Allocator._feasible_one` repeats it (and the
    saturation flags of :meth:`Allocator.allocate`) in floats for one vehicle, the same bits
    (tests/station/test_allocation.py): a change here is a change there."""
    bound = np.where(step > 0.0, hi, lo) - base  # the limit each thruster moves towards
    # a thruster that does not move (step 0) never binds: its room stays infinite
    with np.errstate(over="ignore"):  # a denormal step overflows to inf: unbounded room
        room = np.divide(bound, step, out=np.full(step.shape, np.inf), where=step != 0.0)
    return np.minimum(np.maximum(room.min(axis=-1), 0.0), 1.0)


def null_pattern(matrix: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """A thrust pattern (n,) that ``matrix`` (rows, n) maps to zero, with entries in [-1, 1]:
    the null space's reduced row echelon basis, each vector scaled to a largest |entry| of 1
    and signed so that its entries sum >= 0, summed. Zeros when the null space is empty."""
    _, sv, vt = np.linalg.svd(matrix)
    rank = int(np.sum(sv > tol * max(1.0, float(sv.max(initial=0.0)))))
    basis = vt[rank:].copy()  # (k, n), rows span the null space
    if basis.shape[0] == 0:
        return np.zeros(matrix.shape[1])
    # reduced row echelon form: patterns with disjoint supports where the geometry allows
    row = 0
    for col in range(basis.shape[1]):
        if row == basis.shape[0]:
            break
        pivot = row + int(np.argmax(np.abs(basis[row:, col])))
        if abs(basis[pivot, col]) < 1e-9:
            continue
        basis[[row, pivot]] = basis[[pivot, row]]
        basis[row] /= basis[row, col]
        for other in range(basis.shape[0]):
            if other != row:
                basis[other] -= basis[other, col] * basis[row]
        row += 1
    basis[np.abs(basis) < 1e-12] = 0.0
    pattern = np.zeros(matrix.shape[1])
    for vector in basis:
        vector = vector / np.abs(vector).max()
        pattern += vector if vector.sum() >= 0.0 else -vector
    return np.clip(pattern, -1.0, 1.0)


class Allocator:
    """Weighted pseudo-inverse allocation with direction-keeping saturation, vectorised.

    B: (6, n) allocation matrix. f_min_n, f_max_n: (n,) thrust limits along each thruster's
    direction (N), f_min <= 0 <= f_max, f_min < f_max. weights: (n,) > 0, default ones.
    dof_mask: (6,) booleans, the rows allocated (default all six). priority: groups of DOF
    names from ("x", "y", "z", "k", "m", "n"), highest priority first.
    """

    def __init__(
        self,
        B: np.ndarray,  # noqa: N803 - Fossen's name for the allocation matrix
        f_min_n: Sequence[float] | np.ndarray,
        f_max_n: Sequence[float] | np.ndarray,
        *,
        weights: Sequence[float] | np.ndarray | None = None,
        dof_mask: Sequence[bool] | np.ndarray | None = None,
        priority: Sequence[Sequence[str]] | None = None,
        null_bias_n: float = 0.0,
    ) -> None:
        matrix = np.array(B, dtype=float)
        if matrix.ndim != 2 or matrix.shape[0] != 6 or matrix.shape[1] < 1:
            raise ValueError(f"B: expected shape (6, n_thrusters), got {matrix.shape}")
        if not np.all(np.isfinite(matrix)):
            raise ValueError("B: expected finite numbers")
        n = matrix.shape[1]
        lo = self._vector(f_min_n, n, "f_min_n")
        hi = self._vector(f_max_n, n, "f_max_n")
        if np.any(lo > 0.0) or np.any(hi < 0.0) or np.any(lo >= hi):
            raise ValueError(
                f"thrust limits: expected f_min_n <= 0 <= f_max_n and f_min_n < f_max_n, "
                f"got f_min_n = {lo.tolist()}, f_max_n = {hi.tolist()}"
            )
        w = np.ones(n) if weights is None else self._vector(weights, n, "weights")
        if np.any(w <= 0.0):
            raise ValueError(f"weights: expected every weight > 0, got {w.tolist()}")
        mask = np.ones(6, dtype=bool) if dof_mask is None else np.array(dof_mask, dtype=bool)
        if mask.shape != (6,) or not mask.any():
            raise ValueError(f"dof_mask: expected 6 booleans with at least one True, got {np.asarray(dof_mask)}")
        self.B = matrix
        self.f_min_n = lo
        self.f_max_n = hi
        self.weights = w
        self.dof_mask = mask
        self.rows = np.flatnonzero(mask)
        inv_sqrt_w = 1.0 / np.sqrt(w)
        # f = W^-1/2 (B W^-1/2)^+ tau over the allocated rows: (n, len(rows))
        self.pseudo_inverse = inv_sqrt_w[:, np.newaxis] * np.linalg.pinv(matrix[self.rows] * inv_sqrt_w)
        self.groups = self._groups(priority)
        # per group: the rows of tau it reads and the matching (rows, n) block of B_w^+ transposed
        self._group_maps = tuple(
            (self.rows[columns], np.ascontiguousarray(self.pseudo_inverse[:, columns].T)) for columns in self.groups
        )
        self._B_T = np.ascontiguousarray(matrix.T)
        self._pinv_T = np.ascontiguousarray(self.pseudo_inverse.T)
        # a thruster counts as saturated within a relative 1e-9 of a nonzero limit
        self._hi_at = np.where(hi > 0.0, hi * (1.0 - _LIMIT_RTOL), np.inf)
        self._lo_at = np.where(lo < 0.0, lo * (1.0 - _LIMIT_RTOL), -np.inf)
        if not (np.isfinite(null_bias_n) and null_bias_n >= 0.0):
            raise ValueError(f"null_bias_n = {null_bias_n!r}: expected a finite bias >= 0 N")
        self.null_bias_n = float(null_bias_n)
        self.bias = null_bias_n * null_pattern(matrix[self.rows])  # (n,), zero without a null space
        self._has_bias = bool(np.any(self.bias != 0.0))
        for array in (self.B, self.f_min_n, self.f_max_n, self.weights, self.dof_mask, self.pseudo_inverse, self.bias):
            array.flags.writeable = False
        # one vehicle's feasible allocation in floats (allocate): the limits and bias as lists
        self._lo_list, self._hi_list = lo.tolist(), hi.tolist()
        self._lo_at_list, self._hi_at_list = self._lo_at.tolist(), self._hi_at.tolist()
        self._bias_list = self.bias.tolist()
        self._all_rows = bool(mask.all())

    @staticmethod
    def _vector(values: Sequence[float] | np.ndarray, n: int, name: str) -> np.ndarray:
        array = np.array(values, dtype=float)
        if array.shape != (n,) or not np.all(np.isfinite(array)):
            raise ValueError(f"{name}: expected {n} finite numbers (one per thruster), got {array.tolist()}")
        return array

    def _groups(self, priority: Sequence[Sequence[str]] | None) -> tuple[np.ndarray, ...]:
        """Column indices into ``pseudo_inverse`` per priority group, highest first."""
        position = {int(row): i for i, row in enumerate(self.rows)}
        if not priority:
            return (np.arange(len(self.rows)),)
        seen: set[int] = set()
        groups: list[list[int]] = []
        for group in priority:
            columns = []
            for name in group:
                if name not in DOF_NAMES:
                    raise ValueError(f"priority: {name!r} is not a DOF name; expected one of {DOF_NAMES}")
                dof = DOF_NAMES.index(name)
                if dof in seen:
                    raise ValueError(f"priority: {name!r} appears in more than one group")
                seen.add(dof)
                if dof not in position:
                    raise ValueError(f"priority: {name!r} is not allocated (dof_mask leaves it out)")
                columns.append(position[dof])
            groups.append(columns)
        unlisted = [position[dof] for dof in position if dof not in seen]
        groups[0].extend(unlisted)
        return tuple(np.array(sorted(g), dtype=int) for g in groups if g)

    @property
    def saturation_thresholds_n(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) per thruster, N: a thrust at or beyond one counts as saturated (within a
        relative 1e-9 of a nonzero limit; -inf / inf for a zero limit). Read-only copies."""
        return self._lo_at.copy(), self._hi_at.copy()

    @property
    def n_thrusters(self) -> int:
        return self.B.shape[1]

    def unconstrained(self, tau: np.ndarray) -> np.ndarray:
        """B_w^+ tau without limits: (..., n) thrust in N."""
        return np.asarray(tau, dtype=float)[..., self.rows] @ self._pinv_T

    def _saturate(self, demand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scaled thrusts and the smallest group scale, group by group, highest first."""
        lo, hi = self.f_min_n, self.f_max_n
        thrust = np.zeros(demand.shape[:-1] + (self.n_thrusters,))
        scale = np.ones(demand.shape[:-1])
        for rows, block in self._group_maps:
            step = _rowwise(demand[..., rows], block)
            factor = _feasible_scale(thrust, step, lo, hi)
            thrust = np.minimum(np.maximum(thrust + factor[..., np.newaxis] * step, lo), hi)
            scale = np.minimum(scale, factor)
        return thrust, scale

    def allocate(self, tau: np.ndarray) -> Allocation:
        """Thrusts for the wrench(es) tau (..., 6), within limits, direction kept.

        A NaN in tau propagates to the thrusts (the safety layer fails safe on it)."""
        demand = np.asarray(tau, dtype=float)
        if demand.shape[-1:] != (6,):
            raise ValueError(f"tau: expected shape (..., 6), got {demand.shape}")
        lo, hi = self.f_min_n, self.f_max_n
        # B_w^+ tau, all groups at once (every row allocated and contiguous: no gather, the
        # same operands, so the same product)
        gathered = demand if self._all_rows and demand.flags.c_contiguous else demand[..., self.rows]
        thrust = _rowwise(gathered, self._pinv_T)
        if thrust.ndim == 1:
            one = self._feasible_one(thrust)
            if one is not None:
                return one
        scale = np.ones(demand.shape[:-1])  # feasible as asked: the common case
        infeasible = ~((thrust <= hi) & (thrust >= lo)).all(axis=-1)
        if infeasible.any():  # only those wrenches: a row's thrusts never depend on another row's
            if thrust.ndim == 1:
                thrust, scale = self._saturate(demand)
            else:
                thrust = thrust.copy()
                thrust[infeasible], scale[infeasible] = self._saturate(demand[infeasible])
        if self._has_bias:
            room = _feasible_scale(thrust, np.broadcast_to(self.bias, thrust.shape), lo, hi)
            thrust = thrust + room[..., np.newaxis] * self.bias
        saturated = (thrust >= self._hi_at) | (thrust <= self._lo_at)
        return Allocation(thrust_n=thrust, achieved=_rowwise(thrust, self._B_T), saturated=saturated, scale=scale)

    def _feasible_one(self, thrust: np.ndarray) -> Allocation | None:
        """:meth:`allocate` for one wrench whose unconstrained thrusts are within the limits
        (the common case), in Python floats: the array form's operations in its order, so
        the same bits (tests/station/test_allocation.py); None otherwise (the array form
        then scales it)."""
        t = thrust.tolist()
        # every thrust within its limits (else None), and _feasible_scale(thrust, bias, lo, hi):
        # the room of the most constrained thruster for the null-space bias, in one pass
        room = math.inf
        for x, step, low, high in zip(t, self._bias_list, self._lo_list, self._hi_list):
            if not (low <= x <= high):  # also NaN
                return None
            if step != 0.0:
                r = ((high if step > 0.0 else low) - x) / step
                room = r if r < room else room
        if self._has_bias:
            room = room if room > 0.0 else 0.0  # np.maximum(room, 0): a tie gives +0.0
            room = room if room < 1.0 else 1.0
            t = [x + room * step for x, step in zip(t, self._bias_list)]
            thrust = np.array(t)
        saturated = np.array([x >= high or x <= low for x, low, high in zip(t, self._lo_at_list, self._hi_at_list)])
        return _make_allocation(thrust, _rowwise(thrust, self._B_T), saturated, _UNIT_SCALE)
