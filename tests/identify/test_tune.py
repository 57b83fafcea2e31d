"""The tuning ensemble around an identified file: its intervals are the spread."""

from __future__ import annotations

import numpy as np

from station.config.vehicle import load_vehicle
from station.identify.tune import EnsembleSettings, ensemble
from station.identify.vehicle_file import Change, apply, intervals, vehicle_toml


def test_identified_values_vary_within_their_interval_the_rest_widely(tmp_path):
    prior = load_vehicle("bluerov2_heavy")
    found = [
        Change("added_mass.Z_wdot", -24.0, -18.68, 0.5),
        Change("quadratic_damping.Z_ww", -115.0, -190.0, 4.0),
        Change("buoyancy_n", 133.6, 131.6, 0.03),
        Change("thrusters[0].time_constant_s", 0.15, 0.15, 0.01),
    ]
    g = apply(prior, found)
    path = tmp_path / "G.toml"
    path.write_text(vehicle_toml(g, found, ["test"], "a.mcap"))
    spread = intervals(path)
    assert spread == {"added_mass.Z_wdot": 0.5, "quadratic_damping.Z_ww": 4.0, "buoyancy_n": 0.03,
                      "thrusters[0].time_constant_s": 0.01}
    cases = ensemble(load_vehicle(path), spread, EnsembleSettings(members=40, current_m_s=0.1, seed=2))
    z_wdot = np.array([c.params.added_mass[2] for c in cases])
    z_ww = np.array([c.params.quadratic_damping[2] for c in cases])
    x_uu = np.array([c.params.quadratic_damping[0] for c in cases])
    buoyancy = np.array([c.params.buoyancy_n for c in cases])
    assert np.all(np.abs(z_wdot + 24.0) <= 0.5) and z_wdot.std() > 0.1
    assert np.all(np.abs(z_ww + 115.0) <= 4.0)
    assert np.all(np.abs(buoyancy - 133.6) <= 0.03)
    # not identified: the control issue's damping spread x0.5..1.5 around the file's value
    assert x_uu.min() < -141.0 * 1.3 and x_uu.max() > -141.0 * 0.7
    assert np.all((x_uu <= -141.0 * 0.5) & (x_uu >= -141.0 * 1.5))
    speeds = np.array([np.hypot(*c.current_ned_m_s[:2]) for c in cases])
    assert speeds.max() <= 0.1 and speeds.max() > 0.05
    assert len({c.noise_seed for c in cases}) == 40
