"""The station's sliding-mode law (SMC, FSMC) for a batch as one compiled loop, for speed.

At 1,000 vehicles the controller's array form (station.control.smc) makes ~60 numpy calls a
tick on (N, 4) arrays, each with its temporaries: about 0.55 ms, a fifth of a batch tick. The
compiled form (:mod:`station.review.batch_law_numba`) runs the same law row by row, with the
same IEEE operations in the same order, so the same bits
(tests/station/review/test_batch_law.py pins it against the station's controller on random
states, saturated and integrating, in every configuration the batch flies).

It covers what the Monte Carlo and the tuning fly: one SMC or FSMC configuration for all rows,
or one per block of rows (the tuning's candidates), with ``sat`` or ``sign`` switching, with
or without integral action. It stands aside (the station's controller steps the batch) for
PID, a disturbance observer, a ``tanh`` boundary layer (numpy's tanh is not the C library's),
and where numba is not installed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sim.batch_kernel import AVAILABLE
from station.control import AxisOutput, AxisReference, AxisState
from station.control.fuzzy import RULE_CENTRES_FLAT
from station.control.smc import FixedGain, FuzzyGain, FuzzySlidingModeController, SlidingModeController
from station.review.batch_law_layout import (
    P_BOUND,
    P_C,
    P_CORIOLIS,
    P_FLOOR,
    P_FUZZY,
    P_INERTIA,
    P_INTEGRATING,
    P_K_MIN,
    P_K_SPAN,
    P_KI,
    P_LIMIT,
    P_LIN,
    P_NEG_BOUND,
    P_NEG_EPS,
    P_NET,
    P_PHI,
    P_QUAD,
    P_SAT,
    P_SLOPE_DE,
    P_SLOPE_E,
    PARAMETERS,
)


def fits(controller: object) -> bool:
    """Whether the compiled law steps exactly what ``controller`` (one station controller) does."""
    if type(controller) not in (FuzzySlidingModeController, SlidingModeController):
        return False
    gains = controller.gains  # type: ignore[attr-defined]
    return AVAILABLE and not gains.observing and all(kind in ("sat", "sign") for kind in gains.switching.kinds)


def parameter_row(controller: FuzzySlidingModeController | SlidingModeController) -> np.ndarray:
    """The (PARAMETERS,) row of station.review.batch_law_layout for one station controller."""
    gains, model = controller.gains, controller.model
    row = np.zeros(PARAMETERS)
    bound = gains.integral_bound(model.inertia)
    for column, values in (
        (P_C, gains.c), (P_NEG_EPS, -gains.eps), (P_PHI, gains.switching.phi),
        (P_SAT, [kind == "sat" for kind in gains.switching.kinds]), (P_FLOOR, gains.force_floor),
        (P_LIMIT, gains.force_limit), (P_KI, gains.ki), (P_BOUND, bound), (P_NEG_BOUND, -bound),
        (P_INERTIA, model.inertia), (P_LIN, model.linear_damping), (P_QUAD, model.quadratic_damping),
    ):
        row[column:column + 4] = values
    gain = controller.gain
    if isinstance(gain, FuzzyGain):
        row[P_K_MIN:P_K_MIN + 4] = gain.k_min
        row[P_K_SPAN:P_K_SPAN + 4] = gain.k_max - gain.k_min
        row[P_SLOPE_E:P_SLOPE_E + 4] = gain.slope_e
        row[P_SLOPE_DE:P_SLOPE_DE + 4] = gain.slope_de
        row[P_FUZZY] = 1.0
    else:
        assert isinstance(gain, FixedGain)
        row[P_K_MIN:P_K_MIN + 4] = gain.k
    row[P_NET] = model.net_buoyancy_n
    row[P_CORIOLIS] = float(model.coriolis)
    row[P_INTEGRATING] = float(gains.integrating)
    return row


class CompiledLaw:
    """``update`` as the station controllers' for N rows: controller i steps rows
    [i * rows, (i + 1) * rows) (one controller: all of them), each row's integral its own."""

    def __init__(self, controllers: Sequence[object], rows: int) -> None:
        if not controllers or not all(fits(c) for c in controllers):
            raise ValueError("CompiledLaw: expected SMC or FSMC controllers with sat or sign switching, no observer")
        table = np.stack([parameter_row(c) for c in controllers])  # type: ignore[arg-type]
        self.params = np.ascontiguousarray(np.repeat(table, rows, axis=0))
        self.rows = self.params.shape[0]
        self._integral = np.zeros((self.rows, 4))
        self._rules = np.ascontiguousarray(RULE_CENTRES_FLAT, dtype=float)

    def update(self, state: AxisState, ref: AxisReference, dt_s: float) -> AxisOutput:
        """One step of length dt_s (s) for every row; the reference is one (4,) for all rows
        or (N, 4) with equal rows (run_batch's broadcast)."""
        from station.review import batch_law_numba  # numba is imported with the first step

        position = np.ascontiguousarray(state.position, dtype=float)
        if position.shape != (self.rows, 4):
            raise ValueError(f"state: expected ({self.rows}, 4) rows, got {position.shape}")
        out = [np.empty((self.rows, 4)) for _ in range(6)]
        batch_law_numba.law_step(
            position, np.ascontiguousarray(state.velocity, dtype=float), _one(ref.position), _one(ref.velocity),
            _one(ref.acceleration), float(dt_s), self.params, self._rules, self._integral, *out,
        )
        e1, e2, s, k, u, force = out
        return AxisOutput(e1=e1, e2=e2, s=s, k=k, u=u, force=force)


def _one(values: np.ndarray) -> np.ndarray:
    """The (4,) reference of all rows: run_batch broadcasts one (4,) row to (N, 4)."""
    array = np.asarray(values, dtype=float)
    if array.ndim == 1:
        return np.ascontiguousarray(array)
    first = array[0]
    if array.strides[0] != 0 and not np.array_equal(array, np.broadcast_to(first, array.shape)):
        raise ValueError("reference: expected the same reference for every row")
    return np.ascontiguousarray(first)
