"""The generated one-vehicle RK4 step (sim.rigid_body_rhs.fused_rk4) is the RK4 of
RigidBodyRhs bit for bit: every vehicle file, still water and current, at and below the
surface, tilted, spinning."""

from __future__ import annotations

import numpy as np
import pytest

from sim.integrate import rk4_step_floats
from sim.rigid_body import RigidBody
from sim.rigid_body_rhs import RigidBodyRhs, fused_rk4
from station.config.vehicle import load_vehicle


@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "bluerov2", "bluerov2_heavy_wu2018"])
@pytest.mark.parametrize("still", [True, False])
def test_the_fused_step_is_the_rk4_of_the_rhs_bit_for_bit(vehicle: str, still: bool) -> None:
    rhs = RigidBodyRhs(RigidBody.from_params(load_vehicle(vehicle).to_params()))
    step = fused_rk4(rhs, still)
    rng = np.random.default_rng(7)
    scale = np.array([3, 3, 1, 0.4, 0.4, 3, 1, 1, 1, 0.6, 0.6, 1.2])
    for k in range(500):
        y = (rng.normal(size=12) * scale).tolist()
        if k % 3 == 0:
            y[2] = float(rng.uniform(-0.3, 0.3))  # through the free surface
        tau = (rng.normal(size=6) * 30).tolist()
        current = None if still else (rng.normal(size=3) * 0.3).tolist()
        dt = float(rng.choice([0.005, 0.01, 0.02]))
        want = rk4_step_floats(lambda _t, s: rhs(s, tau, current), 0.0, y, dt)
        assert step(y, tau, current, dt) == want


def test_the_batch_rhs_has_no_fused_step() -> None:
    params = load_vehicle("bluerov2_heavy").to_params()
    with pytest.raises(ValueError, match="one-vehicle"):
        fused_rk4(RigidBodyRhs(RigidBody.from_params([params, params])), True)
