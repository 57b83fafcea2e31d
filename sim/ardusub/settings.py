"""Parameters of the simulated ArduSub autopilot, named after the ArduSub parameters they stand for.

Outputs and wiring, the part a vehicle file cannot say:

- ``servo_functions[s]`` is SERVO{s+1}_FUNCTION: 33..44 = Motor1..Motor12 (ArduSub's mixer),
  51..66 = RCIN1..RCIN16 (the RC channel passed straight through: per-thruster control by
  RC_CHANNELS_OVERRIDE), 0 = disabled. Default: Motor1..MotorN on SERVO1..SERVON.
- ``wiring[s]`` is the plant thruster (0-based, the frame's motor order) that servo output
  s+1 drives. Default: servo n drives the thruster in motor n's place, as on a vehicle wired
  the stock way; another order simulates ESCs plugged into the wrong outputs.
- ``motor_directions[m]`` is MOT_{m+1}_DIRECTION, default +1 for every motor as ArduSub ships.
  The plant's thrusters follow ArduSub's frame table times these values
  (:mod:`sim.ardusub.frame_plant`): the simulated vehicle is set up right for its own hardware,
  whatever the station's vehicle file says. So in passthrough a pulse above 1500 us on servo n
  pushes along ``row_n * MOT_n_DIRECTION``, exactly as on ArduSub.

Passthrough (RCIN) outputs follow the RC channel whether or not the vehicle is armed, as on
the real autopilot: the station must send neutral when it does not mean thrust. A channel
whose override has lapsed (RC_OVERRIDE_TIME) has no pulse, and the ESC stops.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.ardusub.failsafe import FailsafeSettings
from sim.ardusub.mixer import FRAMES
from sim.ardusub.modes import HoldGains
from sim.ardusub.streams import HEARTBEAT_PERIOD_S
from vehicle.ardusub_frames import MOTOR_FUNCTION_BASE, RCIN_FUNCTION_BASE

N_SERVOS = 16
N_RC_CHANNELS = 18


def motor_functions(n_motors: int) -> tuple[int, ...]:
    """SERVOn_FUNCTION = Motor n for n = 1..n_motors (the stock ArduSub setup)."""
    return tuple(MOTOR_FUNCTION_BASE + m for m in range(n_motors))


def passthrough_functions(n_outputs: int) -> tuple[int, ...]:
    """SERVOn_FUNCTION = RCIN n for n = 1..n_outputs (Blue Robotics' per-thruster recipe)."""
    return tuple(RCIN_FUNCTION_BASE + n for n in range(n_outputs))


@dataclass(frozen=True, slots=True)
class ArduSubSettings:
    """SYSID_THISMAV, SYSID_MYGCS, FRAME_CONFIG, RC_OVERRIDE_TIME, JS_GAIN_DEFAULT, JS_THR_GAIN,
    the failsafes, outputs and the simulator's own loop and environment figures."""

    system_id: int = 1
    component_id: int = 1
    gcs_system_id: int = 255
    frame_config: int = 2
    failsafe: FailsafeSettings = field(default_factory=FailsafeSettings)
    rc_override_time_s: float = 3.0
    pilot_gain: float = 0.5
    throttle_gain: float = 1.0
    servo_functions: tuple[int, ...] | None = None
    wiring: tuple[int, ...] | None = None
    motor_directions: tuple[int, ...] | None = None
    loop_rate_hz: float = 100.0
    surface_pressure_pa: float = 101325.0
    fluid_density_kg_m3: float = 997.0
    water_temperature_c: float = 15.0
    battery_full_v: float = 16.0
    battery_capacity_mah: float = 18000.0
    timesync_period_s: float = 10.0
    heartbeat_period_s: float = HEARTBEAT_PERIOD_S  # ArduSub: 1 Hz, always; longer only to test who waits for it
    gains: HoldGains = field(default_factory=HoldGains)

    def __post_init__(self) -> None:
        for name in ("system_id", "gcs_system_id"):
            value = getattr(self, name)
            if not 1 <= value <= 255:
                raise ValueError(f"{name} = {value}: expected a MAVLink system id 1..255")
        if self.system_id == self.gcs_system_id:
            raise ValueError(f"system_id = gcs_system_id = {self.system_id}: expected different ids")
        if self.frame_config not in FRAMES:
            raise ValueError(f"frame_config = {self.frame_config}: expected 1 (VECTORED) or 2 (VECTORED_6DOF)")
        if not 0.0 < self.pilot_gain <= 1.0:
            raise ValueError(f"pilot_gain = {self.pilot_gain}: expected JS_GAIN in (0, 1]")
        if not 0.0 < self.throttle_gain <= 4.0:
            raise ValueError(f"throttle_gain = {self.throttle_gain}: expected JS_THR_GAIN in (0, 4]")
        if not 0.0 < self.rc_override_time_s <= 120.0:
            raise ValueError(f"rc_override_time_s = {self.rc_override_time_s}: expected (0, 120] s")
        if not 0.1 <= self.heartbeat_period_s <= 600.0:
            raise ValueError(f"heartbeat_period_s = {self.heartbeat_period_s}: expected 0.1..600 s")
        if not 10.0 <= self.loop_rate_hz <= 1000.0:
            raise ValueError(f"loop_rate_hz = {self.loop_rate_hz}: expected 10..1000 Hz")
        if self.servo_functions is not None:
            if len(self.servo_functions) > N_SERVOS:
                raise ValueError(f"servo_functions: {len(self.servo_functions)} outputs, expected at most {N_SERVOS}")
            for s, function in enumerate(self.servo_functions):
                ok = function == 0 or MOTOR_FUNCTION_BASE <= function < MOTOR_FUNCTION_BASE + 12
                ok = ok or RCIN_FUNCTION_BASE <= function < RCIN_FUNCTION_BASE + 16
                if not ok:
                    raise ValueError(
                        f"SERVO{s + 1}_FUNCTION = {function}: expected 0, 33..44 (Motor1..12) or 51..66 (RCIN1..16)"
                    )
        if self.motor_directions is not None and any(d not in (-1, 1) for d in self.motor_directions):
            raise ValueError(f"motor_directions = {self.motor_directions}: expected each MOT_n_DIRECTION -1 or 1")

    def resolved_motor_directions(self) -> tuple[int, ...]:
        """MOT_n_DIRECTION of every motor of the frame (+1 where not given)."""
        given = tuple(self.motor_directions or ())[: self.n_motors]
        return given + (1,) * (self.n_motors - len(given))

    @property
    def n_motors(self) -> int:
        return len(FRAMES[self.frame_config])

    def resolved_servo_functions(self) -> tuple[int, ...]:
        return self.servo_functions if self.servo_functions is not None else motor_functions(self.n_motors)
