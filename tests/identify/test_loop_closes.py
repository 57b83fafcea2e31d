"""Done-when 3 of issue 12: identify, then tune, then fly the hidden vehicle with what came
out: depth held within 2 cm, where the shipped file without integral action is not (since
issue 11 the shipped gains carry integral action, which also holds it)."""

from __future__ import annotations

import numpy as np

from station.config.controller import controller_from_data, load_controller
from station.config.vehicle import load_vehicle
from station.identify.vehicle_file import Change, apply, vehicle_toml
from station.logging.reader import read_run
from station.review.tuning import controller_toml

from .conftest import hidden_vehicle
from .test_cli import rov

ADDED = ("X_udot", "Y_vdot", "Z_wdot", "K_pdot", "M_qdot", "N_rdot")
LINEAR = ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r")
QUADRATIC = ("X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr")


def write_hidden(path):
    """The hidden vehicle as a vehicle file, for `sim --sim-vehicle`."""
    h = hidden_vehicle()
    found = [Change(f"added_mass.{k}", v, 0.0, 0.0) for k, v in zip(ADDED, h.added_mass)]
    found += [Change(f"linear_damping.{k}", v, 0.0, 0.0) for k, v in zip(LINEAR, h.linear_damping)]
    found += [Change(f"quadratic_damping.{k}", v, 0.0, 0.0) for k, v in zip(QUADRATIC, h.quadratic_damping)]
    found.append(Change("buoyancy_n", h.buoyancy_n, 0.0, 0.0))
    cfg = apply(load_vehicle("bluerov2_heavy"), found, name="hidden")
    path.write_text(vehicle_toml(cfg, [], ["the hidden vehicle of tests/identify"], ""))
    return path


def steady_depth_error(log) -> float:
    """Mean |depth - reference| over the last 10 s of depth_step (m)."""
    run = read_run(log)
    t, depth = run.series("/vehicle/state", "depth_m")
    _, ref = run.series("/control/reference", "depth.x_d")
    last = t > t[-1] - 10.0
    return float(np.nanmean(np.abs(depth[last] - ref[last])))


def test_identify_tune_fly_holds_depth(identified, tmp_path):
    true = write_hidden(tmp_path / "true.toml")
    g, c = identified, tmp_path / "C.toml"  # identify of the still-water log (tests/identify/conftest.py)
    res = rov("tune", "--vehicle", str(g), "--out", str(c), "--axes", "heave", "--members", "3",
              "--random", "3", "--refine", "3")
    assert res.returncode == 0, res.stderr
    no_integral = tmp_path / "fsmc_no_integral.toml"
    data = load_controller("fsmc").model_dump(mode="json")
    for axis in ("surge", "sway", "heave", "yaw"):
        data[axis]["ki"] = 0.0
    no_integral.write_text(controller_toml(controller_from_data(data, "<fsmc, ki = 0>")))
    errors = {}
    runs = (
        ("shipped", "bluerov2_heavy", "fsmc"),
        ("shipped file, no integral", "bluerov2_heavy", str(no_integral)),
        ("identified", str(g), str(c)),
    )
    for name, vehicle, controller in runs:
        log = tmp_path / f"{name.replace(' ', '_').replace(',', '')}.mcap"
        res = rov("sim", "--sim-vehicle", str(true), "--vehicle", vehicle, "--controller", controller,
                  "--mission", "depth_step", "--out", str(log), "--no-progress")
        assert res.returncode == 0, res.stderr
        errors[name] = steady_depth_error(log)
    assert errors["identified"] < 0.02, errors
    assert errors["shipped file, no integral"] > 0.02, errors  # the file's trim error is real
    assert errors["shipped"] < 0.02, errors  # the shipped integral action rides it out
