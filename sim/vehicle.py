"""One simulated vehicle: thrusters, current, 6-DOF (or the paper's 4-DOF) physics, sensors.

:class:`SimVehicle` is what the sim driver and the HIL wire vehicles step. Physics runs in
fixed RK4 steps of at most ``physics_dt_s``; the thruster wrench is held over each step at
its mid-step value (:mod:`sim.thrusters`), the current over each call of :meth:`step`. The
right-hand sides are the component forms of :mod:`sim.rigid_body_rhs` and
:mod:`sim.decoupled` on plain floats (numpy's per-call overhead would dominate 6-element
arrays), the 6-DOF one with each RK4 step generated as one function (``fused_rk4``);
:class:`sim.batch.BatchPlant` runs the same code on arrays (stacked rows), and tests hold both
equal to the matrix form of :mod:`sim.rigid_body` and to each other.

Random streams: ``seed`` feeds a ``numpy.random.SeedSequence`` spawned into independent
generators for the current, the depth sensor, the AHRS and the DVL, so a run repeats
exactly for the same seed and sequence of calls.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np

from sim.decoupled import DecoupledRhs
from sim.environment import Current
from sim.floor import FloorContact, FloorParams, check_floor, heave_mass
from sim.integrate import rk4_step_floats, substeps
from sim.rigid_body import RigidBody
from sim.rigid_body_rhs import RigidBodyRhs, fused_rk4
from sim.sensors import Sample, SensorSuite, wrap_angle
from sim.thrusters import ThrusterBank
from vehicle.params import CurrentParams, VehicleParams

PlantModel = Literal["6dof", "4dof"]
STILL_WATER = CurrentParams()
MODELS: tuple[str, ...] = ("6dof", "4dof")


def check_model(model: str) -> None:
    if model not in MODELS:
        raise ValueError(f"model = {model!r}: expected one of {', '.join(MODELS)}")


def check_physics_dt(physics_dt_s: float) -> None:
    if not (math.isfinite(physics_dt_s) and 0.0 < physics_dt_s <= 0.1):
        raise ValueError(f"physics_dt_s = {physics_dt_s!r}: expected a step in (0, 0.1] s")


def initial_state(
    eta: Sequence[float] | np.ndarray | None,
    nu: Sequence[float] | np.ndarray | None,
    model: str,
    batch: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Validated initial (eta, nu), shape (6,) or (batch, 6); yaw wrapped to (-pi, pi]."""
    shape = (6,) if batch is None else (batch, 6)
    out = []
    for name, value in (("initial_eta", eta), ("initial_nu", nu)):
        arr = (
            np.zeros(shape)
            if value is None
            else np.broadcast_to(np.asarray(value, dtype=float), shape).copy()
        )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} = {value!r}: expected finite numbers")
        out.append(arr)
    eta_a, nu_a = out
    if model == "4dof" and (np.any(eta_a[..., 3:5]) or np.any(nu_a[..., 3:5])):
        raise ValueError(
            "initial roll, pitch, p and q must be zero for the 4dof model: it holds them at zero"
        )
    eta_a[..., 5] = np.pi - np.mod(np.pi - eta_a[..., 5], 2.0 * np.pi)
    return eta_a, nu_a


