"""Water current: a constant NED velocity plus a slow, seeded first-order random walk.

The slow part is a first-order Gauss-Markov process (Ornstein-Uhlenbeck) per horizontal
axis, x_dot = -x / T + white noise, with stationary standard deviation ``random_sd_m_s``
and time constant ``random_time_constant_s``. It is advanced with its exact discretisation,
so the statistics do not depend on the step length. The vertical component is the constant
part only: pools and harbours have no persistent vertical current.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle.params import CurrentParams


def gauss_markov_step(
    x: np.ndarray, dt_s: float, sd: float, time_constant_s: float, noise: np.ndarray
) -> np.ndarray:
    """Exact step of a first-order Gauss-Markov process: a x + sd sqrt(1 - a^2) n,
    a = exp(-dt / T), n ~ N(0, 1) given in ``noise``."""
    a = math.exp(-dt_s / time_constant_s)
    return a * x + sd * math.sqrt(1.0 - a * a) * noise


class Current:
    """The current felt by one vehicle, in NED (m/s)."""

    def __init__(self, params: CurrentParams, rng: np.random.Generator) -> None:
        if params.random_sd_m_s < 0.0 or not math.isfinite(params.random_sd_m_s):
            raise ValueError(f"random_sd_m_s = {params.random_sd_m_s!r}: expected a finite value >= 0 m/s")
        if not params.random_time_constant_s > 0.0:
            raise ValueError(
                f"random_time_constant_s = {params.random_time_constant_s!r}: expected a time constant > 0 s"
            )
        self.params = params
        self._rng = rng
        self._constant = np.asarray(params.velocity_ned_m_s, dtype=float)
        self._slow = np.zeros(2)
        if params.random_sd_m_s > 0.0:  # start in the stationary distribution
            self._slow = params.random_sd_m_s * rng.standard_normal(2)
        self._velocity = self._compose()
        self._still = params.random_sd_m_s == 0.0 and not np.any(self._constant)

    @property
    def velocity_ned_m_s(self) -> np.ndarray:
        return self._velocity.copy()

    @property
    def is_still(self) -> bool:
        """True when the water never moves (lets the physics skip the current terms)."""
        return self._still

    def advance(self, dt_s: float) -> None:
        p = self.params
        if p.random_sd_m_s > 0.0:
            noise = self._rng.standard_normal(2)
            self._slow = gauss_markov_step(self._slow, dt_s, p.random_sd_m_s, p.random_time_constant_s, noise)
            self._velocity = self._compose()

    def _compose(self) -> np.ndarray:
        v = self._constant.copy()
        v[:2] += self._slow
        return v
