import shutil

import pytest

from station.config.base import ConfigError
from station.config.station import load_station
from station.paths import config_dir


def test_shipped_sim_station_resolves_everything():
    s = load_station("sim")
    assert s.driver_name == "sim"
    assert s.vehicle.to_params().n_thrusters == 8
    assert s.controller.kind == "fsmc"
    assert s.config.level.enabled


def test_paths_in_a_station_file_are_relative_to_it(tmp_path):
    shutil.copy(config_dir() / "can" / "rov.dbc", tmp_path / "my_vehicle.dbc")
    shutil.copy(config_dir() / "vehicles" / "bluerov2_heavy.toml", tmp_path / "boat.toml")
    station = tmp_path / "station.toml"
    station.write_text('vehicle = "boat.toml"\n[driver]\nname = "socketcan"\ninterface = "virtual"\n'
                       'channel = "x"\ndbc = "my_vehicle.dbc"\n')
    s = load_station(station)
    assert s.vehicle_path == tmp_path / "boat.toml"
    assert s.driver_settings["dbc"] == str(tmp_path / "my_vehicle.dbc")


@pytest.mark.parametrize("text,key", [
    ('rate_hz = 2000.0\n', "rate_hz"),
    ('[driver]\nname = "serial"\n', "driver.name"),
    ('[driver]\nname = "sim"\nseed = "x"\n', "driver.seed"),
    ('[driver]\nname = "sim"\nwarp = 1\n', "driver.warp"),
    ('[safety]\nfailsafe_action = "panic"\n', "safety.failsafe_action"),
    ('[driver]\nname = "sim"\n[allocation]\nweights = [1.0, 2.0]\n', "allocation.weights"),
    ('controller = "lqr"\n[driver]\nname = "sim"\n', "lqr"),
    ('', "driver"),
    ('# only a comment\n', "driver"),
])
def test_bad_station_files_name_the_key(tmp_path, text, key):
    station = tmp_path / "bad.toml"
    station.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_station(station)
    assert str(station.name) in str(err.value) and key in str(err.value)


def test_the_sensor_section_and_the_checks_declare_the_same_keys_and_defaults():
    """[safety.sensors] (validated) and SensorCheckSettings (what runs) each spell out the keys
    and defaults: a default changed in one place only would make a station without the section
    check otherwise than the estimator's own default."""
    import dataclasses

    from station.config.station import SensorChecksSection
    from station.sensor_checks import SensorCheckSettings

    assert set(SensorChecksSection.model_fields) == {f.name for f in dataclasses.fields(SensorCheckSettings)}
    assert SensorChecksSection().settings() == SensorCheckSettings()
