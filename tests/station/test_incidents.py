"""Issue 9's incidents in the lockstep simulator, each ending in a failsafe with neutral thrust
and its cause (with the measured value) in the log, and the no-false-trip sweep: the shipped
missions with the shipped vehicles and controllers never trip an outcome monitor.

(a) thrusters pushing opposite to the vehicle file (T1..T5 and T8, as the ArduSub SITL run
    found): flipped in the simulated vehicle only; the station flies its own file.
(b) arming before the vehicle's status: tests/station/test_prearm.py (loop) and
    tests/station/test_rehearsals.py (the README's commands).
(c) a vehicle 40 % less damped than its file (all linear and quadratic damping x 0.6), with
    a 0.15 s measurement latency as on a HIL link: the simulated vehicle is a scaled copy of the
    station's params. The same latency with the file's own damping flies clean (checked). In
    this simulator the mismatch shows as a roll/pitch limit cycle (the leveller), not the
    +-2.5 m surge cycle of the HIL report; that one is fed to the monitor directly in
    tests/station/test_outcomes.py.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from drivers.fault_plan import FaultPlan, FaultSpec
from station.config.station import load_station
from station.logging.reader import read_run
from station.paths import config_dir
from station.plant import simulated_vehicle
from station.runtime import build_station
from station.safety import SafetyState

WRONG_WAY = (0, 1, 2, 3, 4, 7)  # T1..T5 and T8 (0-based)


def fly(mission, *, tmp_path=None, vehicle="bluerov2_heavy", controller="fsmc", flown=None, latency_s=0.0,
        duration_s=None):
    """The mission in lockstep; ``flown(params)`` gives the simulated vehicle. Returns
    (tick results, loop, run log or None)."""
    faults = FaultPlan(fault=[FaultSpec(kind="latency", start_s=0.0, delay_s=latency_s)]) if latency_s else None
    resolved = load_station("sim", mission=mission, controller=controller, vehicle=vehicle, faults=faults)
    start = resolved.mission.start
    params = resolved.vehicle.to_params()
    sim_vehicle = None if flown is None else flown(params)
    log = None if tmp_path is None else tmp_path / "run.mcap"
    st = build_station(resolved, lockstep=True, log_path=log, sim_vehicle=sim_vehicle,
                       driver_overrides={"start_depth_m": start.depth_m, "start_heading_deg": start.heading_deg,
                                         "start_north_m": start.north_m, "start_east_m": start.east_m})
    results = []
    st.loop.arm()
    st.loop.start_mission(resolved.mission)
    st.loop.run(resolved.mission.duration_s if duration_s is None else duration_s, on_tick=results.append)
    st.close()
    return results, st.loop, None if log is None else read_run(log)


def wrong_way(params):
    thrusters = tuple(dataclasses.replace(t, reversed=not t.reversed) if i in WRONG_WAY else t
                      for i, t in enumerate(params.thrusters))
    return dataclasses.replace(params, thrusters=thrusters)


def less_damped(params):
    return simulated_vehicle(params, None, "damping=0.6")


def first_failsafe(results):
    return next((r for r in results if r.safety_state == SafetyState.FAILSAFE), None)


def check_ends_neutral(results, tripped, run, kind):
    after = [r for r in results if r.t_s > tripped.t_s]
    assert after and all(r.commands.is_neutral for r in after)  # neutral from the next tick on
    events = [m["message"] for _, m in run.messages["/events"]]
    outcome = [e for e in events if e.startswith(f"outcome failsafe (neutral): {kind}:")]
    assert outcome, events
    assert any(e.startswith("safety: MISSION -> FAILSAFE (" + kind) for e in events), events
    return outcome[0]


def test_a_wrong_thruster_directions_trip_the_attitude_failsafe_within_seconds(tmp_path):
    results, loop, run = fly("pool_box", tmp_path=tmp_path, flown=wrong_way, duration_s=20.0)
    tripped = first_failsafe(results)
    assert tripped is not None, "no failsafe"
    assert tripped.t_s - results[0].t_s < 6.0  # the dive starts at t = 2 s
    text = check_ends_neutral(results, tripped, run, "attitude")
    angle = float(text.split(" deg beyond")[0].split()[-1])
    assert 35.0 < angle < 90.0  # the measured angle, caught before the vehicle is upside down


def test_c_a_vehicle_less_damped_than_its_file_trips_the_limit_cycle_failsafe(tmp_path):
    results, loop, run = fly("pool_box", tmp_path=tmp_path, flown=less_damped, latency_s=0.15, duration_s=30.0)
    tripped = first_failsafe(results)
    assert tripped is not None, "no failsafe"
    text = check_ends_neutral(results, tripped, run, "oscillation")
    assert "limit cycle" in text and "peak to peak" in text
    t0 = results[0].t_s
    onset = next(r.t_s for r in results if max(abs(r.state.roll_rad), abs(r.state.pitch_rad)) > math.radians(10))
    assert tripped.t_s - onset < 6.0, (onset - t0, tripped.t_s - t0)  # a few seconds after it starts


def test_c_the_same_latency_with_the_files_damping_flies_clean():
    results, loop, _ = fly("pool_box", latency_s=0.15, duration_s=30.0)
    assert first_failsafe(results) is None, loop.supervisor.failsafe_causes


# -- no false trips -------------------------------------------------------------------------
MISSIONS = sorted(p.stem for p in (config_dir() / "missions").glob("*.toml"))
VEHICLES = sorted(p.stem for p in (config_dir() / "vehicles").glob("*.toml"))
CONTROLLERS = sorted(p.stem for p in (config_dir() / "controllers").glob("*.toml"))


def check_clean(results, loop):
    assert first_failsafe(results) is None, loop.supervisor.failsafe_causes
    assert results[-1].safety_state == SafetyState.MISSION


@pytest.mark.parametrize("mission", MISSIONS)
def test_every_shipped_mission_flies_without_an_outcome_trip(mission):
    check_clean(*fly(mission)[:2])


BASE_CONTROLLERS = sorted(p.stem for p in (config_dir() / "controllers").glob("*.toml"))


@pytest.mark.parametrize("controller", BASE_CONTROLLERS)
@pytest.mark.parametrize("vehicle", VEHICLES)
def test_every_shipped_vehicle_and_controller_flies_the_first_steps_without_a_trip(vehicle, controller):
    # paper_yaw's first 10 s: the dive to 1 m and the first fast heading step (the highest
    # heading rate of the full sweep). The tuned controllers and the whole missions: the sweep.
    check_clean(*fly("paper_yaw", vehicle=vehicle, controller=controller, duration_s=10.0)[:2])


# Trips of the full sweep that are what the vehicle or the gains really do in this simulator,
# not false alarms (measured 2026-12-16, reported on issue 9); None: any controller.
LIGHT_PITCH = "the 6-thruster BlueROV2 cannot hold pitch on fast runs: it pitches past 40 deg"
TUNED_PID_LIGHT = "tuned PID on the light BlueROV2: heave oscillation and 40 deg pitch on the dive"
KNOWN = {
    ("paper_northbound", "bluerov2", None): LIGHT_PITCH,
    ("paper_northbound", "bluerov2_ardusub", None): LIGHT_PITCH,
    ("identify", "bluerov2", None): LIGHT_PITCH,
    ("identify", "bluerov2_ardusub", None): LIGHT_PITCH,
    ("paper_northbound", "bluerov2_heavy_wu2018", "pid"): "tuned PID: pitch past 40 deg on the north run",
    ("depth_step", "bluerov2", "pid"): TUNED_PID_LIGHT,
    ("depth_step", "bluerov2_ardusub", "pid"): TUNED_PID_LIGHT,
    ("pool_box", "bluerov2", "pid"): TUNED_PID_LIGHT,
    ("pool_box", "bluerov2_ardusub", "pid"): TUNED_PID_LIGHT,
    ("paper_yaw", "bluerov2", "pid"): "tuned PID: a thruster saturated half the time",
    ("paper_yaw", "bluerov2_ardusub", "pid"): "tuned PID: a thruster saturated half the time",
    ("identify", "bluerov2_heavy", "pid"): "tuned PID: heading error swings 50 deg through identify's chirps",
}


def _label(controller: str) -> str:
    return "/".join(controller.removesuffix(".toml").split("/")[-2:]) if "/" in controller else controller


def _sweep_cases():
    for mission in MISSIONS:
        for vehicle in VEHICLES:
            for controller in CONTROLLERS:
                label = _label(controller)
                reason = KNOWN.get((mission, vehicle, label)) or KNOWN.get((mission, vehicle, None))
                marks = [pytest.mark.xfail(reason=reason, strict=False)] if reason else []
                yield pytest.param(mission, vehicle, controller, id=f"{mission}-{vehicle}-{label}", marks=marks)


@pytest.mark.sweep
@pytest.mark.parametrize(("mission", "vehicle", "controller"), list(_sweep_cases()))
def test_full_sweep_no_false_trip(mission, vehicle, controller):
    check_clean(*fly(mission, vehicle=vehicle, controller=controller)[:2])
