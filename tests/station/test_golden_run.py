"""Behaviour pinned across speed work (issue 14): the same seeded missions produce the same
log contents, bit for bit, as they did before the hot path was rewritten.

Each case flies a seeded lockstep mission (sim driver, the shipped vehicle and controller,
full logging) and hashes every topic's messages, times made relative to the run's first
message and the tick's compute time taken from a counter (so /loop is reproducible). The
digests below were recorded on main before the plain-float tick, the precomputed plant
right-hand side and the fused batch kernel (commit e37434e); a change to any logged float,
down to its last bit, changes the digest of its topic. The batch case hashes the float64
plant state and the recorded arrays of a small Monte Carlo.

Bit-identical, not a tolerance: the rewritten paths do the same IEEE operations in the same
order as the numpy ones they replaced (elementwise arithmetic, no reassociation; matrix
products stay numpy calls). If a deliberate change of behaviour moves a digest, re-record
with ``python tests/station/test_golden_run.py`` and say why in the commit.

The digests hold on the platform they were checked on (numpy 2.4, x86-64 without AVX-512,
OpenBLAS). On an AVX-512 CPU numpy's sin/cos are not libm's (tests/platform_bits.py) and every
digest would move, so the test skips there; another numpy or BLAS may move them too (re-record
there, and say so).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from station.config.station import load_station
from station.logging.reader import read_run
from station.runtime import build_station
from tests.platform_bits import REASON, numpy_trig_is_libm

pytestmark = pytest.mark.skipif(not numpy_trig_is_libm(), reason=REASON)

# The controller files as shipped at e37434e, where the digests were recorded: the speed work
# must keep these bit for bit, while the shipped gains may be re-tuned (issue 11).
GAINS = Path(__file__).resolve().parents[1] / "data" / "golden"

FAULTS: dict[str, Any] = {
    "seed": 3,
    "fault": [
        {"kind": "stale", "signal": "depth", "start_s": 15.5, "duration_s": 1.0},
        {"kind": "write_error", "start_s": 9.0, "duration_s": 0.3, "probability": 1.0},
        {"kind": "read_error", "start_s": 11.0, "duration_s": 0.1, "probability": 1.0},
        {"kind": "nan", "signal": "heading", "start_s": 13.0, "duration_s": 0.5},
    ],
}
SCRIPT = {100: "estop", 115: "reset_estop", 120: "arm", 230: "clear_failsafe", 240: "arm",
          620: "clear_failsafe", 630: "arm", 760: "clear_failsafe", 770: "arm", 850: "disarm", 860: "arm"}
CASES: dict[str, dict[str, Any]] = {
    "fsmc_yaw_faults": {"controller": "fsmc", "mission": "paper_yaw", "faults": FAULTS, "ticks": 900, "script": SCRIPT},
    "fsmc_northbound": {"controller": "fsmc", "mission": "paper_northbound", "ticks": 1000},
    "smc_pool_box": {"controller": "smc", "mission": "pool_box", "ticks": 600},
    "pid_depth_step": {"controller": "pid", "mission": "depth_step", "ticks": 600},
}


def _relative(node: Any, t0: int) -> Any:
    if isinstance(node, dict):
        return {k: (v["sec"] * 1_000_000_000 + v["nsec"] - t0
                    if k == "timestamp" and isinstance(v, dict) and set(v) == {"sec", "nsec"} else _relative(v, t0))
                for k, v in node.items()}
    if isinstance(node, list):
        return [_relative(v, t0) for v in node]
    return node


def fly(tmp: Path, name: str, case: dict[str, Any], monkeypatch: Any) -> dict[str, str]:
    """The seeded run of ``case``; sha256 of each topic's messages (relative times)."""
    calls = itertools.count()
    clock = [0.0]

    def perf_counter() -> float:
        clock[0] += 0.05 if 300 <= next(calls) < 380 else 1e-4  # ticks 150-190 overrun
        return clock[0]

    monkeypatch.setattr("station.loop.time.perf_counter", perf_counter)
    resolved = load_station("sim", mission=case["mission"], vehicle="bluerov2_heavy",
                            controller=str(GAINS / f"{case['controller']}.toml"), faults=case.get("faults"))
    assert resolved.mission is not None
    start = resolved.mission.start
    station = build_station(resolved, lockstep=True, log_path=tmp / f"{name}.mcap",
                            driver_overrides={"start_depth_m": start.depth_m, "start_heading_deg": start.heading_deg})
    loop = station.loop
    loop.arm()
    loop.start_mission(resolved.mission)
    from station.loop import Request

    script = case.get("script", {})
    for k in range(case["ticks"]):
        if k in script:
            loop.request(Request(script[k]))
        loop.tick()
    station.close()
    run = read_run(tmp / f"{name}.mcap")
    t0 = min(rows[0][0] for rows in run.messages.values() if rows)
    return {topic: hashlib.sha256(json.dumps([(t - t0, _relative(m, t0)) for t, m in rows], sort_keys=True)
                                  .encode()).hexdigest()[:16]
            for topic, rows in sorted(run.messages.items())}


