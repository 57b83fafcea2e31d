"""Thruster output: RC override channel maps and MANUAL_CONTROL scaling."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.mavlink.output import (
    MANUAL_NEUTRAL,
    FullScaleWrench,
    ManualControlScaler,
    derived_full_scale,
    neutral_rc_override,
    rc_override_channels,
)
from sim.ardusub.mixer import manual_control_to_rc

FS = FullScaleWrench(surge_n=50.0, sway_n=40.0, heave_n=80.0, yaw_n_m=10.0)


def test_rc_override_puts_each_thruster_on_its_channel() -> None:
    out = rc_override_channels([1600, 1400, 2000, 1000], [9, 1, 2, 18])
    assert len(out) == 18
    assert out[8] == 1600 and out[0] == 1400
    assert out[1] == 1900 and out[17] == 1100  # clamped to the ESC range
    assert all(v == 65535 for i, v in enumerate(out) if i not in (0, 1, 8, 17))  # ignore the rest
    assert neutral_rc_override([3, 4]) == tuple(1500 if i in (2, 3) else 65535 for i in range(18))
    with pytest.raises(ValueError):
        rc_override_channels([1500], [1, 2])


def test_linear_manual_control_scaling(heavy) -> None:
    scaler = ManualControlScaler(FS, shaping="linear", vehicle=heavy, pilot_gain=0.5)
    assert scaler.axes((0, 0, 0, 0, 0, 0)) == MANUAL_NEUTRAL == (0, 0, 500, 0)
    assert scaler.axes((25.0, -40.0, 40.0, 7.0, 7.0, 5.0)) == (500, -1000, 250, 500)  # K, M ignored
    assert scaler.axes((500.0, 0, -800.0, 0, 0, -99.0)) == (1000, 0, 1000, -1000)  # clamped; -Z is up
    assert scaler.axes((float("nan"), 0, 0, 0, 0, 0)) == MANUAL_NEUTRAL


def test_full_scale_is_derived_from_thrust_curve_geometry_and_gain(heavy) -> None:
    fs = derived_full_scale(heavy, 0.5)
    b = np.abs(heavy.allocation_array())
    command = np.asarray(heavy.thrust_curve.command)
    thrust = np.asarray(heavy.thrust_curve.thrust_n)
    per = 0.5 * (np.interp(0.5, command, thrust) - np.interp(-0.5, command, thrust))
    assert fs.surge_n == pytest.approx(b[0].sum() * per)
    assert fs.heave_n == pytest.approx(4 * per)
    assert fs.yaw_n_m == pytest.approx(b[5].sum() * per)
    assert derived_full_scale(heavy, 1.0).surge_n > 2 * fs.surge_n  # thrust grows faster than command


def test_thrust_curve_shaping_delivers_the_requested_share(heavy) -> None:
    fs = derived_full_scale(heavy, 0.5)
    scaler = ManualControlScaler(fs, shaping="thrust_curve", vehicle=heavy, pilot_gain=0.5)
    command = np.asarray(heavy.thrust_curve.command)
    thrust = np.asarray(heavy.thrust_curve.thrust_n)
    for share in (0.05, 0.25, 0.6, 1.0):
        x, _, z, _ = scaler.axes((share * fs.surge_n, 0, -share * fs.heave_n, 0, 0, 0))
        # what ArduSub then does: RC5 = 1500 + 0.4 * gain * x, each horizontal at (RC5 - 1500) / 400
        motor = (manual_control_to_rc(x, 0, z, 0, gain=0.5)[5] - 1500) / 400
        delivered = 0.5 * (np.interp(motor, command, thrust) - np.interp(-motor, command, thrust))
        per_full = fs.surge_n / np.abs(heavy.allocation_array()[0]).sum()
        assert delivered / per_full == pytest.approx(share, abs=0.03)
        assert z > 500  # up
    linear = ManualControlScaler(fs, shaping="linear", vehicle=heavy, pilot_gain=0.5)
    small = (0.05 * fs.surge_n, 0, 0, 0, 0, 0)
    assert scaler.axes(small)[0] > 3 * linear.axes(small)[0]  # small forces are not lost in the deadband


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-1e4, 1e4), min_size=6, max_size=6), st.sampled_from(["linear", "thrust_curve"]))
def test_axes_always_in_range_and_sign_preserving(heavy, wrench: list[float], shaping: str) -> None:
    x, y, z, r = ManualControlScaler(FS, shaping=shaping, vehicle=heavy, pilot_gain=0.5).axes(wrench)
    assert -1000 <= x <= 1000 and -1000 <= y <= 1000 and -1000 <= r <= 1000 and 0 <= z <= 1000
    assert np.sign(x) in (0, np.sign(wrench[0])) and np.sign(r) in (0, np.sign(wrench[5]))
    assert np.sign(500 - z) in (0, np.sign(wrench[2]))
