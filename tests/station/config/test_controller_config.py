"""Controller files: shipped ones load, bad ones raise ConfigError naming file and key."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from station.config.base import ConfigError
from station.config.controller import FsmcConfig, PidConfig, SmcConfig, load_controller
from station.control import make_controller
from station.control.model import NominalModel
from station.control.pid import PidController
from station.control.smc import FuzzySlidingModeController, SlidingModeController
from station.control.types import AxisReference, AxisState
from station.paths import shipped

MODEL = NominalModel(
    inertia=np.array([19.86, 20.62, 32.18, 0.592]),
    linear_damping=np.array([-13.7, 0.0, -33.0, 0.0]),
    quadratic_damping=np.array([-141.0, -217.0, -190.0, -1.5]),
)

SMC_AXIS = 'c = 0.6\neps = 0.02\nk = 0.8\nswitching = "sat"\nphi = 0.1\n'
FSMC_AXIS = 'c = 0.6\neps = 0.02\nk_min = 0.4\nk_max = 1.6\nslope_e = 0.5\nslope_de = 2.0\nphi = 0.1\n'


def write(tmp_path: Path, kind: str, axis: str, **overrides: str) -> Path:
    """A controller file with the same ``axis`` body on all four axes, ``overrides[axis]`` appended."""
    text = f'kind = "{kind}"\n'
    for name in ("surge", "sway", "heave", "yaw"):
        text += f"[{name}]\n{axis}{overrides.get(name, '')}"
    path = tmp_path / f"{kind}_test.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("name", "cls"), [("fsmc", FsmcConfig), ("smc", SmcConfig), ("pid", PidConfig)])
def test_shipped_files_load_by_name(name: str, cls: type) -> None:
    config = load_controller(name)
    assert isinstance(config, cls)
    assert config.kind == name
    # the file on disk is what was loaded
    raw = tomllib.loads(shipped("controllers", name).read_text())
    assert config.heave.model_dump(exclude_none=True) == raw["heave"]


def test_shipped_fsmc_values() -> None:
    config = load_controller("fsmc")
    assert isinstance(config, FsmcConfig)
    # the ensemble-tuned gains (docs/results.md, Tuning): a k range, integral action, sat(s/phi)
    assert 0 < config.yaw.k_min < config.yaw.k_max
    assert all(getattr(config, axis).ki and getattr(config, axis).ki > 0 for axis in ("surge", "sway", "heave", "yaw"))
    assert config.heave.switching == "sat"


def test_a_path_loads_too(tmp_path: Path) -> None:
    config = load_controller(write(tmp_path, "smc", SMC_AXIS))
    assert isinstance(config, SmcConfig) and config.surge.k == 0.8


def test_unknown_key_names_file_and_key(tmp_path: Path) -> None:
    path = write(tmp_path, "smc", SMC_AXIS, sway="kq = 3.0\n")
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    assert str(path) in str(info.value)
    assert "sway.kq" in str(info.value)
    assert "unknown key" in str(info.value)


def test_wrong_type_names_the_key(tmp_path: Path) -> None:
    path = write(tmp_path, "smc", SMC_AXIS.replace("c = 0.6", 'c = "0.6"'))
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    assert f"{path}: surge.c = '0.6'" in str(info.value)


def test_boolean_is_not_a_number(tmp_path: Path) -> None:
    path = write(tmp_path, "smc", SMC_AXIS.replace("k = 0.8", "k = true"))
    with pytest.raises(ConfigError, match="surge.k = True"):
        load_controller(path)


def test_k_min_above_k_max_names_the_key(tmp_path: Path) -> None:
    path = write(tmp_path, "fsmc", FSMC_AXIS.replace("k_min = 0.4", "k_min = 2.0"))
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    message = str(info.value)
    assert f"{path}: surge.k_max = 1.6: expected k_max >= k_min = 2.0" in message
    assert "heave.k_max" in message


def test_negative_c_names_the_key(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(write(tmp_path, "smc", SMC_AXIS).read_text().replace("[yaw]\nc = 0.6", "[yaw]\nc = -1.0"))
    with pytest.raises(ConfigError) as info:
        load_controller(path)
    assert f"{path}: yaw.c = -1.0: input should be greater than 0" in str(info.value)
    assert "surge.c" not in str(info.value)


def test_phi_is_required_and_switching_checked(tmp_path: Path) -> None:
    path = write(tmp_path, "smc", SMC_AXIS.replace("phi = 0.1\n", ""))
    with pytest.raises(ConfigError, match=r"surge.phi = <missing>: required key is missing"):
        load_controller(path)
    path = write(tmp_path, "smc", SMC_AXIS.replace('"sat"', '"bang"'))
    with pytest.raises(ConfigError, match=r"surge.switching = 'bang': input should be 'sign', 'sat' or 'tanh'"):
        load_controller(path)


def test_unknown_kind_and_missing_axis(tmp_path: Path) -> None:
    path = write(tmp_path, "lqr", SMC_AXIS)
    with pytest.raises(ConfigError, match="kind = 'lqr': expected one of 'fsmc', 'smc', 'pid'"):
        load_controller(path)
    short = tmp_path / "short.toml"
    short.write_text('kind = "pid"\n[surge]\nkp = 1.0\nki = 0.0\nkd = 1.0\nintegral_limit = 1.0\noutput_limit = 5.0\n')
    with pytest.raises(ConfigError, match="sway = <missing>: required key is missing"):
        load_controller(short)


def test_missing_file_names_it(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="does not exist"):
        load_controller(tmp_path / "nope.toml")


@pytest.mark.parametrize(
    ("name", "cls"),
    [("fsmc", FuzzySlidingModeController), ("smc", SlidingModeController), ("pid", PidController)],
)
def test_make_controller_builds_the_named_law(name: str, cls: type) -> None:
    controller = make_controller(load_controller(name), MODEL)
    assert isinstance(controller, cls)
    # 1 m too shallow: every law pushes down (positive Z), and no other axis moves
    state = AxisState(np.array([0.0, 0.0, 1.0, 0.0]), np.zeros(4))
    ref = AxisReference(np.array([0.0, 0.0, 2.0, 0.0]), np.zeros(4), np.zeros(4))
    out = controller.update(state, ref, 0.02)
    assert out.force[2] > 0.0
    assert out.force[[0, 1, 3]] == pytest.approx([0.0, 0.0, 0.0])
    controller.reset()


def test_force_limit_from_the_file_reaches_the_law() -> None:
    controller = make_controller(load_controller("smc"), MODEL)
    state = AxisState(np.array([0.0, 0.0, -100.0, 0.0]), np.zeros(4))  # 100 m too shallow
    out = controller.update(state, AxisReference(*(np.zeros(4),) * 3), 0.02)
    assert out.force[2] == pytest.approx(140.0)
