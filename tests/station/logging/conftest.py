"""One message per topic, shaped exactly as the loop builds them (the schemas' contract),
offered to the tests as the ``sample`` fixture."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pytest

from station.logging.foxglove_messages import vehicle_model

NAN = math.nan


def axis(x: float) -> dict[str, float]:
    return {"e1": 0.1 * x, "e2": -0.2, "s": 0.3, "k": 1.5, "u": NAN, "F": 12.0 * x}


def wrench(scale: float) -> dict[str, float]:
    return {"X": 10.0 * scale, "Y": -2.0, "Z": 5.0, "K": 0.0, "M": 0.0, "N": 1.25}


def messages(i: int = 0) -> dict[str, dict[str, Any]]:
    """topic -> message for tick ``i`` (NaN where the station would have an unknown)."""
    x = float(i)
    return {
        "/vehicle/measurement": {
            "depth_m": 1.0 + 0.01 * x,
            "heading_rad": 0.5,
            "roll_rad": 0.01,
            "pitch_rad": -0.02,
            "yaw_rate_rad_s": 0.003,
            "dvl_u_m_s": 0.2,
            "dvl_v_m_s": 0.0,
            "dvl_w_m_s": -0.01,
            "dvl_valid": True,
            "altitude_m": NAN,
            "depth_age_s": 0.02,
            "attitude_age_s": 0.01,
            "heading_age_s": 0.01,
            "dvl_age_s": math.inf,
            "depth_sample_s": 120.5 + 0.02 * x,
            "attitude_sample_s": 120.51 + 0.02 * x,
            "dvl_sample_s": NAN,
            "armed": True,
            "mode": "MANUAL",
        },
        "/vehicle/state": {
            "north_m": 0.1 * x,
            "east_m": -0.05 * x,
            "depth_m": 1.0,
            "heading_rad": 0.5,
            "heading_deg": math.degrees(0.5),
            "u_m_s": 0.2,
            "v_m_s": 0.0,
            "w_m_s": 0.0,
            "r_rad_s": NAN,
            "depth_stale": False,
            "heading_stale": False,
            "dvl_stale": True,
            "heave_source": "depth",
        },
        "/vehicle/health": {
            "ok": True,
            "link_age_s": 0.05,
            "faults": ["leak"] if i % 2 else [],
            "battery_v": NAN,
            "latency_s": 0.004,
            "counters": {"frames": 100 + i, "malformed": 0},
        },
        "/control/reference": {
            "source": "mission",
            "north": {"x_d": 0.1 * x, "dx_d": 0.1, "ddx_d": 0.0},
            "east": {"x_d": 0.0, "dx_d": 0.0, "ddx_d": 0.0},
            "depth": {"x_d": 2.0, "dx_d": 0.0, "ddx_d": NAN},
            "heading": {"x_d": 0.5, "dx_d": 0.0, "ddx_d": 0.0},
            "heading_deg_d": math.degrees(0.5),
        },
        "/control/axes": {
            "controller": "fsmc",
            "surge": axis(1.0),
            "sway": axis(2.0),
            "heave": axis(3.0),
            "yaw": axis(4.0),
        },
        "/control/wrench": {"requested": wrench(1.0), "achieved": wrench(0.8), "scale": 0.8},
        "/thrusters": {
            "thrusters": [
                {
                    "name": f"t{k}",
                    "thrust_n": 1.5 * k,
                    "command": 0.1 * k,
                    "pwm_us": 1500 + 40 * k,
                    "saturated": k == 7,
                }
                for k in range(8)
            ],
            "any_saturated": True,
        },
        "/loop": {
            "tick": i,
            "planned_s": 0.02 * x,
            "start_s": 0.02 * x + 1e-4,
            "compute_s": 5e-5,
            "lateness_s": 1e-4,
            "overrun": False,
            "overruns": 0,
            "period_s": 0.02,
            "dropped_log_messages": 0,
        },
        "/vehicle/model": vehicle_model(1_000_000_000 + i),
        "/safety": {
            "state": "MISSION",
            "state_code": 3,
            "armed": True,
            "cause": "",
            "failsafe_action": "neutral",
        },
    }


@pytest.fixture
def sample() -> Callable[[int], dict[str, dict[str, Any]]]:
    """``sample(i)`` -> topic -> message of tick i."""
    return messages
