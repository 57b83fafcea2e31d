"""The references the issue-14 figures are measured against, in the same run.

- :class:`BareChain`: FSMC on 4 axes + 8-thruster allocation + inverse thrust curve + PWM
  for one vehicle in plain Python floats, nothing else (no estimator, no safety, no driver,
  no logging): the floor a tick's control work can reach in CPython.
- :func:`fossen_reference_rtf`: a minimal 6-DOF simulator in the style of Fossen's
  PythonVehicleSimulator (``mainLoop.simulate``: for each 50 Hz sample, the vehicle's
  autopilot, the signals appended to a table with ``np.vstack``, the dynamics integrated
  by forward Euler with numpy matrices, ``M^-1 (tau - C(nu) nu - D(nu) nu - g(eta))``, and
  the attitude by ``attitudeEuler``), for the BlueROV2 Heavy, no logging. The package itself
  is not on PyPI (it is installed from its repository), so this is our own minimal loop with
  its structure and per-step numpy work, not its code; the engineers' figure the issue quotes
  (59-72x real time) is of that package's loop on this machine class.
"""

from __future__ import annotations

import bisect
import math
import time

import numpy as np

from vehicle.params import VehicleParams

# -- the bare chain --------------------------------------------------------------------------

_RULES = (  # the fuzzy rule table's output centres (station.control.fuzzy.RULE_TABLE)
    (1.0, 1.0, 1.0, 0.5, 0.0),
    (1.0, 1.0, 0.5, 0.0, 0.5),
    (1.0, 0.5, 0.0, 0.5, 1.0),
    (0.5, 0.0, 0.5, 1.0, 1.0),
    (0.0, 0.5, 1.0, 1.0, 1.0),
)


def _grid(x: float) -> tuple[int, float]:
    x = -1.0 if x < -1.0 else (1.0 if x > 1.0 else x)
    position = (x + 1.0) * 2.0
    i = min(int(position), 3)
    return i, position - i


class BareChain:
    """FSMC (4 axes) -> wrench -> allocation (8 thrusters) -> inverse curve -> PWM, floats."""

    def __init__(self, params: VehicleParams) -> None:
        added = params.added_mass
        self.inertia = [params.mass_kg - added[0], params.mass_kg - added[1], params.mass_kg - added[2],
                        params.inertia_kg_m2[2] - added[5]]
        dof = (0, 1, 2, 5)
        self.lin = [params.linear_damping[i] for i in dof]
        self.quad = [params.quadratic_damping[i] for i in dof]
        self.net = params.weight_n - params.buoyancy_n
        self.c = [1.0, 1.0, 1.0, 1.0]
        self.eps = [0.05, 0.05, 0.05, 0.05]
        self.phi = [0.1, 0.1, 0.1, 0.1]
        self.k_min = [0.2, 0.2, 0.2, 0.2]
        self.k_max = [2.0, 2.0, 2.0, 2.0]
        self.slope_e = [1.0, 1.0, 1.0, 1.0]
        self.slope_de = [2.0, 2.0, 2.0, 2.0]
        b = params.allocation_array()
        self.pinv = np.linalg.pinv(b).tolist()  # (8, 6)
        curve = params.thrust_curve
        self.f_max = max(curve.thrust_n)
        self.f_min = min(curve.thrust_n)
        # inverse curve: thrust -> command on the monotone part
        pairs = sorted(set(zip(curve.thrust_n, curve.command)))
        self.inv_thrust = [p[0] for p in pairs]
        self.inv_command = [p[1] for p in pairs]

    def step(self, position: list[float], velocity: list[float], ref: list[float], ref_v: list[float],
             ref_a: list[float]) -> list[int]:
        psi = position[3]
        cs, sn = math.cos(psi), math.sin(psi)
        dn, de = position[0] - ref[0], position[1] - ref[1]
        dpsi = math.remainder(psi - ref[3], 2.0 * math.pi)
        e1 = (cs * dn + sn * de, cs * de - sn * dn, position[2] - ref[2], dpsi)
        vd = (cs * ref_v[0] + sn * ref_v[1], cs * ref_v[1] - sn * ref_v[0], ref_v[2], ref_v[3])
        ad = (cs * ref_a[0] + sn * ref_a[1], cs * ref_a[1] - sn * ref_a[0], ref_a[2], ref_a[3])
        force = [0.0] * 4
        for i in range(4):
            e2 = velocity[i] - vd[i]
            s = self.c[i] * e1[i] + e2
            a, ta = _grid(e1[i] * self.slope_e[i])
            b, tb = _grid(e2 * self.slope_de[i])
            low = _RULES[a][b] + (_RULES[a][b + 1] - _RULES[a][b]) * tb
            high = _RULES[a + 1][b] + (_RULES[a + 1][b + 1] - _RULES[a + 1][b]) * tb
            k = self.k_min[i] + (self.k_max[i] - self.k_min[i]) * (low + (high - low) * ta)
            sat = s / self.phi[i]
            sat = -1.0 if sat < -1.0 else (1.0 if sat > 1.0 else sat)
            v = velocity[i]
            f_vis = self.lin[i] * v + self.quad[i] * v * abs(v) + (self.net if i == 2 else 0.0)
            u = ad[i] - f_vis / self.inertia[i] - self.eps[i] * sat - k * s - self.c[i] * e2
            force[i] = self.inertia[i] * u
        tau = (force[0], force[1], force[2], 0.0, 0.0, force[3])
        thrust = [sum(row[j] * tau[j] for j in range(6)) for row in self.pinv]
        peak = max(max(thrust) / self.f_max, min(thrust) / self.f_min, 1.0)
        pwm = []
        inv_t, inv_c = self.inv_thrust, self.inv_command
        for f in thrust:
            f = f / peak
            j = min(max(bisect.bisect_left(inv_t, f), 1), len(inv_t) - 1)
            t0, t1 = inv_t[j - 1], inv_t[j]
            command = inv_c[j - 1] + (inv_c[j] - inv_c[j - 1]) * (f - t0) / (t1 - t0)
            pwm.append(int(round(1500.0 + 400.0 * command)))
        return pwm


