import math

import pytest

from drivers import Driver, ThrusterCommands, create_driver
from drivers.messages import DriverError
from station.clock import LockstepClock
from station.config.vehicle import load_vehicle


@pytest.fixture(scope="module")
def params():
    return load_vehicle("bluerov2_heavy").to_params()


def make(params, **settings):
    clock = LockstepClock()
    driver = create_driver("sim", {"start_depth_m": 1.0, **settings}, vehicle=params, now=clock.now)
    clock.bind(driver.advance_to)
    return driver, clock


def test_sim_driver_satisfies_the_protocol(params):
    driver, _ = make(params)
    assert isinstance(driver, Driver)
    assert driver.n_thrusters == 8


def test_sensors_arrive_at_their_own_rates(params):
    driver, clock = make(params)
    depth_times, att_times, dvl_times = set(), set(), set()
    with driver:
        for k in range(1, 501):  # 10 s at 50 Hz
            clock.sleep_until(k * 0.02)
            m = driver.read(clock.now())
            depth_times.add(m.depth_time_s)
            att_times.add(m.attitude_time_s)
            dvl_times.add(m.dvl_time_s)
            # never stamped in the future (NaN until the first sample arrives)
            assert not (m.depth_time_s > clock.now()) and not (m.attitude_time_s > clock.now())
    ahrs, depth, dvl = params.sensors.ahrs, params.sensors.depth, params.sensors.dvl
    # distinct sample times seen by a 50 Hz reader: min(sensor rate, 50) per second
    assert len(depth_times) == pytest.approx(10 * min(depth.rate_hz, 50), rel=0.15)
    assert len(att_times) == pytest.approx(10 * min(ahrs.rate_hz, 50), rel=0.15)
    assert len(dvl_times) == pytest.approx(10 * dvl.rate_hz, rel=0.3)
    assert math.isfinite(m.depth_m) and m.depth_m == pytest.approx(1.0, abs=0.3)


def test_commands_move_the_vehicle_only_when_armed(params):
    driver, clock = make(params)
    up = ThrusterCommands(normalised=(0.0, 0.0, 0.0, 0.0, -0.5, 0.5, 0.5, -0.5), pwm_us=(1500,) * 8)
    with driver:
        for k in range(1, 101):
            driver.write(up)  # disarmed: ignored
            clock.sleep_until(k * 0.02)
        assert max(abs(t) for t in driver.sim.thrust_n) == 0.0
        driver.arm()
        for k in range(101, 201):
            driver.write(up)
            clock.sleep_until(k * 0.02)
        assert max(abs(t) for t in driver.sim.thrust_n) > 1.0
        driver.disarm()
        assert max(abs(c) for c in driver.sim.commands) == 0.0


def test_wrong_command_count_is_a_driver_error(params):
    driver, _ = make(params)
    with driver:
        with pytest.raises(DriverError, match="expected 8 thruster commands, got 6"):
            driver.write(ThrusterCommands.neutral(6))


def test_realtime_mode_steps_physics_to_now(params):
    t = [0.0]
    driver = create_driver("sim", {"lockstep": False}, vehicle=params, now=lambda: t[0])
    with driver:
        t[0] = 1.5
        driver.read(t[0])
        assert driver.sim.time_s == pytest.approx(1.5, abs=1e-9)