def fly_batch() -> dict[str, str]:
    """A 6-vehicle Monte Carlo (perturbed plants, currents, sensor noise) of 8 s: digests of
    the recorded arrays and of the float64 plant state at the end."""
    from station.config.controller import load_controller
    from station.config.mission import load_mission
    from station.config.vehicle import load_vehicle
    from station.review.batch import BatchSettings, monte_carlo_cases, run_batch

    vehicle = load_vehicle("bluerov2_heavy").to_params()
    cases = monte_carlo_cases(vehicle, 6, perturb=0.3, current_m_s=0.2, seed=5)
    out = {}
    for name in ("fsmc", "pid"):
        result = run_batch(load_mission("paper_northbound"), load_controller(GAINS / f"{name}.toml"), cases,
                           BatchSettings.from_station(), nominal=vehicle, duration_s=8.0)
        for field in ("position", "estimate", "s", "k", "force", "commands", "saturated", "attitude"):
            out[f"{name}.{field}"] = hashlib.sha256(np.ascontiguousarray(getattr(result, field)).tobytes()).hexdigest()[:16]
    return out


def fly_plant() -> dict[str, str]:
    """The batch plant and the single-vehicle plant alone, float64 state after 4 s of
    varying commands (6-DOF and 4-DOF)."""
    from sim.batch import BatchPlant, perturbed
    from sim.vehicle import SimVehicle
    from station.config.vehicle import load_vehicle
    from vehicle.params import CurrentParams

    vehicle = load_vehicle("bluerov2_heavy").to_params()
    rng = np.random.default_rng(11)
    plist = [vehicle] + [perturbed(vehicle, rng, 0.3) for _ in range(4)]
    commands = np.random.default_rng(12).uniform(-0.6, 0.6, (200, len(plist), vehicle.n_thrusters))
    out = {}
    for model in ("6dof", "4dof"):
        eta0 = (1.0, 2.0, 3.0, 0.05, -0.05, 3.0) if model == "6dof" else (1.0, 2.0, 3.0, 0.0, 0.0, 3.0)
        plant = BatchPlant(plist, currents_ned_m_s=[[0.1, -0.2, 0.0]] * len(plist), physics_dt_s=0.01, model=model,
                           initial_eta=eta0)
        single = SimVehicle(vehicle, seed=4, current=CurrentParams(velocity_ned_m_s=(0.1, -0.2, 0.0), random_sd_m_s=0.05),
                            physics_dt_s=0.01, model=model, initial_eta=eta0)
        for k in range(200):
            plant.set_commands(commands[k])
            plant.step(0.02)
            single.set_commands(commands[k, 0].tolist())
            single.step(0.02)
        out[f"batch.{model}"] = hashlib.sha256(np.concatenate((plant.eta, plant.nu)).tobytes()).hexdigest()[:16]
        state = np.array(list(single.eta) + list(single.nu), dtype=float)
        out[f"single.{model}"] = hashlib.sha256(state.tobytes()).hexdigest()[:16]
    return out


