"""The [driver] table for name = "mavlink": defaults, and errors that name the key."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from drivers import driver_class
from drivers.mavlink import MavlinkDriver, MavlinkSettings
from drivers.messages import DriverError


def test_registered_under_mavlink_with_its_settings_model() -> None:
    cls = driver_class("mavlink")
    assert cls is MavlinkDriver and cls.Settings is MavlinkSettings


def test_defaults_match_a_blueos_ground_station() -> None:
    s = MavlinkSettings()
    assert s.connection == "udpin:127.0.0.1:14550"
    assert (s.system_id, s.target_system) == (255, 1)
    assert s.output == "manual_control" and s.mode == "MANUAL"
    assert s.rate_ids()[30] == 20.0  # ATTITUDE


@pytest.mark.parametrize(
    "data, key, message",
    [
        ({"connection": "tcpx:1.2.3.4:5760"}, "connection", "expected udpin:HOST:PORT"),
        ({"connection": "tcp:1.2.3.4:0"}, "connection", "out of range"),
        ({"output": "passthrough"}, "", "expected the RC channel of each thruster"),
        ({"thruster_channels": [1, 1, 2]}, "thruster_channels", "its own channel"),
        ({"thruster_channels": [0, 19]}, "thruster_channels", "RC channels 1..18"),
        ({"message_rates_hz": {"ATTITUDE_FAST": 5.0}}, "message_rates_hz", "expected a MAVLink message name"),
        ({"message_rates_hz": {"ATTITUDE": 0.0}}, "message_rates_hz", "rate in (0, 200] Hz"),
        ({"system_id": 1}, "", "ground-station id other than the vehicle's"),
        ({"heartbeat_period_s": 2.0}, "heartbeat_period_s", "less than or equal to 1"),
        ({"full_scale": {"surge_n": -1.0}}, "full_scale.surge_n", "greater than 0"),
        ({"depth_sorce": "vfr_hud"}, "depth_sorce", "Extra inputs"),
    ],
)
def test_bad_settings_name_the_key(data: dict, key: str, message: str) -> None:
    with pytest.raises(ValidationError) as info:
        MavlinkSettings.model_validate(data)
    errors = info.value.errors()
    assert any(".".join(str(p) for p in e["loc"]) == key and message in e["msg"] for e in errors), errors


def test_thruster_channels_must_cover_the_vehicle(heavy) -> None:
    with pytest.raises(ValueError, match="expected 8 channels, one per thruster"):
        MavlinkDriver({"output": "passthrough", "thruster_channels": [1, 2, 3]}, vehicle=heavy, now=lambda: 0.0)


def test_missing_signing_key_file_is_a_driver_error(heavy, tmp_path) -> None:
    with pytest.raises(DriverError, match="signing_key_file .*nope.key: cannot read it"):
        MavlinkDriver({"signing_key_file": str(tmp_path / "nope.key")}, vehicle=heavy, now=lambda: 0.0)


def test_shipped_station_files_validate() -> None:
    from station.config.station import load_station

    for name in ("mavlink_sim", "mavlink_sim_manual_control", "pool_ardusub"):
        resolved = load_station(name)
        assert resolved.driver_name == "mavlink"
        MavlinkSettings.model_validate(resolved.driver_settings)
