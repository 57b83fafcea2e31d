"""Every positional maker's call site passes its dataclass's fields in the order it was written
for (drivers/positional.py). Before, module-level asserts held two of the orders (and vanished
under ``python -O``); the five makers of station/loop.py were held by nothing: reordering a
field of TickResult or ThrusterCommands would have put values into the wrong fields silently.

Each expected order below is what the call site builds (read off the call; for the sim driver
and the estimator, the module's own order constant). A class that gets a maker and is missing
here fails the test: add its order."""

from __future__ import annotations

import dataclasses

import drivers.sim_driver as sim_driver
import station.estimator as estimator
import station.loop  # noqa: F401 - its makers, made at import
from drivers.positional import MADE

CALL_ORDERS: dict[str, tuple[str, ...]] = {
    # drivers/sim_driver.py: _collect(...) then armed, mode and the three sample times; health()
    "drivers.messages.Measurement": ("depth_m", "depth_time_s", "heading_rad", "roll_rad", "pitch_rad",
                                     "yaw_rate_rad_s", "attitude_time_s", "heading_time_s", "dvl_velocity_m_s",
                                     "dvl_valid", "altitude_m", "dvl_time_s", "armed", "mode",
                                     "depth_sample_s", "attitude_sample_s", "dvl_sample_s"),
    "drivers.messages.Health": ("ok", "link_age_s", "faults", "counters", "battery_v", "latency_s", "detail",
                                "arm_blockers"),
    # station/estimator.py: update() -> _make_state(...)
    "station.estimator.EstimatedState": estimator._STATE_FIELDS,
    # station/loop.py
    "station.loop.TickResult": ("tick", "t_s", "state", "reference", "output", "commands", "safety_state",
                                "compute_s", "lateness_s", "overrun"),
    "station.loop.Actuation": ("output", "tau", "achieved", "thrust_n", "saturated", "scale", "commands"),
    "station.loop.Gated": ("output", "tau", "achieved", "thrust_n", "saturated", "scale", "commands"),
    "station.control.types.AxisState": ("position", "velocity"),
    "drivers.messages.ThrusterCommands": ("normalised", "pwm_us", "wrench", "time_s"),
    # station/allocation.py: Allocator._feasible_one -> _make_allocation(...)
    "station.allocation.Allocation": ("thrust_n", "achieved", "saturated", "scale"),
    # station/control/smc.py: _SlidingLaw._update_one -> _make_output(...)
    "station.control.types.AxisOutput": ("e1", "e2", "s", "k", "u", "force"),
    # station/reference.py: ReferenceShaper.update -> _make_reference(...)
    "station.control.types.AxisReference": ("position", "velocity", "acceleration"),
}


def _name(cls: type) -> str:
    return f"{cls.__module__}.{cls.__qualname__}"


def test_every_makers_call_order_is_its_dataclasss_field_order():
    made = {_name(cls): cls for cls in MADE if not cls.__module__.startswith("tests.")}
    for name in ("drivers.messages.Measurement", "drivers.messages.Health", "station.estimator.EstimatedState",
                 "station.loop.TickResult", "station.loop.Actuation", "station.loop.Gated",
                 "station.control.types.AxisState", "drivers.messages.ThrusterCommands"):
        assert name in made, f"{name}: no maker made for it any more (drop it from CALL_ORDERS)"
    missing = sorted(set(made) - set(CALL_ORDERS))
    assert not missing, f"makers without a recorded call order: {missing}"
    for name, cls in made.items():
        assert tuple(f.name for f in dataclasses.fields(cls)) == CALL_ORDERS[name], name


def test_the_sim_drivers_slice_is_the_collected_values():
    """sim_driver reads _FIELDS[:12] off the latest Measurement: the values before armed."""
    assert sim_driver._FIELDS[:12] == CALL_ORDERS["drivers.messages.Measurement"][:12]
    assert sim_driver._FIELDS[12:14] == ("armed", "mode")
