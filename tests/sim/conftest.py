"""Shared vehicles for the simulator tests: the shipped files, and trimmed variants."""

from __future__ import annotations

import dataclasses

import pytest

from station.config.vehicle import load_vehicle
from vehicle.params import SensorSuiteParams, VehicleParams


@pytest.fixture(scope="session")
def heavy() -> VehicleParams:
    """BlueROV2 Heavy, set B (von Benzon 2022): r_g at the origin, CB 1 cm above, ~1 N heavy."""
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.fixture(scope="session")
def wu() -> VehicleParams:
    """BlueROV2 Heavy geometry, set A (Wu 2018): CG 2 cm low, +2 N buoyant."""
    return load_vehicle("bluerov2_heavy_wu2018").to_params()


def neutral(params: VehicleParams) -> VehicleParams:
    """The same vehicle trimmed neutral (B = W), CB straight above CG, no free surface."""
    return dataclasses.replace(params, buoyancy_n=params.weight_n, hull_height_m=0.0)


def quiet(params: VehicleParams) -> VehicleParams:
    """The same vehicle with the vehicle.params default sensors (no DVL bursts or dropouts)."""
    s = SensorSuiteParams()
    dvl = dataclasses.replace(s.dvl, dropout_probability=0.0, burst_length_s=0.0)
    return dataclasses.replace(params, sensors=dataclasses.replace(s, dvl=dvl))


@pytest.fixture(scope="session")
def heavy_neutral(heavy: VehicleParams) -> VehicleParams:
    return neutral(heavy)


@pytest.fixture(scope="session")
def wu_neutral(wu: VehicleParams) -> VehicleParams:
    return neutral(wu)
