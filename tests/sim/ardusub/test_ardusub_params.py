"""The simulated ArduSub serves its parameters as ArduSub does, and in passthrough its thrusters
push as ArduSub's frame table times its own MOT_n_DIRECTION, whatever the station's file says."""

from __future__ import annotations

import numpy as np
import pytest

from sim.ardusub.failsafe import FailsafeSettings
from sim.ardusub.settings import ArduSubSettings, passthrough_functions
from station.config.vehicle import load_vehicle
from station.paths import shipped
from station.thruster_map import ThrusterMap

NO_PILOT_FS = FailsafeSettings(pilot_input=0)


def values(gcs) -> dict[str, float]:
    return {m.param_id: m.param_value for _, m in gcs.of_type("PARAM_VALUE")}


def test_param_request_read_by_name_and_index_and_the_list(make_gcs, heavy) -> None:
    gcs = make_gcs(heavy, ArduSubSettings(servo_functions=passthrough_functions(8), motor_directions=(1, -1)))
    for name in ("FRAME_CONFIG", "MOT_2_DIRECTION", "SERVO3_FUNCTION", "MAV_GCS_SYSID", "NO_SUCH_PARAM"):
        gcs.send(gcs.mav.param_request_read_encode(1, 1, name.encode(), -1))
    got = values(gcs)
    assert got == {"FRAME_CONFIG": 2.0, "MOT_2_DIRECTION": -1.0, "SERVO3_FUNCTION": 53.0, "MAV_GCS_SYSID": 255.0}
    assert gcs.vehicle.counters["param_unknown"] == 1  # no answer for an unknown name, as ArduPilot
    gcs.send(gcs.mav.param_request_read_encode(1, 1, b"", 0))
    first = gcs.of_type("PARAM_VALUE")[-1][1]
    assert first.param_id == "FRAME_CONFIG" and first.param_index == 0 and first.param_count == len(gcs.vehicle.parameters)
    gcs.send(gcs.mav.param_request_read_encode(7, 1, b"FRAME_CONFIG", -1))  # another system's
    gcs.received.clear()
    gcs.send(gcs.mav.param_request_list_encode(1, 1))
    listed = values(gcs)
    assert len(listed) == len(gcs.vehicle.parameters) >= 1 + 12 + 16
    assert [listed[f"MOT_{n}_DIRECTION"] for n in range(1, 13)] == [1.0, -1.0] + [1.0] * 10
    assert listed["SYSID_MYGCS"] == 255.0 and listed["SERVO9_FUNCTION"] == 0.0


def pulses_for(vehicle_name: str, wrench: list[float]) -> list[int]:
    """The station's passthrough pulses for ``wrench`` (N, N m) with this vehicle file."""
    params = load_vehicle(shipped("vehicles", vehicle_name)).to_params()
    f = np.linalg.pinv(params.allocation_array()) @ np.array(wrench)
    tmap = ThrusterMap(params.thrust_curve, [t.reversed for t in params.thrusters])
    return [int(p) for p in tmap.pwm_us(tmap.normalised(f))]


@pytest.mark.parametrize(("vehicle_name", "right"), [("bluerov2_heavy_ardusub", True), ("bluerov2_heavy", False)])
def test_passthrough_follows_the_frame_table_not_the_station_file(make_gcs, heavy, vehicle_name, right) -> None:
    gcs = make_gcs(heavy, ArduSubSettings(servo_functions=passthrough_functions(8), failsafe=NO_PILOT_FS), depth_m=1.0)
    pulses = pulses_for(vehicle_name, [0.0, 0.0, 20.0, 0.0, 0.0, 1.0])  # 20 N down, 1 N m to starboard
    v = gcs.vehicle
    gcs.run(2.0, lambda: gcs.send(gcs.mav.rc_channels_override_encode(1, 1, *pulses, *([65535] * 10))))
    depth, roll, yaw = float(v.plant.eta[2]), float(v.plant.eta[3]), float(v.plant.eta[5])
    if right:  # every thruster pushes as the file says: down and turning to starboard
        assert depth > 1.3 and yaw > 0.2 and abs(roll) < 0.05
    else:  # six thrusters the other way: it turns to port and the verticals cancel out
        assert depth < 1.1 and yaw < -0.2
