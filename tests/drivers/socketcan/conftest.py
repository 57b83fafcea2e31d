"""Fixtures for the SocketCAN driver tests: a hand-set clock, a private virtual CAN channel
and a scripted vehicle that puts exact DBC frames on it."""

from __future__ import annotations

import itertools

import can
import cantools
import pytest

from drivers.socketcan import SocketCanDriver
from drivers.socketcan.dbc import SHIPPED_DBC_DIR
from station.config.vehicle import load_vehicle

DBC_PATH = SHIPPED_DBC_DIR / "rov.dbc"
_channels = itertools.count()


class ManualClock:
    """The station clock, moved by hand."""

    def __init__(self, t_s: float = 100.0) -> None:
        self.t = t_s

    def __call__(self) -> float:
        return self.t


class ScriptedVehicle:
    """The vehicle end of a virtual bus: sends exact DBC frames, records what it receives."""

    def __init__(self, channel: str) -> None:
        self.db = cantools.database.load_file(str(DBC_PATH))
        self.bus = can.Bus(interface="virtual", channel=channel)
        self._counters: dict[str, int] = {}

    def frame(self, name: str, counter: int | None = None, **values: float) -> can.Message:
        m = self.db.get_message_by_name(name)
        data = {s.name: 0 for s in m.signals}
        data.update(values)
        if "Counter" in data and "Counter" not in values:
            data["Counter"] = self._counters.get(name, 0) if counter is None else counter
            self._counters[name] = (data["Counter"] + 1) % 16
        return can.Message(arbitration_id=m.frame_id, is_extended_id=False, data=m.encode(data, strict=False))

    def send(self, name: str, **values: float) -> can.Message:
        msg = self.frame(name, **values)
        self.bus.send(msg)
        return msg

    def send_raw(self, msg: can.Message) -> None:
        self.bus.send(msg)

    def received(self, timeout_s: float = 0.0) -> list[can.Message]:
        out = []
        while (msg := self.bus.recv(timeout_s)) is not None:
            out.append(msg)
            timeout_s = 0.0
        return out

    def decode(self, msg: can.Message) -> tuple[str, dict[str, float]]:
        m = self.db.get_message_by_frame_id(msg.arbitration_id)
        return m.name, m.decode(bytes(msg.data), decode_choices=False)

    def received_decoded(self, timeout_s: float = 0.0) -> list[tuple[str, dict[str, float]]]:
        return [self.decode(m) for m in self.received(timeout_s) if not m.is_extended_id]

    def close(self) -> None:
        self.bus.shutdown()


@pytest.fixture(scope="session")
def params():
    return load_vehicle("bluerov2_heavy").to_params()


@pytest.fixture
def channel() -> str:
    return f"socketcan-test-{next(_channels)}"


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture
def vehicle(channel):
    v = ScriptedVehicle(channel)
    yield v
    v.close()


@pytest.fixture
def make_driver(params, channel, clock):
    """make_driver(**settings) -> an open SocketCanDriver on the test's channel."""
    drivers = []

    def make(**settings):
        driver = SocketCanDriver({"interface": "virtual", "channel": channel, **settings}, vehicle=params, now=clock)
        driver.open()
        drivers.append(driver)
        return driver

    yield make
    for d in drivers:
        d.close()


def _send_sensors(vehicle: ScriptedVehicle, driver: SocketCanDriver, **overrides: dict[str, float]) -> None:
    before = driver.store.counters()["rx_total"]
    frames = {
        "DEPTH": {"Depth": 1.5},
        "ATTITUDE": {"Heading": 90.0, "YawRate": 10.0, "Roll": 1.0, "Pitch": -2.0},
        "DVL_VELOCITY": {"VelX": 0.2, "VelY": -0.1, "VelZ": 0.05, "Fom": 0.002, "Valid": 1},
        "DVL_ALTITUDE": {"Altitude": 2.5, "Valid": 1},
        "VEHICLE_STATUS": {"BatteryVoltage": 15.8},
    }
    for name, values in frames.items():
        vehicle.send(name, **{**values, **overrides.get(name, {})})
    assert driver.store.wait_for_frames(before + len(frames), timeout_s=2.0)


@pytest.fixture
def feed(vehicle):
    """feed(driver, DEPTH={"Depth": 2.0}, ...): one of each sensor frame and a status frame
    (defaults below, overridden per message); returns once the driver has them all."""
    return lambda driver, **overrides: _send_sensors(vehicle, driver, **overrides)


OTHER_DBC = """VERSION ""
NS_ :
BS_:
BU_: TOP ROV
BO_ 16 SETPOINTS: 4 TOP
 SG_ Left : 0|16@1+ (1,0) [1100|1900] "us" ROV
 SG_ Right : 16|16@1- (0.01,0) [-100|100] "%" ROV
BO_ 17 BEAT: 1 TOP
 SG_ State : 0|1@1+ (1,0) [0|1] "" ROV
BO_ 18 ARMREQ: 2 TOP
 SG_ Req : 0|1@1+ (1,0) [0|1] "" ROV
 SG_ Tok : 8|8@1+ (1,0) [0|255] "" ROV
BO_ 19 ARMACK: 2 ROV
 SG_ On : 0|1@1+ (1,0) [0|1] "" TOP
 SG_ Res : 1|3@1+ (1,0) [0|7] "" TOP
 SG_ Tok : 8|8@1+ (1,0) [0|255] "" TOP
BO_ 32 NAV: 4 ROV
 SG_ DepthCm : 0|16@1+ (1,0) [0|30000] "cm" TOP
 SG_ HeadingRad : 16|16@1+ (0.0001,0) [0|6.2832] "rad" TOP
BO_ 33 STAT: 2 ROV
 SG_ On : 0|1@1+ (1,0) [0|1] "" TOP
 SG_ Wet : 1|1@1+ (1,0) [0|1] "" TOP
 SG_ Volts : 8|8@1+ (0.1,0) [0|25] "V" TOP
"""


@pytest.fixture
def other_vehicle(tmp_path):
    """Another vehicle's protocol: depth in cm, heading in rad, one thruster fed PWM in us
    and one in percent, no counters, no DVL. Returns (dbc path, [driver] table)."""
    dbc = tmp_path / "other.dbc"
    dbc.write_text(OTHER_DBC)
    table = {
        "dbc": str(dbc),
        "measurement": {"depth_m": "NAV.DepthCm", "heading_rad": "NAV.HeadingRad", "roll_rad": None,
                        "pitch_rad": None, "yaw_rate_rad_s": None, "dvl_velocity_m_s": None, "dvl_valid": None,
                        "dvl_fom_m_s": None, "altitude_m": None, "altitude_valid": None},
        "status": {"message": "STAT", "armed": "STAT.On", "battery_v": "STAT.Volts",
                   "faults": {"leak": "STAT.Wet"}, "armed_faults": {}},
        "commands": {"thrusters": ["SETPOINTS.Left", "SETPOINTS.Right"], "heartbeat_state": "BEAT.State",
                     "arm_request": "ARMREQ.Req", "arm_token": "ARMREQ.Tok", "ack_token": "ARMACK.Tok",
                     "ack_armed": "ARMACK.On", "ack_result": "ARMACK.Res"},
    }
    return dbc, table
