"""ArduSub's frame tables, the shipped vehicle files' passthrough flags, and the comparison of a
vehicle file with the vehicle's parameters. The truth is the table copied from ArduPilot's
source into tests/data/ardusub (see its README), not vehicle/ardusub_frames.py."""

from __future__ import annotations

import csv
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from drivers.mavlink.vehicle_check import PARAM_NAMES, check_manual_control, check_passthrough
from station.config.vehicle import load_vehicle
from station.paths import shipped
from vehicle import ardusub_frames as frames
from vehicle.params import VehicleParams

DATA = Path(__file__).resolve().parents[2] / "data" / "ardusub"
TABLES = {2: "vectored_6dof.csv", 1: "vectored.csv"}
ARDUSUB_FILES = {"bluerov2_heavy_ardusub": (2, "bluerov2_heavy"), "bluerov2_ardusub": (1, "bluerov2")}


def table(frame_config: int) -> list[dict[str, float]]:
    with (DATA / TABLES[frame_config]).open() as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def vehicle(name: str) -> VehicleParams:
    return load_vehicle(shipped("vehicles", name)).to_params()


def stock_params(n: int, frame_config: int, directions: tuple[int, ...] | None = None) -> dict[str, float]:
    """A vehicle as ArduSub ships, servos set to RCIN passthrough: FRAME_CONFIG, MOT_n_DIRECTION
    (+1 unless given), SERVOn_FUNCTION = RCINn for the frame's motors (Disabled beyond)."""
    d = directions or (1,) * 8
    params = {"FRAME_CONFIG": float(frame_config)}
    for k in range(1, 9):
        params[f"MOT_{k}_DIRECTION"] = float(d[k - 1]) if k <= len(d) else 1.0
        params[f"SERVO{k}_FUNCTION"] = float(50 + k) if k <= n else 0.0
    return params


def pushes_as_table(params: VehicleParams, frame_config: int) -> list[bool | None]:
    """Per thruster n, from the copied table with MOT_n_DIRECTION = +1: True when a pulse above
    1500 us pushes the way the file says (force along one line and every named moment with it),
    False when exactly the other way round, None when neither."""
    out: list[bool | None] = []
    for row, t in zip(table(frame_config), params.thrusters, strict=True):
        e = np.asarray(t.direction) * (-1.0 if t.reversed else 1.0)
        linear = np.array([row["forward"], row["lateral"], -row["throttle"]])
        moment = np.cross(np.asarray(t.position_m), e)
        rot = np.array([row["roll"], row["pitch"], row["yaw"]])
        named = rot != 0
        cos = float(e @ linear) / float(np.linalg.norm(linear))
        if cos > 0.5 and np.all(np.sign(moment[named]) == rot[named]):
            out.append(True)
        elif cos < -0.5 and np.all(np.sign(moment[named]) == -rot[named]):
            out.append(False)
        else:
            out.append(None)
    return out


@pytest.mark.parametrize("frame_config", [1, 2])
def test_frames_module_holds_the_ardupilot_table(frame_config: int) -> None:
    rows = table(frame_config)
    assert [tuple(r[c] for c in frames.FACTOR_COLUMNS) for r in rows] == list(frames.factor_rows(frame_config))
    assert [int(r["motor"]) for r in rows] == list(range(1, len(rows) + 1))
    with pytest.raises(ValueError, match="FRAME_CONFIG = 3 .*VECTORED_6DOF_90DEG.*expected 1"):
        frames.factor_rows(3)


def test_push_and_functions() -> None:
    m1 = frames.VECTORED_6DOF[0]
    assert frames.push(m1) == pytest.approx((-0.70710678, 0.70710678, 0.0))
    assert frames.push_words(frames.push(m1)) == "aft and to starboard"
    assert frames.pulse_push(frames.VECTORED_6DOF[4], -1) == (0.0, 0.0, -1.0)  # a vertical, reversed: up
    assert frames.function_name(33) == "Motor1" and frames.function_name(58) == "RCIN8"
    assert frames.rcin_function(51) == 1 and frames.rcin_function(33) is None and frames.motor_function(40) == 8
    assert frames.function_name(0) == "Disabled"


@pytest.mark.parametrize("name", sorted(ARDUSUB_FILES))
def test_shipped_ardusub_files_push_as_the_table_says(name: str) -> None:
    frame_config, source = ARDUSUB_FILES[name]
    params = vehicle(name)
    assert pushes_as_table(params, frame_config) == [True] * params.n_thrusters
    # the same vehicle as its source file but for the reversed flags
    original = vehicle(source)

    def physics(p: VehicleParams) -> VehicleParams:
        return dataclasses.replace(
            p, name="", thrusters=tuple(dataclasses.replace(t, reversed=False) for t in p.thrusters),
            allocation_matrix=(),
        )

    assert physics(params) == physics(original)
    text = shipped("vehicles", name).read_text()
    assert "MOT_1..8_DIRECTION = +1" in text or "MOT_1..6_DIRECTION = +1" in text  # the assumption, stated


def test_the_published_heavy_geometry_is_wrong_for_stock_passthrough_on_six_thrusters() -> None:
    # reference: thrusters 1, 2, 3, 4, 5 and 8 pushed the wrong way, 6 and 7 right (ArduSub 4.8 SITL)
    assert pushes_as_table(vehicle("bluerov2_heavy"), 2) == [False, False, False, False, False, True, True, False]
    assert pushes_as_table(vehicle("bluerov2"), 1) == [False, False, False, False, False, True]


