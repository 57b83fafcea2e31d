"""Whether bit-for-bit comparisons between numpy and Python's math can hold on this machine.

The one-vehicle float paths (station/control/smc.py, the golden run's digests) compute the
heading's cos and sin with ``math``, the array paths with numpy. On a CPU with AVX-512 numpy's
float64 sin and cos come from SVML kernels that differ from libm by up to an ulp (numpy issue
23523, open), so there the same law gives other last bits: a test that pins bits skips itself
there, with this reason, instead of failing for the machine.
"""

from __future__ import annotations

import math

import numpy as np

REASON = ("numpy's float64 sin/cos differ from libm's on this CPU (AVX-512 SVML kernels, numpy issue 23523): "
          "the bits pinned here were recorded where they agree")


def numpy_trig_is_libm() -> bool:
    """np.sin and np.cos give math.sin and math.cos's bits, on arrays and on scalars."""
    x = np.random.default_rng(0).uniform(-4.0 * math.pi, 4.0 * math.pi, 4096)
    arrays = (np.array_equal(np.cos(x), [math.cos(v) for v in x.tolist()])
              and np.array_equal(np.sin(x), [math.sin(v) for v in x.tolist()]))
    scalars = all(float(np.cos(v)) == math.cos(v) and float(np.sin(v)) == math.sin(v) for v in x[:64])
    return arrays and scalars