# recorded on e37434e (before the speed work) with ``python tests/station/test_golden_run.py``;
# fsmc_yaw_faults' /events re-recorded at 03e692a (a write error failing 15 ticks is one event
# and a recovery since station/repeated.py); every topic fed by the estimator's north/east
# (the four seeded runs' axes, wrench, tf, thrusters, measurement, state, reference of
# fsmc_yaw_faults, and the batch's fsmc/pid arrays) re-recorded on branch control, 2026-12-22,
# when dead reckoning rotated the DVL's (u, v, w) by roll and pitch as well as the heading
# (station/estimator.py, station/review/sensing.py), with every /vehicle/measurement also
# carrying each signal's sample time (*_sample_s, null from the sim drivers); the plant digests did not move.
# The four /vehicle/measurement digests re-recorded on branch review, 2026-12-22, when the topic
# gained heading_age_s (the heading's own arrival, Measurement.heading_time_s): without that field
# the contents hash to the digests before, and in these sim runs it equals attitude_age_s on every tick
# Re-recorded on branch control, 2026-12-22, when the allocator's products (station/allocation.py)
# and the batch plant's thrust-to-wrench product (sim/thrusters.py) became row-wise einsums, so a
# vehicle's bits no longer depend on the batch size (a BLAS matmul's last bit does): the four
# seeded runs' estimator- and thrust-fed topics and batch.6dof/4dof moved; the single plants did not
GOLDEN: dict[str, dict[str, str]] = {
    "fsmc_northbound": {
        "/control/axes": "2c15a479cc8bcff7",
        "/control/reference": "a05a1189d047cd2a",
        "/control/wrench": "2e92a1bea93d1817",
        "/events": "316acf449083baa8",
        "/loop": "95a1ae4191a2ff89",
        "/safety": "4a706cba746f19d4",
        "/tf": "15dd66cd5375996a",
        "/thrusters": "5eb018ea4884371e",
        "/vehicle/health": "6c8f8c202faed667",
        "/vehicle/measurement": "9bd7b323e23a0c38",
        "/vehicle/model": "b8f19f4e240d447e",
        "/vehicle/state": "4e11372b7cad934b"
    },
    "fsmc_yaw_faults": {
        "/control/axes": "4b862ba7498d092f",
        "/control/reference": "424f516e61c260a1",
        "/control/wrench": "5d910b37c513284a",
        "/events": "408342ed9973cc47",
        "/loop": "8251443838429343",
        "/safety": "5ddc757f2857f403",
        "/tf": "1a67d8729cbfcff8",
        "/thrusters": "6eca7e48874a077f",
        "/vehicle/health": "6ec44b10ee2e5473",
        "/vehicle/measurement": "09c2b6b41b7d0a70",
        "/vehicle/model": "5f34d19d6ac44de4",
        "/vehicle/state": "9df4d757a817e78d"
    },
    "pid_depth_step": {
        "/control/axes": "f4295f924ebe8032",
        "/control/reference": "98712ad319d82b70",
        "/control/wrench": "908ec5e8f6dccf29",
        "/events": "df726960fc0b0f8a",
        "/loop": "af2d63c8a409b062",
        "/safety": "88325f8d6a94ef81",
        "/tf": "175cf9dc88f5350a",
        "/thrusters": "8e9600373581159a",
        "/vehicle/health": "9af7a68172ee56ae",
        "/vehicle/measurement": "7b16e99f4f414633",
        "/vehicle/model": "16db8c11994e0e89",
        "/vehicle/state": "9d0ddba95ca58f1d"
    },
    "smc_pool_box": {
        "/control/axes": "3dd6dbb4a384114e",
        "/control/reference": "98712ad319d82b70",
        "/control/wrench": "d8e7ebda7922999b",
        "/events": "1dc14ad444cf7bcc",
        "/loop": "af2d63c8a409b062",
        "/safety": "88325f8d6a94ef81",
        "/tf": "9acba2438d425b9b",
        "/thrusters": "570db6544936c9db",
        "/vehicle/health": "9af7a68172ee56ae",
        "/vehicle/measurement": "9af4e2b5af71e8db",
        "/vehicle/model": "16db8c11994e0e89",
        "/vehicle/state": "a41592a24632608f"
    },
    "batch": {
        "fsmc.position": "87274a3037e924dd",
        "fsmc.estimate": "822fe1ea8ea77fa8",
        "fsmc.s": "e784e6b878827685",
        "fsmc.k": "c560b7f7d9c7d1bf",
        "fsmc.force": "a11f2e8b6c44d0ae",
        "fsmc.commands": "859785479d95571a",
        "fsmc.saturated": "17744bb6a4ed1d9d",
        "fsmc.attitude": "b2bc250579b4085d",
        "pid.position": "96c1a3ae09f6333c",
        "pid.estimate": "e03e8f9c08014a21",
        "pid.s": "5c9b37300155c1f3",
        "pid.k": "5c9b37300155c1f3",
        "pid.force": "9342791b4361bf78",
        "pid.commands": "ab936e5e8c0af688",
        "pid.saturated": "17744bb6a4ed1d9d",
        "pid.attitude": "3fafbaa1d0e814ce"
    },
    "plant": {
        "batch.6dof": "e3ac7e25ab399bed",
        "single.6dof": "8e50821b2056cd32",
        "batch.4dof": "bad33e02af98961b",
        "single.4dof": "cbfdf2e8b32007fa"
    }
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_seeded_run_logs_what_it_logged_before(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    got = fly(tmp_path, name, CASES[name], monkeypatch)
    want = GOLDEN[name]
    assert set(got) == set(want)
    changed = [topic for topic in want if got[topic] != want[topic]]
    assert not changed, f"{name}: these topics' contents changed: {changed}"


def test_the_batch_monte_carlo_is_what_it_was() -> None:
    got = fly_batch()
    changed = [k for k, v in GOLDEN["batch"].items() if got[k] != v]
    assert not changed, f"changed: {changed}"


def test_the_plants_step_where_they_stepped() -> None:
    got = fly_plant()
    changed = [k for k, v in GOLDEN["plant"].items() if got[k] != v]
    assert not changed, f"changed: {changed}"


if __name__ == "__main__":  # re-record: prints the GOLDEN table
    import tempfile

    class _Patch:
        def setattr(self, target: str, value: Any) -> None:
            module, attr = target.rsplit(".", 1)
            obj: Any = __import__(module.split(".")[0])
            for part in module.split(".")[1:]:
                obj = getattr(obj, part)
            setattr(obj, attr, value)

    table: dict[str, dict[str, str]] = {}
    with tempfile.TemporaryDirectory() as d:
        for name in sorted(CASES):
            table[name] = fly(Path(d), name, CASES[name], _Patch())
    table["batch"] = fly_batch()
    table["plant"] = fly_plant()
    json.dump(table, sys.stdout, indent=4)
    print()