class SimVehicle:
    """A simulated vehicle stepped by the caller. Units SI, eta in NED, nu in body FRD."""

    def __init__(
        self,
        params: VehicleParams,
        *,
        seed: int = 0,
        current: CurrentParams = STILL_WATER,
        physics_dt_s: float = 0.005,
        model: PlantModel = "6dof",
        initial_eta: Sequence[float] | np.ndarray | None = None,
        initial_nu: Sequence[float] | np.ndarray | None = None,
        floor: FloorParams | None = None,
    ) -> None:
        check_model(model)
        check_physics_dt(physics_dt_s)
        self.params = params
        self.floor = floor
        self.model = model
        self.physics_dt_s = physics_dt_s
        body = RigidBody.from_params(params)
        self._rhs = RigidBodyRhs(body) if model == "6dof" else DecoupledRhs(body)
        if floor is not None:  # sim.floor: contact with a flat floor (off: the plain rhs)
            m_z = heave_mass(body.mass, body.added[..., 2])
            check_floor(floor, m_z, physics_dt_s)
            self._rhs = FloorContact(self._rhs, floor, m_z, body.hull_height, batch=False)  # type: ignore[assignment]
        current_rng, depth_rng, ahrs_rng, dvl_rng = (
            np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)
        )
        self._thrusters = ThrusterBank(params.thrusters, params.thrust_curve, params.allocation_array())
        self._current = Current(current, current_rng)
        # the plain 6-DOF RK4 step as one generated function (the same bits), for the current
        # case of this run (Current.is_still is fixed at construction): generated here, not
        # inside the first step (about 3 ms of CPU, which landed in tick 0 of a real-time run)
        self._fused: Callable[..., list[float]] | None = (
            fused_rk4(self._rhs, self._current.is_still) if isinstance(self._rhs, RigidBodyRhs) else None)
        self._sensors = SensorSuite(params.sensors, (depth_rng, ahrs_rng, dvl_rng))
        eta, nu = initial_state(initial_eta, initial_nu, model)
        self._y: list[float] = eta.tolist() + nu.tolist()
        self._time_s = 0.0

    @property
    def n_thrusters(self) -> int:
        return self.params.n_thrusters

    @property
    def time_s(self) -> float:
        """Sim time (s) since construction."""
        return self._time_s

    @property
    def eta(self) -> np.ndarray:
        """[north_m, east_m, down_m, roll_rad, pitch_rad, yaw_rad], yaw in (-pi, pi]."""
        return np.array(self._y[:6])

    @property
    def nu(self) -> np.ndarray:
        """[u, v, w] (m/s) over ground and [p, q, r] (rad/s), body FRD."""
        return np.array(self._y[6:])

    @property
    def thrust_n(self) -> np.ndarray:
        """Thrust of each thruster now (N), along its direction."""
        return self._thrusters.thrust_n

    @property
    def commands(self) -> np.ndarray:
        """The normalised commands last set, clipped to [-1, 1]."""
        return self._thrusters.commands

    @property
    def lagged_commands(self) -> np.ndarray:
        """The lagged commands the thrusters are at now (after each reversed flag)."""
        return self._thrusters.lagged_command

    @property
    def current_ned_m_s(self) -> np.ndarray:
        """The water current (m/s, NED) at the vehicle now."""
        return self._current.velocity_ned_m_s

    def set_commands(self, normalised: Sequence[float] | np.ndarray) -> None:
        """Normalised command per thruster, shape (n,), clipped to [-1, 1]; held until changed."""
        self._thrusters.set_commands(normalised)

    def step(self, dt_s: float) -> None:
        """Advance the physics by ``dt_s`` in RK4 steps of at most ``physics_dt_s``."""
        count, h = substeps(dt_s, self.physics_dt_s)
        wrenches = self._thrusters.advance(h, count).tolist()
        current = None if self._current.is_still else self._current.velocity_ned_m_s.tolist()
        rhs = self._rhs
        fused = self._fused
        observe = self._sensors.observe
        t0 = self._time_s
        t, y = t0, self._y
        for k in range(count):
            tau = wrenches[k]
            if fused is not None:
                y_next = fused(y, tau, current, h)
            else:
                def f(_t: float, s: Sequence[float], tau: list[float] = tau) -> list[float]:
                    return rhs(s, tau, current)

                y_next = rk4_step_floats(f, t, y, h)
            y_next[5] = wrap_angle(y_next[5])
            t_next = t0 + (k + 1) * h
            observe(t, y, t_next, y_next)
            t, y = t_next, y_next
        self._y, self._time_s = y, t
        self._current.advance(dt_s)

    def poll_sensors(self) -> list[Sample]:
        """Samples that became available since the last poll, oldest measurement first."""
        return self._sensors.poll(self._time_s)