def bare_chain_us(params: VehicleParams, steps: int) -> np.ndarray:
    """Per-step wall time (us) of :class:`BareChain` over varying states."""
    chain = BareChain(params)
    rng = np.random.default_rng(0)
    states = rng.normal(size=(steps, 5, 4)).tolist()
    times = np.empty(steps)
    clock = time.perf_counter_ns
    for k in range(min(steps, 200)):  # warm up
        chain.step(*states[k])
    for k in range(steps):
        t0 = clock()
        chain.step(*states[k])
        times[k] = clock() - t0
    return times / 1000.0


# -- the PythonVehicleSimulator-style loop -----------------------------------------------------

def _smtrx(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _m2c(m: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """Coriolis-centripetal matrix from a 6x6 mass matrix (Fossen 2021, eq. 3.46 form)."""
    m = 0.5 * (m + m.T)
    m11, m12, m21, m22 = m[0:3, 0:3], m[0:3, 3:6], m[3:6, 0:3], m[3:6, 3:6]
    nu1, nu2 = nu[0:3], nu[3:6]
    dt_dnu1 = m11 @ nu1 + m12 @ nu2
    dt_dnu2 = m21 @ nu1 + m22 @ nu2
    c = np.zeros((6, 6))
    c[0:3, 3:6] = -_smtrx(dt_dnu1)
    c[3:6, 0:3] = -_smtrx(dt_dnu1)
    c[3:6, 3:6] = -_smtrx(dt_dnu2)
    return c


def _gvect(w: float, b: float, theta: float, phi: float, r_bg: np.ndarray, r_bb: np.ndarray) -> np.ndarray:
    sth, cth, sphi, cphi = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    return np.array([
        (w - b) * sth,
        -(w - b) * cth * sphi,
        -(w - b) * cth * cphi,
        -(r_bg[1] * w - r_bb[1] * b) * cth * cphi + (r_bg[2] * w - r_bb[2] * b) * cth * sphi,
        (r_bg[2] * w - r_bb[2] * b) * sth + (r_bg[0] * w - r_bb[0] * b) * cth * cphi,
        -(r_bg[0] * w - r_bb[0] * b) * cth * sphi - (r_bg[1] * w - r_bb[1] * b) * sth,
    ])


def _attitude_euler(eta: np.ndarray, nu: np.ndarray, dt: float) -> np.ndarray:
    phi, theta, psi = eta[3], eta[4], eta[5]
    cphi, sphi, cth, sth, cpsi, spsi = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                                        math.cos(psi), math.sin(psi))
    r = np.array([
        [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
        [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
        [-sth, cth * sphi, cth * cphi],
    ])
    t = np.array([
        [1.0, sphi * sth / cth, cphi * sth / cth],
        [0.0, cphi, -sphi],
        [0.0, sphi / cth, cphi / cth],
    ])
    out = eta.copy()
    out[0:3] = eta[0:3] + dt * (r @ nu[0:3])
    out[3:6] = eta[3:6] + dt * (t @ nu[3:6])
    return out


class FossenRov:
    """BlueROV2 Heavy in the PythonVehicleSimulator mould: matrices built per step."""

    def __init__(self, params: VehicleParams) -> None:
        m = params.mass_kg
        ix, iy, iz = params.inertia_kg_m2
        self.mrb = np.diag([m, m, m, ix, iy, iz])
        self.ma = -np.diag(params.added_mass)
        self.minv = np.linalg.inv(self.mrb + self.ma)
        self.lin = -np.asarray(params.linear_damping, dtype=float)
        self.quad = -np.asarray(params.quadratic_damping, dtype=float)
        self.w, self.b = params.weight_n, params.buoyancy_n
        self.r_bg = np.asarray(params.r_g_m, dtype=float)
        self.r_bb = np.asarray(params.r_b_m, dtype=float)
        self.b_matrix = params.allocation_array()
        self.pinv = np.linalg.pinv(self.b_matrix)
        self.f_max = params.thrust_curve.max_forward_n
        self.t_thruster = 0.15
        self.nu = np.zeros(6)
        self.u_actual = np.zeros(params.n_thrusters)
        self.dim_u = params.n_thrusters
        self.z_d, self.psi_d = 2.0, math.radians(30.0)
        self.e_int = np.zeros(6)

    def depth_heading_autopilot(self, eta: np.ndarray, nu: np.ndarray, dt: float) -> np.ndarray:
        """PID on depth and heading, PD on roll and pitch, surge held; thrust per thruster."""
        e = np.array([0.0, 0.0, eta[2] - self.z_d, eta[3], eta[4], math.remainder(eta[5] - self.psi_d, 2 * math.pi)])
        self.e_int = self.e_int + dt * e
        kp = np.array([0.0, 0.0, 40.0, 20.0, 20.0, 10.0])
        kd = np.array([20.0, 20.0, 30.0, 5.0, 5.0, 5.0])
        ki = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.5])
        tau = -kp * e - kd * nu - ki * self.e_int
        return np.clip(self.pinv @ tau, -self.f_max, self.f_max)

    def dynamics(self, eta: np.ndarray, nu: np.ndarray, u_actual: np.ndarray, u_control: np.ndarray,
                 dt: float) -> tuple[np.ndarray, np.ndarray]:
        c = _m2c(self.mrb, nu) + _m2c(self.ma, nu)
        d = np.diag(self.lin + self.quad * np.abs(nu))
        g = _gvect(self.w, self.b, eta[4], eta[3], self.r_bg, self.r_bb)
        tau = self.b_matrix @ u_actual
        nu_dot = self.minv @ (tau - (c + d) @ nu - g)
        u_dot = (u_control - u_actual) / self.t_thruster
        return nu + dt * nu_dot, u_actual + dt * u_dot


def fossen_simulate(params: VehicleParams, n: int, sample_time: float = 0.02) -> np.ndarray:
    """``mainLoop.simulate``'s loop for ``n`` samples; returns the signal table."""
    vehicle = FossenRov(params)
    eta = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    nu, u_actual = vehicle.nu, vehicle.u_actual
    sim_data = np.empty([0, 12 + 2 * vehicle.dim_u], float)
    for _ in range(n + 1):
        u_control = vehicle.depth_heading_autopilot(eta, nu, sample_time)
        signals = np.append(np.append(np.append(eta, nu), u_control), u_actual)
        sim_data = np.vstack([sim_data, signals])
        nu, u_actual = vehicle.dynamics(eta, nu, u_actual, u_control, sample_time)
        eta = _attitude_euler(eta, nu, sample_time)
    return sim_data


def fossen_reference_rtf(params: VehicleParams, sim_s: float) -> tuple[float, np.ndarray]:
    """Real-time factor of :func:`fossen_simulate` over ``sim_s`` seconds at 50 Hz, and its table."""
    n = int(round(sim_s / 0.02))
    t0 = time.perf_counter()
    table = fossen_simulate(params, n)
    return sim_s / (time.perf_counter() - t0), table
