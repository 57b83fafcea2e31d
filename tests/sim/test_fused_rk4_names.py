"""Each generated RK4 step has a file name of its own (sim/rigid_body_rhs.py, fused_rk4): the
name came from id(rhs), which a later rhs reuses once the first is freed (and which two steps of
one rhs share), so freeing one step dropped the other's kept source from linecache and its
tracebacks showed blank lines."""

from __future__ import annotations

import gc
import linecache

from sim.rigid_body import RigidBody
from sim.rigid_body_rhs import RigidBodyRhs, fused_rk4
from station.config.vehicle import load_vehicle


def test_two_steps_never_share_a_name_and_freeing_one_keeps_the_others_source():
    rhs = RigidBodyRhs(RigidBody.from_params(load_vehicle("bluerov2_heavy").to_params()))
    first, second = fused_rk4(rhs, True), fused_rk4(rhs, True)
    name = second.__code__.co_filename
    assert first.__code__.co_filename != name
    del first
    gc.collect()
    assert name in linecache.cache and "def step(" in "".join(linecache.getlines(name))
