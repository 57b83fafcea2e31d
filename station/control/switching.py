"""Switching functions of the reaching law (eq 20): the paper's sgn(s) and two boundary layers.

- ``sign``: sgn(s), the paper's choice; chatters with any actuator lag or sampling.
- ``sat``: clip(s / phi, -1, 1), linear inside the boundary layer |s| < phi.
- ``tanh``: tanh(s / phi), smooth everywhere.

phi is the boundary-layer width in units of s (m/s for the translational axes, rad/s for yaw).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

SwitchingKind = Literal["sign", "sat", "tanh"]
KINDS: tuple[SwitchingKind, ...] = ("sign", "sat", "tanh")


def sign_switch(s: np.ndarray, phi: np.ndarray | float) -> np.ndarray:
    """sgn(s) (eq 20); phi is ignored. sgn(0) = 0."""
    return np.sign(s)


def sat_switch(s: np.ndarray, phi: np.ndarray | float) -> np.ndarray:
    """sat(s / phi) = clip(s / phi, -1, 1)."""
    return np.minimum(np.maximum(np.divide(s, phi), -1.0), 1.0)  # = np.clip, cheaper


def tanh_switch(s: np.ndarray, phi: np.ndarray | float) -> np.ndarray:
    """tanh(s / phi)."""
    return np.tanh(np.divide(s, phi))


SWITCHING: dict[str, Callable[[np.ndarray, np.ndarray | float], np.ndarray]] = {
    "sign": sign_switch,
    "sat": sat_switch,
    "tanh": tanh_switch,
}


@dataclass(frozen=True, slots=True)
class AxisSwitching:
    """One switching function per axis: ``kinds`` (4 names) and ``phi`` (4 widths, > 0).

    Calling it applies each axis's function to the last dimension of ``s`` (..., 4). When all
    axes use the same kind it is a single vectorised call.
    """

    kinds: tuple[SwitchingKind, ...]
    phi: np.ndarray
    _groups: tuple[tuple[Callable[[np.ndarray, np.ndarray], np.ndarray], np.ndarray], ...] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        kinds = tuple(self.kinds)
        phi = np.array(self.phi, dtype=float)
        if phi.shape == ():
            phi = np.full(len(kinds), float(phi))
        if phi.shape != (len(kinds),):
            raise ValueError(f"phi: expected one width per axis ({len(kinds)}), got shape {phi.shape}")
        unknown = [k for k in kinds if k not in SWITCHING]
        if unknown:
            raise ValueError(f"switching: {unknown[0]!r} is not one of {', '.join(KINDS)}")
        if np.any(~(phi > 0.0)) or not np.all(np.isfinite(phi)):
            raise ValueError(f"phi: expected every width > 0 and finite, got {phi.tolist()}")
        phi.flags.writeable = False
        groups = []
        for kind in dict.fromkeys(kinds):
            idx = np.array([i for i, k in enumerate(kinds) if k == kind])
            groups.append((SWITCHING[kind], idx))
        object.__setattr__(self, "kinds", kinds)
        object.__setattr__(self, "phi", phi)
        object.__setattr__(self, "_groups", tuple(groups))

    @staticmethod
    def uniform(kind: SwitchingKind, phi: Sequence[float] | np.ndarray | float, n: int = 4) -> AxisSwitching:
        """The same switching function on all ``n`` axes."""
        return AxisSwitching(kinds=(kind,) * n, phi=np.broadcast_to(np.asarray(phi, dtype=float), (n,)))

    def __call__(self, s: np.ndarray) -> np.ndarray:
        if len(self._groups) == 1:
            return self._groups[0][0](s, self.phi)
        out = np.empty(np.shape(s), dtype=float)
        for function, idx in self._groups:
            out[..., idx] = function(s[..., idx], self.phi[idx])
        return out
