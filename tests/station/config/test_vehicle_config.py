"""Vehicle files: the shipped ones load and agree with the published data; every kind of bad
input raises ConfigError naming the file and the key."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from station.config.base import ConfigError, validate_data
from station.config.vehicle import VehicleConfig, load_vehicle, thruster_matrix, vehicle_path
from vehicle.params import VehicleParams

# Wu 2018 allocation matrix (vehicle-data.md section 2, OsloMet-OceanLab/BlueROV2)
WU_MATRIX = np.array(
    [
        [0.707, 0.707, -0.707, -0.707, 0, 0, 0, 0],
        [-0.707, 0.707, -0.707, 0.707, 0, 0, 0, 0],
        [0, 0, 0, 0, -1, 1, 1, -1],
        [0.06, -0.06, 0.06, -0.06, -0.218, -0.218, 0.218, 0.218],
        [0.06, 0.06, -0.06, -0.06, 0.120, -0.120, 0.120, -0.120],
        [-0.1888, 0.1888, 0.1888, -0.1888, 0, 0, 0, 0],
    ]
)
SHIPPED = ("bluerov2_heavy", "bluerov2_heavy_wu2018", "bluerov2")


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_files_load(name: str) -> None:
    config = load_vehicle(name)
    params = config.to_params()
    assert isinstance(params, VehicleParams)
    assert params.name == name
    assert params.n_thrusters == (6 if name == "bluerov2" else 8)
    b = params.allocation_array()
    assert b.shape == (6, params.n_thrusters)
    assert np.linalg.matrix_rank(b[[0, 1, 2, 5]]) == 4
    assert all(c <= 0 for c in params.added_mass + params.linear_damping + params.quadratic_damping)
    assert all(t.time_constant_s == 0.15 for t in params.thrusters)


@pytest.mark.parametrize("name", ["bluerov2_heavy", "bluerov2_heavy_wu2018"])
def test_heavy_matrix_equals_wus_matrix(name: str) -> None:
    np.testing.assert_array_almost_equal(
        load_vehicle(name).to_params().allocation_array(), WU_MATRIX, decimal=3
    )


def test_parameter_sets_are_the_published_ones() -> None:
    b = load_vehicle("bluerov2_heavy").to_params()
    assert (b.mass_kg, b.inertia_kg_m2, b.r_b_m) == (13.5, (0.26, 0.23, 0.37), (0.0, 0.0, -0.01))
    assert b.quadratic_damping == (-141.0, -217.0, -190.0, -1.19, -0.47, -1.5)
    a = load_vehicle("bluerov2_heavy_wu2018").to_params()
    assert (a.mass_kg, a.weight_n, a.buoyancy_n, a.r_g_m) == (11.5, 112.8, 114.8, (0.0, 0.0, 0.02))
    assert a.added_mass == (-5.5, -12.7, -14.57, -0.12, -0.12, -0.12)
    assert a.hull_height_m == b.hull_height_m == 0.254


def test_thrust_curve_is_normalised_with_its_deadband() -> None:
    curve = load_vehicle("bluerov2_heavy").to_params().thrust_curve
    assert curve.command[0] == -1.0 and curve.command[-1] == 1.0
    assert np.interp([-0.07, 0.0, 0.07], curve.command, curve.thrust_n).tolist() == [
        0.0,
        0.0,
        0.0,
    ]  # 1472..1528 us
    assert curve.max_forward_n == pytest.approx(5.25 * 9.80665, abs=1e-3)
    assert curve.max_reverse_n == pytest.approx(4.07 * 9.80665, abs=1e-3)


def test_thruster_matrix_columns_are_e_and_r_cross_e() -> None:
    b = thruster_matrix([[0.1, 0.2, 0.3], [0.0, -0.5, 0.0]], [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(b[:, 0], [1, 0, 0, 0.0, 0.3, -0.2])
    np.testing.assert_allclose(b[:, 1], [0, 0, 1, -0.5, 0.0, 0.0])
    with pytest.raises(ValueError, match="positions"):
        thruster_matrix([[0.0, 0.0]], [[1.0, 0.0]])


def test_direction_is_normalised_and_explicit_matrix_is_used(tmp_path: Path) -> None:
    text = heavy_text().replace(
        "direction = [0.70710678, -0.70710678, 0.0]", "direction = [2.0, -2.0, 0.0]", 1
    )
    params = load_vehicle(write(tmp_path, text)).to_params()
    np.testing.assert_allclose(params.thrusters[0].direction, [2**-0.5, -(2**-0.5), 0.0])
    matrix = np.array(WU_MATRIX) * 1.0
    params = load_vehicle(write(tmp_path, with_matrix(matrix.tolist()))).to_params()
    np.testing.assert_array_equal(params.allocation_array(), WU_MATRIX)


def test_load_by_name_and_by_path() -> None:
    path = vehicle_path("bluerov2")
    assert path.name == "bluerov2.toml" and path.exists()
    assert load_vehicle(path) == load_vehicle("bluerov2")


def heavy_text() -> str:
    return vehicle_path("bluerov2_heavy").read_text()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "vehicle.toml"
    path.write_text(text)
    return path


def with_matrix(rows: list[list[float]]) -> str:
    """The Heavy file with a top-level allocation_matrix (before the first table)."""
    line = "allocation_matrix = [" + ", ".join("[" + ", ".join(map(str, r)) + "]" for r in rows) + "]\n"
    return heavy_text().replace("buoyancy_n = 131.6", "buoyancy_n = 131.6\n" + line, 1)


def replaced(old: str, new: str) -> str:
    text = heavy_text()
    assert old in text
    return text.replace(old, new, 1)


RANK_DEFICIENT = WU_MATRIX.copy()
RANK_DEFICIENT[5] = RANK_DEFICIENT[0]  # N row equal to the X row: no independent yaw

BAD_FILES = {
    "unknown key": (replaced("mass_kg = 13.5", "mass_kg = 13.5\nmass_lb = 29.8"), "mass_lb", "unknown key"),
    "wrong type": (replaced("mass_kg = 13.5", 'mass_kg = "13.5"'), "mass_kg", "valid number"),
    "negative mass": (replaced("mass_kg = 13.5", "mass_kg = -13.5"), "mass_kg", "greater than 0"),
    "nan": (replaced("mass_kg = 13.5", "mass_kg = nan"), "mass_kg", "finite"),
    "bool as float": (replaced("weight_n = 132.6", "weight_n = true"), "weight_n", "valid number"),
    "5x8 matrix": (with_matrix(WU_MATRIX[:5].tolist()), "allocation_matrix", "6 rows"),
    "ragged matrix": (with_matrix([r[:7] for r in WU_MATRIX.tolist()]), "allocation_matrix", "8 columns"),
    "rank-deficient matrix": (with_matrix(RANK_DEFICIENT.tolist()), "allocation_matrix", "singular"),
    "positive damping": (replaced("X_u = -13.7", "X_u = 13.7"), "linear_damping.X_u", "Fossen"),
    "positive added mass": (replaced("Z_wdot = -18.68", "Z_wdot = 18.68"), "added_mass.Z_wdot", "Fossen"),
    "positive quadratic": (replaced("N_rr = -1.5", "N_rr = 1.5"), "quadratic_damping.N_rr", "Fossen"),
    "non-monotone curve": (
        replaced("-14.1216, -10.0028", "-10.0028, -14.1216"),
        "thrust_curve.thrust_n",
        "non-decreasing",
    ),
    "curve length": (
        replaced("-0.3923, 0.0, 0.0, 0.0, 0.3923,", "-0.3923, 0.0, 0.0, 0.3923,"),
        "thrust_curve.thrust_n",
        "one thrust per",
    ),
    "pwm order": (
        replaced("1468, 1472, 1500", "1472, 1468, 1500"),
        "thrust_curve.pwm_us",
        "strictly increasing",
    ),
    "pwm range": (replaced("1100, 1140", "1000, 1140"), "thrust_curve.pwm_us[0]", "1100"),
    "thrust at neutral": (
        replaced("-0.3923, 0.0, 0.0, 0.0, 0.3923,", "-0.3923, 0.0, 0.1, 0.2, 0.3923,"),
        "thrust_curve.thrust_n",
        "zero thrust at 1500",
    ),
    "zero direction": (
        replaced("direction = [0.0, 0.0, -1.0]", "direction = [0.0, 0.0, 0.0]"),
        "thrusters[4].direction",
        "non-zero",
    ),
    "short position": (
        replaced("position_m = [0.156, 0.111, 0.085]", "position_m = [0.156, 0.111]"),
        "thrusters[0].position_m[2]",
        "missing",
    ),
    "duplicate names": (replaced('name = "T2"', 'name = "T1"'), "thrusters", "unique"),
    "weight": (replaced("weight_n = 132.6", "weight_n = 100.0"), "weight_n", "mass_kg * g"),
    "time constant": (
        replaced("reversed = false\ntime_constant_s = 0.15", "reversed = false\ntime_constant_s = 0.0"),
        "thrusters[0].time_constant_s",
        "greater than 0",
    ),
    "sensor range": (
        replaced("rate_hz = 20.0", "rate_hz = -20.0"),
        "sensors.depth.rate_hz",
        "greater than 0",
    ),
    "sensor cross-check": (
        replaced("max_altitude_m = 50.0", "max_altitude_m = 0.01"),
        "sensors.dvl.max_altitude_m",
        "more than min_altitude_m",
    ),
    "probability": (
        replaced("dropout_probability = 0.01", "dropout_probability = 1.5"),
        "sensors.dvl.dropout_probability",
        "less than or equal to 1",
    ),
    "unknown sensor key": (
        replaced("[sensors.ahrs]", "[sensors.ahrs]\nmagnetometer = true"),
        "sensors.ahrs.magnetometer",
        "unknown key",
    ),
    "negative hull height": (
        replaced("hull_height_m = 0.254", "hull_height_m = -0.1"),
        "hull_height_m",
        "greater than or equal to 0",
    ),
    "missing table": (replaced("[added_mass]", "[added_mass_typo]"), "added_mass", "missing"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_input_names_file_and_key(tmp_path: Path, case: str) -> None:
    text, key, expected = BAD_FILES[case]
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        load_vehicle(path)
    message = str(info.value)
    assert str(path) in message
    line = next((ln for ln in message.splitlines() if re.search(rf": {re.escape(key)} = ", ln)), None)
    assert line is not None, f"no line names {key!r}:\n{message}"
    assert expected in line, f"{expected!r} not in {line!r}"


def test_singular_geometry_is_refused(tmp_path: Path) -> None:
    """All verticals at the same point and direction, horizontals all parallel: no sway."""
    text = heavy_text()
    for old in (
        "[0.70710678, 0.70710678, 0.0]",
        "[-0.70710678, 0.70710678, 0.0]",
        "[-0.70710678, -0.70710678, 0.0]",
    ):
        text = text.replace(f"direction = {old}", "direction = [1.0, 0.0, 0.0]")
    text = text.replace("direction = [0.70710678, -0.70710678, 0.0]", "direction = [1.0, 0.0, 0.0]")
    with pytest.raises(ConfigError, match=r"thrusters = .*singular"):
        load_vehicle(write(tmp_path, text))


def test_missing_file_names_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_vehicle(tmp_path / "nope.toml")


def test_config_model_is_frozen() -> None:
    config = load_vehicle("bluerov2")
    with pytest.raises(ValidationError):
        config.mass_kg = 1.0  # type: ignore[misc]
    assert isinstance(config, VehicleConfig)


JUNK = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.integers(-(10**6), 10**6),
    st.booleans(),
    st.text(max_size=4),
    st.lists(st.floats(-2000, 2000), max_size=4),
)
MUTABLE_KEYS = (
    "mass_kg",
    "weight_n",
    "inertia_kg_m2",
    "r_b_m",
    "hull_height_m",
    "added_mass.X_udot",
    "linear_damping.Z_w",
    "quadratic_damping.N_rr",
    "thrust_curve.pwm_us",
    "thrust_curve.thrust_n",
    "sensors.dvl.rate_hz",
    "sensors.depth.noise_sd_m",
    "allocation_matrix",
)


@settings(max_examples=60, deadline=None)
@given(key=st.sampled_from(MUTABLE_KEYS), value=JUNK)
def test_any_value_anywhere_loads_or_names_the_key(key: str, value: object) -> None:
    """Whatever a file holds at a key, loading gives a config or a ConfigError naming that
    key (or a key it is checked against), never another exception."""
    data = tomllib.loads(heavy_text())
    *parents, leaf = key.split(".")
    node = data
    for part in parents:
        node = node[part]
    node[leaf] = value
    try:
        config = validate_data(VehicleConfig, data, "fuzzed.toml")
    except ConfigError as exc:
        text = str(exc)
        assert text.startswith("fuzzed.toml: ")
        assert leaf in text or "weight_n" in text or "thrusters" in text, text
    else:
        assert isinstance(config.to_params(), VehicleParams)
