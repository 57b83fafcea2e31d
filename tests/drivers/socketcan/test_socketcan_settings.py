"""Driver settings: defaults fit the shipped DBC; every mistake names its key and what was
expected; the shipped station files' [driver] tables are valid."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from drivers.socketcan import SocketCanSettings
from station.config.base import errors_from_validation, read_toml
from station.paths import shipped


def problems(**data):
    with pytest.raises(ValidationError) as info:
        SocketCanSettings.model_validate(data)
    return errors_from_validation(data, info.value)


def test_defaults_describe_the_shipped_dbc():
    s = SocketCanSettings()
    assert (s.interface, s.channel, s.dbc, s.output) == ("socketcan", "can0", "rov", "dbc")
    assert len(s.commands.thrusters) == 8
    assert s.dbc_file.name == "rov.dbc" and s.dbc_file.exists()


@pytest.mark.parametrize(
    ("data", "key", "expected"),
    [
        ({"interface": "canbus"}, "interface", "expected a python-can interface"),
        ({"bitrate": 500000}, "bitrate", "not used with interface 'socketcan' (set it with `ip link"),
        ({"interface": "virtual", "bitrate": 250000}, "bitrate", "a virtual bus has no bitrate"),
        ({"dbc": "no_such_vehicle"}, "dbc", "expected a readable DBC file: "),
        ({"measurement": {"depth_m": "DEPTH.Dpth"}}, "measurement.depth_m",
         "expected a signal of message DEPTH, one of: Depth, Counter"),
        ({"measurement": {"heading_rad": "DEPTH.Depth"}}, "measurement.heading_rad",
         "the DBC gives it unit 'm': expected a angle unit, one of 'deg', 'rad'"),
        ({"measurement": {"dvl_velocity_m_s": ["DVL_VELOCITY.VelX", "DVL_VELOCITY.VelY", "DVL_VELOCITY.Vz"]}},
         "measurement.dvl_velocity_m_s[2]", "expected a signal of message DVL_VELOCITY"),
        ({"measurement": {"depth": "DEPTH.Depth"}}, "measurement.depth", "unknown key"),
        ({"measurement": {"depth_m": "DEPTH"}}, "measurement.depth_m", "expected 'MESSAGE.Signal'"),
        ({"measurement": {"depth_m": "DEPHT.Depth"}}, "measurement.depth_m",
         "expected a message of the DBC, one of: THR_CMD_1_4"),
        ({"status": {"battery_v": "VEHICLE_STATUS.Leak"}}, "status.battery_v",
         "the DBC gives it unit '': expected a voltage unit, one of 'V', 'mV'"),
        ({"status": {"faults": {"leak": "DEPTH.Depth"}}}, "status.faults.leak",
         "expected a signal of the status message VEHICLE_STATUS"),
        ({"commands": {"thrusters": ["THR_CMD_1_4.T1", "THR_CMD_1_4.T1"]}}, "commands.thrusters[1]",
         "expected each signal once"),
        ({"commands": {"thrusters": ["DEPTH.Depth"]}}, "commands.thrusters[0]",
         "the DBC gives it unit 'm': expected a thruster setpoint unit"),
        ({"commands": {"thrusters": []}}, "commands.thrusters", "expected one setpoint signal per thruster"),
        ({"commands": {"ack_token": "ARM_REQUEST.Token"}}, "commands.ack_token",
         "expected a signal of a frame the vehicle sends"),
        ({"link_timeout_s": 0}, "link_timeout_s", "greater than 0"),
        ({"output": "pwm"}, "output", "'dbc' or 'dronecan'"),
        ({"dronecan": {"node_id": 0}}, "dronecan.node_id", "greater than or equal to 1"),
        ({"dronecan": {"esc_index": [0, 0]}}, "dronecan.esc_index", "expected each ESC index once"),
        ({"port": 70000}, "port", "less than or equal to 65535"),
        ({"chanel": "can1"}, "chanel", "unknown key"),
    ],
)
def test_mistakes_name_the_key_and_what_was_expected(data, key, expected):
    found = problems(**data)
    assert any(k == key and expected in text for k, _, text in found), found


@pytest.mark.parametrize("name", ["can_sim", "pool_can"])
def test_shipped_station_files_have_valid_driver_tables(name):
    data = read_toml(shipped("station", name))
    table = dict(data["driver"])
    assert table.pop("name") == "socketcan"
    settings = SocketCanSettings.model_validate(table)
    assert settings.dbc_file.exists()


def test_the_pool_file_drives_can0_over_socketcan():
    table = dict(read_toml(shipped("station", "pool_can"))["driver"])
    table.pop("name")
    s = SocketCanSettings.model_validate(table)
    assert (s.interface, s.channel) == ("socketcan", "can0")


def test_a_remapped_vehicle_validates_against_its_own_dbc(other_vehicle):
    dbc, table = other_vehicle
    s = SocketCanSettings.model_validate({"interface": "virtual", "channel": "x", **table})
    assert s.measurement.depth_m == "NAV.DepthCm" and s.dbc_file == dbc
