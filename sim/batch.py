"""N vehicles stepped as one array, for Monte Carlo runs.

Every vehicle has its own rigid-body and hydrodynamic parameters and thruster time
constants; all share one thruster layout (allocation matrix and thrust curve) and, for
:meth:`BatchPlant.measure`, the sensor suite of the first vehicle. The equations are the
component forms of :mod:`sim.rigid_body_rhs` and :mod:`sim.decoupled` on (N,) arrays (one
row of the (12, N) state per component), integrated with the same
RK4 steps, mid-step thruster wrench and yaw wrap as :class:`sim.vehicle.SimVehicle`, so one
vehicle here follows the same trajectory as a SimVehicle (tests hold them equal). Each
vehicle's current is constant (``currents_ned_m_s``).

The 6-DOF plant without a floor steps with the compiled kernel of :mod:`sim.batch_kernel`
when numba is installed (the same bits as the numpy path, which stays the reference and
the fallback: ``compiled=False``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from sim import batch_kernel
from sim.decoupled import DecoupledRhs
from sim.floor import FloorContact, FloorParams, check_floor, heave_mass
from sim.integrate import rk4_step, rk4_step_stacked, substeps
from sim.rigid_body import RigidBody
from sim.rigid_body_rhs import RigidBodyRhs
from sim.thrusters import ThrusterBank
from sim.vehicle import PlantModel, check_model, check_physics_dt, initial_state
from vehicle.params import VehicleParams


def perturbed(params: VehicleParams, rng: np.random.Generator, fraction: float) -> VehicleParams:
    """A copy of ``params`` with the mass, each added-mass and each damping coefficient
    scaled by its own factor drawn uniformly from [1 - fraction, 1 + fraction].

    The mass is perturbed as inertia only: weight and buoyancy (the vehicle's trim, which
    is weighed separately) are kept, as are the moments of inertia and the thrusters.
    """
    if not (math.isfinite(fraction) and 0.0 <= fraction < 1.0):
        raise ValueError(f"fraction = {fraction!r}: expected a relative perturbation in [0, 1)")

    def scale(values: Sequence[float]) -> tuple[float, ...]:
        factors = rng.uniform(1.0 - fraction, 1.0 + fraction, size=len(values))
        return tuple(float(v * f) for v, f in zip(values, factors))

    return dataclasses.replace(
        params,
        mass_kg=scale((params.mass_kg,))[0],
        added_mass=scale(params.added_mass),
        linear_damping=scale(params.linear_damping),
        quadratic_damping=scale(params.quadratic_damping),
    )


class BatchPlant:
    """N vehicles with different parameters and one thruster layout, as (N, ...) arrays."""

    def __init__(
        self,
        params_list: Sequence[VehicleParams],
        *,
        seed: int = 0,
        currents_ned_m_s: np.ndarray | Sequence[Sequence[float]] | None = None,
        physics_dt_s: float = 0.005,
        model: PlantModel = "6dof",
        initial_eta: np.ndarray | Sequence[float] | None = None,
        initial_nu: np.ndarray | Sequence[float] | None = None,
        floor: FloorParams | None = None,
        compiled: bool | None = None,
    ) -> None:
        """``compiled``: step with :mod:`sim.batch_kernel` (None: when numba is installed and
        the model is 6-DOF without a floor; True: insist, ValueError where it cannot; False:
        the numpy path)."""
        check_model(model)
        check_physics_dt(physics_dt_s)
        plist = list(params_list)
        if not plist:
            raise ValueError("params_list is empty: expected at least one vehicle")
        first = plist[0]
        first_b = first.allocation_array()
        for i, p in enumerate(plist[1:], start=1):
            # the same tuple of tuples is the same matrix (a Monte Carlo's vehicles share it):
            # np.allclose only for the others (it cost more than the batch's first 20 ticks)
            if p.n_thrusters != first.n_thrusters or (
                p.allocation_matrix != first.allocation_matrix and not np.allclose(p.allocation_array(), first_b)
            ):
                raise ValueError(
                    f"params_list[{i}] ({p.name}): expected the same thruster layout as params_list[0]"
                )
            if p.thrust_curve != first.thrust_curve or [t.reversed for t in p.thrusters] != [
                t.reversed for t in first.thrusters
            ]:
                raise ValueError(
                    f"params_list[{i}] ({p.name}): expected the same thrust curve and reversed flags"
                )
        self.params_list = tuple(plist)
        self.model = model
        self.physics_dt_s = physics_dt_s
        self.size = len(plist)
        self._body = RigidBody.from_params(plist)
        self._rhs = RigidBodyRhs(self._body) if model == "6dof" else DecoupledRhs(self._body)
        if floor is not None:  # sim.floor: contact with a flat floor (off: the plain rhs)
            m_z = heave_mass(self._body.mass, self._body.added[..., 2])
            check_floor(floor, m_z, physics_dt_s)
            self._rhs = FloorContact(self._rhs, floor, m_z, self._body.hull_height, batch=True)  # type: ignore[assignment]
        time_constants = np.array([[t.time_constant_s for t in p.thrusters] for p in plist])
        self._thrusters = ThrusterBank(
            first.thrusters,
            first.thrust_curve,
            first.allocation_array(),
            batch=self.size,
            time_constants_s=time_constants,
        )
        if currents_ned_m_s is None:
            self._current: np.ndarray | None = None
        else:
            cur = np.broadcast_to(np.asarray(currents_ned_m_s, dtype=float), (self.size, 3)).copy()
            if not np.all(np.isfinite(cur)):
                raise ValueError("currents_ned_m_s: expected finite velocities (m/s)")
            self._current = np.ascontiguousarray(cur.T) if np.any(cur) else None  # (3, N)
        kernel_fits = batch_kernel.AVAILABLE and type(self._rhs) is RigidBodyRhs
        if compiled and not kernel_fits:
            raise ValueError(
                "compiled=True: the compiled step needs numba and the 6-DOF model without a floor"
                + ("" if batch_kernel.AVAILABLE else " (numba is not installed)")
            )
        self._kernel = (
            batch_kernel.KernelPlant(self._rhs, self._current is not None)  # type: ignore[arg-type]
            if kernel_fits and compiled is not False
            else None
        )
        eta, nu = initial_state(initial_eta, initial_nu, model, batch=self.size)
        self._y = np.ascontiguousarray(np.concatenate((eta, nu), axis=-1).T)  # (12, N), one row per component
        self._time_s = 0.0
        self._rng = np.random.default_rng(seed)
        self._sensors = first.sensors
        self._held: dict[str, np.ndarray] = {}
        self._next_sample = {"depth": 0.0, "ahrs": 0.0, "dvl": 0.0}

    @property
    def compiled(self) -> bool:
        """True when :meth:`step` runs the compiled kernel (sim.batch_kernel), False: numpy."""
        return self._kernel is not None

    @property
    def time_s(self) -> float:
        return self._time_s

    @property
    def eta(self) -> np.ndarray:
        """(N, 6): north, east, down (m), roll, pitch, yaw (rad, in (-pi, pi])."""
        return self._y[:6].T.copy()

    @property
    def nu(self) -> np.ndarray:
        """(N, 6): u, v, w (m/s, over ground) and p, q, r (rad/s), body FRD."""
        return self._y[6:].T.copy()

    @property
    def thrust_n(self) -> np.ndarray:
        """(N, n) thrust of each thruster now (N)."""
        return self._thrusters.thrust_n

    @property
    def commands(self) -> np.ndarray:
        return self._thrusters.commands

    def set_commands(self, normalised: ArrayLike) -> None:
        """(N, n) normalised commands, clipped to [-1, 1]."""
        self._thrusters.set_commands(normalised)

    def step(self, dt_s: float) -> None:
        """Advance every vehicle by ``dt_s`` in RK4 steps of at most ``physics_dt_s``."""
        count, h = substeps(dt_s, self.physics_dt_s)
        if self._kernel is not None:  # all sub-steps in one compiled call, in place
            self._kernel.step(self._y, self._thrusters.advance(h, count), self._current, h)
            self._time_s = self._time_s + count * h
            return
        wrenches = np.moveaxis(self._thrusters.advance(h, count), -1, 1)  # (count, 6, N)
        rhs, current = self._rhs, self._current
        t0, y = self._time_s, self._y
        stacked = rhs.stacked if isinstance(rhs, RigidBodyRhs) else None
        for k in range(count):
            tau = wrenches[k]
            if stacked is not None:  # the 6-DOF rows stacked (the same bits), RK4 in place
                y = rk4_step_stacked(stacked, y, tau, current, h)
            else:
                def f(_t: float, s: np.ndarray, tau: np.ndarray = tau) -> np.ndarray:
                    return np.array(rhs(s, tau, current))

                y = rk4_step(f, t0 + k * h, y, h)
            y[5] = np.pi - np.mod(np.pi - y[5], 2.0 * np.pi)
        self._y = y
        self._time_s = t0 + count * h

    def measure(self, rng: np.random.Generator | None = None, noise: bool = True) -> dict[str, np.ndarray]:
        """Sensor readings of all vehicles, sample-and-hold at each sensor's rate.

        Keys: depth_m (N,), roll_rad, pitch_rad, heading_rad, yaw_rate_rad_s (N,),
        dvl_velocity_m_s (N, 3), dvl_valid (N,), altitude_m (N,), and the sim time of the
        held samples depth_time_s, attitude_time_s, dvl_time_s (scalars). ``noise=False``
        gives the true values (no noise, bias or random dropouts); the DVL validity rules
        for surface and altitude always apply. No latency. ``rng`` defaults to the
        plant's own generator seeded from ``seed``.
        """
        rng = self._rng if rng is None else rng
        t = self._time_s
        eta, nu = self._y[:6].T, self._y[6:].T
        n = self.size
        s = self._sensors

        def gauss(sd: float, shape: int | tuple[int, ...] = n) -> np.ndarray | float:
            return sd * rng.standard_normal(shape) if noise else 0.0

        if self._due("depth", s.depth.rate_hz):
            bias = s.depth.bias_m if noise else 0.0
            self._held["depth_m"] = eta[:, 2] + bias + gauss(s.depth.noise_sd_m)
            self._held["depth_time_s"] = np.asarray(t)
        if self._due("ahrs", s.ahrs.rate_hz):
            a = s.ahrs
            self._held["roll_rad"] = eta[:, 3] + gauss(a.attitude_noise_sd_rad)
            self._held["pitch_rad"] = eta[:, 4] + gauss(a.attitude_noise_sd_rad)
            head = eta[:, 5] + (a.heading_bias_rad if noise else 0.0) + gauss(a.heading_noise_sd_rad)
            self._held["heading_rad"] = np.pi - np.mod(np.pi - head, 2.0 * np.pi)
            self._held["yaw_rate_rad_s"] = (
                nu[:, 5] + (a.yaw_rate_bias_rad_s if noise else 0.0) + gauss(a.yaw_rate_noise_sd_rad_s)
            )
            self._held["attitude_time_s"] = np.asarray(t)
        if self._due("dvl", s.dvl.rate_hz):
            d = s.dvl
            altitude = d.water_depth_m - eta[:, 2]
            valid = (
                (eta[:, 2] >= d.min_depth_m) & (altitude >= d.min_altitude_m) & (altitude <= d.max_altitude_m)
            )
            if noise:
                valid &= rng.random(n) >= d.dropout_probability
                if (
                    d.burst_length_s > 0.0
                    and math.fmod(t + 1e-9, d.burst_period_s) >= d.burst_period_s - d.burst_length_s
                ):
                    valid[:] = False
            velocity = nu[:, :3] + (d.bias_m_s if noise else 0.0) + gauss(d.noise_sd_m_s, (n, 3))
            self._held["dvl_velocity_m_s"] = np.where(valid[:, None], velocity, np.nan)
            self._held["altitude_m"] = np.where(valid, altitude + gauss(d.altitude_noise_sd_m), np.nan)
            self._held["dvl_valid"] = valid
            self._held["dvl_time_s"] = np.asarray(t)
        return {k: v.copy() for k, v in self._held.items()}

    def _due(self, sensor: str, rate_hz: float) -> bool:
        if self._time_s + 1e-9 < self._next_sample[sensor]:
            return False
        self._next_sample[sensor] = (math.floor(self._time_s * rate_hz + 1e-9) + 1) / rate_hz
        return True