def test_check_names_each_wrong_thruster_and_the_corrected_line() -> None:
    heavy = vehicle("bluerov2_heavy")
    check = check_passthrough(heavy, range(1, 9), stock_params(8, 2))
    assert not check.consistent
    assert [t.verdict for t in check.thrusters] == ["opposite"] * 5 + ["ok", "ok", "opposite"]
    blockers = check.blockers()
    assert len(blockers) == 6
    t1 = blockers[0]
    assert t1.startswith("T1 on RC1 -> SERVO1: the file says a pulse above 1500 us pushes it forward and to port")
    assert "the vehicle says aft and to starboard" in t1 and "MOT_1_DIRECTION = +1" in t1
    assert t1.endswith("correct the file's [[thrusters]] T1: reversed = true")
    assert check.corrected_lines() == [f"T{n}: reversed = true" for n in (1, 2, 3, 4, 5, 8)]
    # the flipped file agrees; so does the published one on a vehicle whose directions say so
    assert check_passthrough(vehicle("bluerov2_heavy_ardusub"), range(1, 9), stock_params(8, 2)).consistent
    turned = stock_params(8, 2, (-1, -1, -1, -1, -1, 1, 1, -1))
    assert check_passthrough(heavy, range(1, 9), turned).consistent
    standard = check_passthrough(vehicle("bluerov2"), range(1, 7), stock_params(6, 1))
    assert standard.corrected_lines() == [f"T{n}: reversed = true" for n in range(1, 6)]
    assert check_passthrough(vehicle("bluerov2_ardusub"), range(1, 7), stock_params(6, 1)).consistent


def test_check_sees_swapped_channels_that_no_flag_fixes() -> None:
    fixed = vehicle("bluerov2_heavy_ardusub")
    # T1 on RC4 and T4 on RC1: both push along the same line but yaw the other way
    check = check_passthrough(fixed, (4, 2, 3, 1, 5, 6, 7, 8), stock_params(8, 2))
    verdicts = [t.verdict for t in check.thrusters]
    assert verdicts == ["geometry", "ok", "ok", "geometry", "ok", "ok", "ok", "ok"]
    assert "check thruster_channels" in check.blockers()[0] and "reversed = " not in check.blockers()[0].split(": ", 1)[1][-30:]
    # a vertical on a horizontal's channel: not even along one line
    cross = check_passthrough(fixed, (5, 2, 3, 4, 1, 6, 7, 8), stock_params(8, 2))
    assert cross.thrusters[0].verdict == "geometry" and "not along one line" in cross.blockers()[0]


def test_check_reports_missing_and_unusable_parameters() -> None:
    fixed = vehicle("bluerov2_heavy_ardusub")
    assert check_passthrough(fixed, range(1, 9), {}).blockers()[0] == (
        "vehicle parameters not read: " + ", ".join(PARAM_NAMES)
    )
    stock_motors = stock_params(8, 2) | {"SERVO3_FUNCTION": 35.0}  # servo 3 back on Motor3
    check = check_passthrough(fixed, range(1, 9), stock_motors)
    (t3,) = [t for t in check.thrusters if t.verdict != "ok"]
    assert t3.name == "T3" and t3.verdict == "unmapped"
    assert "RC3 reaches no motor servos" in check.blockers()[0] and "SERVO3_FUNCTION = 35 (Motor3)" in check.blockers()[0]
    assert "expected exactly one SERVOn_FUNCTION = RCIN3 (53)" in check.blockers()[0]
    odd = stock_params(8, 2) | {"MOT_2_DIRECTION": 0.0, "FRAME_CONFIG": 3.0}
    problems = check_passthrough(fixed, range(1, 9), odd).blockers()
    assert any(p.startswith("FRAME_CONFIG = 3 (VECTORED_6DOF_90DEG): the station knows") for p in problems)
    wrong_frame = check_passthrough(fixed, range(1, 9), stock_params(8, 1)).blockers()
    assert any("FRAME_CONFIG = 1 (VECTORED) has 6 motors, vehicle file 'bluerov2_heavy_ardusub' 8" in p for p in wrong_frame)
    bad_direction = check_passthrough(fixed, range(1, 9), stock_params(8, 2) | {"MOT_2_DIRECTION": float("nan")})
    assert "MOT_2_DIRECTION = nan: expected -1 or 1" in bad_direction.blockers()


def test_manual_control_needs_the_mixer_on_every_motor_servo() -> None:
    stock = {"FRAME_CONFIG": 2.0} | {f"SERVO{k}_FUNCTION": float(32 + k) for k in range(1, 9)}
    assert check_manual_control(stock).consistent
    assert check_manual_control({}).consistent  # nothing read: nothing known to be wrong
    passthrough = check_manual_control(stock | {"SERVO4_FUNCTION": 54.0})
    assert passthrough.blockers() == (
        "SERVO4_FUNCTION = 54 (RCIN4): with output = manual_control ArduSub's mixer must drive the ESCs "
        "(Motor4 = 36); for RCIN passthrough set output = passthrough",
    )
