"""Closed loop: controller + allocation + thruster map + the 6-DOF simulator, true state.

Control at 50 Hz in a plain loop (no estimator, no clock): read eta/nu from the sim, run the
law, allocate [X, Y, Z, 0, 0, N], map to normalised commands, step the sim one period.
References are trapezoidal (velocity- and acceleration-limited) profiles computed here, or a
plain step. The vehicle is the BlueROV2 Heavy built by hand from vehicle-data.md (von Benzon
2022 set B, Wu 2018 geometry, T200 16 V curve), and once more from the shipped vehicle file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from sim.vehicle import SimVehicle
from station.allocation import Allocator
from station.config.controller import load_controller
from station.config.vehicle import load_vehicle
from station.control import make_controller, nominal_model
from station.control.errors import wrap_angle
from station.control.types import AxisReference, AxisState
from station.thruster_map import ThrusterMap
from vehicle.params import ThrustCurve, ThrusterParams, VehicleParams

DT_S = 0.02  # 50 Hz control
DEG = math.pi / 180.0
KGF = 9.80665
T200_16V = [
    (1100, -4.07), (1140, -3.66), (1180, -2.99), (1220, -2.45), (1260, -1.94), (1300, -1.44),
    (1340, -1.02), (1380, -0.65), (1420, -0.32), (1460, -0.07), (1468, -0.04), (1472, 0.0),
    (1528, 0.0), (1532, 0.04), (1540, 0.08), (1580, 0.40), (1620, 0.82), (1660, 1.28),
    (1700, 1.82), (1740, 2.43), (1780, 3.11), (1820, 3.82), (1860, 4.65), (1900, 5.25),
]  # fmt: skip
R2 = 1.0 / math.sqrt(2.0)
# Heavy geometry, vehicle-data.md section 2 (T6, T7 pointing +z as in Wu's matrix)
GEOMETRY = [
    ((0.156, 0.111, 0.085), (R2, -R2, 0.0)),
    ((0.156, -0.111, 0.085), (R2, R2, 0.0)),
    ((-0.156, 0.111, 0.085), (-R2, -R2, 0.0)),
    ((-0.156, -0.111, 0.085), (-R2, R2, 0.0)),
    ((0.120, 0.218, 0.0), (0.0, 0.0, -1.0)),
    ((0.120, -0.218, 0.0), (0.0, 0.0, 1.0)),
    ((-0.120, 0.218, 0.0), (0.0, 0.0, 1.0)),
    ((-0.120, -0.218, 0.0), (0.0, 0.0, -1.0)),
]


def heavy_by_hand() -> VehicleParams:
    positions = np.array([g[0] for g in GEOMETRY])
    directions = np.array([g[1] for g in GEOMETRY])
    B = np.vstack([directions.T, np.cross(positions, directions).T])  # columns [e; r x e]
    return VehicleParams(
        name="bluerov2_heavy_by_hand",
        mass_kg=13.5,
        inertia_kg_m2=(0.26, 0.23, 0.37),
        r_g_m=(0.0, 0.0, 0.0),
        r_b_m=(0.0, 0.0, -0.01),
        weight_n=132.6,
        buoyancy_n=131.6,
        added_mass=(-6.36, -7.12, -18.68, -0.189, -0.135, -0.222),
        linear_damping=(-13.7, 0.0, -33.0, 0.0, -0.8, 0.0),
        quadratic_damping=(-141.0, -217.0, -190.0, -1.19, -0.47, -1.5),
        thrusters=tuple(ThrusterParams(f"T{i + 1}", p, d) for i, (p, d) in enumerate(GEOMETRY)),
        thrust_curve=ThrustCurve(
            tuple((pwm - 1500) / 400 for pwm, _ in T200_16V), tuple(kgf * KGF for _, kgf in T200_16V)
        ),
        allocation_matrix=tuple(tuple(row) for row in B.tolist()),
    )


def trapezoid(t: float, distance: float, v_max: float, a_max: float) -> tuple[float, float, float]:
    """Position, velocity, acceleration at t of a rest-to-rest move over ``distance``."""
    sign = 1.0 if distance >= 0 else -1.0
    d = abs(distance)
    t_acc = min(v_max / a_max, math.sqrt(d / a_max))
    v_peak = a_max * t_acc
    t_cruise = (d - a_max * t_acc**2) / v_peak if v_peak > 0 else 0.0
    if t <= 0:
        return 0.0, 0.0, 0.0
    if t < t_acc:
        return sign * 0.5 * a_max * t**2, sign * a_max * t, sign * a_max
    d_acc = 0.5 * a_max * t_acc**2
    if t < t_acc + t_cruise:
        return sign * (d_acc + v_peak * (t - t_acc)), sign * v_peak, 0.0
    t_dec = t - t_acc - t_cruise
    if t_dec < t_acc:
        return sign * (d_acc + v_peak * t_cruise + v_peak * t_dec - 0.5 * a_max * t_dec**2), sign * (
            v_peak - a_max * t_dec
        ), -sign * a_max
    return sign * d, 0.0, 0.0


@dataclass
class Run:
    time_s: np.ndarray
    position: np.ndarray  # (steps, 4): north, east, depth, heading
    roll_pitch: np.ndarray  # (steps, 2)
    max_thrust_n: float


def fly(params: VehicleParams, controller_name: str, start: list[float], reference, duration_s: float = 30.0) -> Run:  # type: ignore[no-untyped-def]
    """Step the closed loop; ``reference(t) -> AxisReference``."""
    controller = make_controller(load_controller(controller_name), nominal_model(params))
    tmap = ThrusterMap(params.thrust_curve, [t.reversed for t in params.thrusters])
    allocator = Allocator(params.allocation_array(), *tmap.thrust_limits())
    sim = SimVehicle(params, seed=1, initial_eta=[start[0], start[1], start[2], 0.0, 0.0, start[3]])
    steps = int(round(duration_s / DT_S))
    times, positions, attitude = np.empty(steps), np.empty((steps, 4)), np.empty((steps, 2))
    max_thrust = 0.0
    tau = np.zeros(6)
    for i in range(steps):
        eta, nu = sim.eta, sim.nu
        state = AxisState(eta[[0, 1, 2, 5]], nu[[0, 1, 2, 5]])
        out = controller.update(state, reference(sim.time_s), DT_S)
        tau[[0, 1, 2, 5]] = out.force
        allocation = allocator.allocate(tau)
        max_thrust = max(max_thrust, float(np.abs(allocation.thrust_n).max()))
        sim.set_commands(tmap.normalised(allocation.thrust_n))
        sim.step(DT_S)
        times[i] = sim.time_s
        positions[i] = sim.eta[[0, 1, 2, 5]]
        attitude[i] = sim.eta[[3, 4]]
    return Run(times, positions, attitude, max_thrust)


def hold(position: list[float]):  # type: ignore[no-untyped-def]
    fixed = AxisReference(np.array(position, dtype=float), np.zeros(4), np.zeros(4))
    return lambda t: fixed


def profile(start: list[float], axis: int, distance: float, v_max: float, a_max: float):  # type: ignore[no-untyped-def]
    def reference(t: float) -> AxisReference:
        p, v, a = trapezoid(t, distance, v_max, a_max)
        position = np.array(start, dtype=float)
        velocity, acceleration = np.zeros(4), np.zeros(4)
        position[axis] += p
        velocity[axis], acceleration[axis] = v, a
        return AxisReference(position, velocity, acceleration)

    return reference


CONTROLLERS = ["fsmc", "smc", "pid"]


@pytest.fixture(scope="module")
def heavy() -> VehicleParams:
    return heavy_by_hand()


@pytest.mark.parametrize("name", CONTROLLERS)
def test_depth_step_0_to_2_m_settles(heavy: VehicleParams, name: str) -> None:
    run = fly(heavy, name, [0.0, 0.0, 0.0, 0.0], profile([0.0, 0.0, 0.0, 0.0], 2, 2.0, 0.3, 0.2))
    settled = run.time_s >= 25.0
    assert np.all(np.abs(run.position[settled, 2] - 2.0) < 0.05), run.position[-1]
    # the other axes hold: no drift in the horizontal plane or in heading, level attitude
    assert np.all(np.abs(run.position[:, :2]) < 0.1)
    assert np.all(np.abs(wrap_angle(run.position[:, 3])) < 2 * DEG)
    assert np.all(np.abs(run.roll_pitch) < 5 * DEG)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_heading_step_0_to_90_deg_settles(heavy: VehicleParams, name: str) -> None:
    start = [0.0, 0.0, 1.0, 0.0]
    run = fly(heavy, name, start, profile(start, 3, 90 * DEG, 0.5, 0.5))
    settled = run.time_s >= 25.0
    assert np.all(np.abs(wrap_angle(run.position[settled, 3] - 90 * DEG)) < 2 * DEG), run.position[-1]
    assert np.all(np.abs(run.position[settled, 2] - 1.0) < 0.05)


def test_fsmc_rides_a_raw_depth_step_within_the_force_limit(heavy: VehicleParams) -> None:
    run = fly(heavy, "fsmc", [0.0, 0.0, 0.0, 0.0], hold([0.0, 0.0, 2.0, 0.0]))
    settled = run.time_s >= 25.0
    assert np.all(np.abs(run.position[settled, 2] - 2.0) < 0.05)
    assert run.max_thrust_n <= 5.25 * KGF + 1e-6


@pytest.mark.parametrize("name", CONTROLLERS)
def test_north_step_at_heading_90_moves_north_not_east(heavy: VehicleParams, name: str) -> None:
    start = [0.0, 0.0, 1.0, 90 * DEG]
    run = fly(heavy, name, start, profile(start, 0, 2.0, 0.2, 0.1))
    settled = run.time_s >= 25.0
    assert np.all(np.abs(run.position[settled, 0] - 2.0) < 0.05), run.position[-1]
    assert np.all(np.abs(run.position[:, 1]) < 0.15)  # never wanders east or west
    assert np.all(np.abs(wrap_angle(run.position[:, 3] - 90 * DEG)) < 3 * DEG)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_heading_179_to_minus_179_turns_2_degrees(heavy: VehicleParams, name: str) -> None:
    run = fly(heavy, name, [0.0, 0.0, 1.0, 179 * DEG], hold([0.0, 0.0, 1.0, -179 * DEG]), duration_s=15.0)
    error = wrap_angle(run.position[:, 3] + 179 * DEG)
    # always within a few degrees of the target through the +-180 seam: never through 0
    assert np.all(np.abs(np.abs(run.position[:, 3]) - math.pi) < 4 * DEG)
    assert np.all(np.abs(error[run.time_s >= 10.0]) < 1 * DEG)


def test_shipped_vehicle_file_holds_depth_too() -> None:
    params = load_vehicle("bluerov2_heavy").to_params()
    run = fly(params, "fsmc", [0.0, 0.0, 0.0, 0.0], profile([0.0, 0.0, 0.0, 0.0], 2, 2.0, 0.3, 0.2))
    assert np.all(np.abs(run.position[run.time_s >= 25.0, 2] - 2.0) < 0.05)
