"""Metrics against signals whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.review import metrics as m

DT = 1e-3


def first_order(tau: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, t_end, DT)
    return t, 1.0 - np.exp(-t / tau)


def second_order(zeta: float, wn: float, t_end: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, t_end, DT)
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    y = 1.0 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + phi)
    return t, y


def test_first_order_step_rise_settling_and_no_overshoot() -> None:
    tau = 0.8
    t, y = first_order(tau, 20.0)
    info = m.step_info(t, y, 1.0)
    assert info.rise_time_s == pytest.approx(tau * math.log(9.0), abs=2 * DT)
    assert info.settling_time_s == pytest.approx(tau * math.log(50.0), abs=2 * DT)
    assert info.overshoot_pct == 0.0
    assert info.undershoot_pct == 0.0


def test_first_order_step_scaled_and_negative() -> None:
    tau = 0.5
    t, y = first_order(tau, 10.0)
    info = m.step_info(t, -3.0 * y, -3.0)
    assert info.rise_time_s == pytest.approx(tau * math.log(9.0), abs=2 * DT)
    assert info.settling_time_s == pytest.approx(tau * math.log(50.0), abs=2 * DT)
    assert info.overshoot_pct == 0.0


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_second_order_overshoot_and_peak_time(zeta: float) -> None:
    wn = 2.0
    t, y = second_order(zeta, wn, 30.0)
    info = m.step_info(t, y, 1.0)
    expected = 100.0 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert info.overshoot_pct == pytest.approx(expected, rel=1e-3)
    assert info.peak_time_s == pytest.approx(math.pi / (wn * math.sqrt(1 - zeta**2)), abs=2 * DT)
    assert info.peak == pytest.approx(1 + expected / 100, rel=1e-4)


def test_step_info_is_vectorised_over_trailing_axes() -> None:
    t, y1 = first_order(0.5, 10.0)
    _, y2 = second_order(0.3, 3.0, 10.0)
    stacked = np.stack([y1, 2 * y2], axis=-1)[:, None, :]  # (T, 1, 2)
    info = m.step_info(t, stacked, np.array([1.0, 2.0]))
    assert info.rise_time_s.shape == (1, 2)
    one = m.step_info(t, y1, 1.0)
    two = m.step_info(t, 2 * y2, 2.0)
    assert info.rise_time_s[0, 0] == one.rise_time_s
    assert info.overshoot_pct[0, 1] == pytest.approx(two.overshoot_pct)
    assert info.settling_time_s[0, 1] == two.settling_time_s


def test_step_never_reaching_gives_nan_and_zero_final_gives_nan() -> None:
    t = np.linspace(0, 5, 501)
    y = 0.5 * (1 - np.exp(-t))  # only reaches half of the asked step
    info = m.step_info(t, y, 1.0)
    assert math.isnan(info.rise_time_s) and math.isnan(info.settling_time_s)
    assert info.overshoot_pct == 0.0
    zero = m.step_info(t, y, 0.0)
    assert math.isnan(zero.overshoot_pct) and math.isnan(zero.rise_time_s)


def test_step_time_is_measured_from_first_sample() -> None:
    tau = 1.0
    t, y = first_order(tau, 15.0)
    info = m.step_info(t + 100.0, y, 1.0)
    assert info.settling_time_s == pytest.approx(tau * math.log(50.0), abs=2 * DT)


def test_constant_error_integrals() -> None:
    e0, duration = 0.3, 12.0
    t = np.linspace(0.0, duration, 601)
    e = np.full_like(t, -e0)
    assert m.iae(t, e) == pytest.approx(e0 * duration)
    assert m.ise(t, e) == pytest.approx(e0**2 * duration)
    assert m.itae(t, e) == pytest.approx(e0 * duration**2 / 2)
    assert m.steady_state_error(t, e, 5.0) == pytest.approx(e0)


def test_effort_of_a_ramp_force() -> None:
    t = np.linspace(0.0, 3.0, 3001)
    f = 2.0 * t
    assert m.control_effort(t, f) == pytest.approx(4.0 * 3.0**3 / 3, rel=1e-5)


def test_total_variation_of_a_sine() -> None:
    freq, amp = 1.5, 0.4
    t = np.arange(0.0, 10.0, 1e-3)
    c = amp * np.sin(2 * math.pi * freq * t)
    assert m.total_variation_rate(t, c) == pytest.approx(4 * amp * freq, rel=1e-3)


def test_high_frequency_share_of_two_tones() -> None:
    fs, n = 50.0, 2500  # 50 s at 50 Hz: 0.5 Hz and 5 Hz fall on bins
    t = np.arange(n) / fs
    low = np.sin(2 * math.pi * 0.5 * t)
    high = 0.5 * np.sin(2 * math.pi * 5.0 * t)
    c = np.stack([low + high, low, high + 3.0], axis=-1)
    share = m.high_frequency_share(t, c, 2.0)
    assert share[0] == pytest.approx(0.25 / 1.25, abs=1e-9)
    assert share[1] == pytest.approx(0.0, abs=1e-12)
    assert share[2] == pytest.approx(1.0, abs=1e-12)
    assert m.high_frequency_share(t, np.ones(n), 2.0) == 0.0
    with pytest.raises(ValueError, match="Nyquist"):
        m.high_frequency_share(t, c, 30.0)


def test_time_true_zero_order_hold() -> None:
    t = np.array([0.0, 1.0, 3.0, 4.0, 6.0])
    flag = np.array([[True, False], [False, False], [True, True], [True, True], [True, True]])
    np.testing.assert_allclose(m.time_true(t, flag), [1.0 + 1.0 + 2.0, 1.0 + 2.0])


def test_bad_time_base_is_named() -> None:
    with pytest.raises(ValueError, match="strictly increasing"):
        m.iae(np.array([0.0, 1.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="expected \\(T,\\)"):
        m.iae(np.arange(4.0), np.zeros(3))


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 5.0), st.floats(-10.0, 10.0).filter(lambda a: abs(a) > 1e-3), st.floats(0.1, 2.0))
def test_first_order_rise_time_scales_with_tau_not_amplitude(tau: float, amp: float, speed: float) -> None:
    t = np.linspace(0.0, 12 * tau, 4001)
    y = amp * (1 - np.exp(-t / tau))
    info = m.step_info(t, y, amp)
    dt = t[1] - t[0]
    assert info.rise_time_s == pytest.approx(tau * math.log(9.0), abs=2 * dt)
    assert info.overshoot_pct == 0.0
    assert m.iae(t * speed, y - amp) == pytest.approx(speed * m.iae(t, y - amp), rel=1e-9)


@pytest.mark.parametrize("n", [500, 501])
def test_high_frequency_share_matches_scipy_periodogram(n: int) -> None:
    from scipy.signal import periodogram

    rng = np.random.default_rng(3)
    fs = 50.0
    t = np.arange(n) / fs
    c = np.cumsum(rng.standard_normal((n, 3)), axis=0) * 0.01 + 0.05 * rng.standard_normal((n, 3))
    freq, pxx = periodogram(c, fs=fs, detrend="constant", axis=0)
    expected = pxx[freq > 2.0].sum(axis=0) / pxx[freq > 0].sum(axis=0)
    np.testing.assert_allclose(m.high_frequency_share(t, c, 2.0), expected, rtol=1e-10)


def test_dead_zone_takes_the_dead_band_out() -> None:
    c = np.array([-0.5, -0.07, -0.03, 0.0, 0.05, 0.07, 0.2])
    assert m.dead_zone(c, 0.07) == pytest.approx([-0.43, 0.0, 0.0, 0.0, 0.0, 0.0, 0.13])


def test_neutral_crossing_rate_skips_zeros() -> None:
    t = np.arange(11.0)  # 10 s
    c = np.array([0.1, 0.0, -0.1, -0.2, 0.0, 0.0, 0.3, 0.3, -0.1, 0.1, 0.0])
    # +, (0), -, -, (0), (0), +, +, -, +: four flips in 10 s
    assert float(m.neutral_crossing_rate(t, c)) == pytest.approx(0.4)
    both = np.stack([c, np.abs(c)], axis=-1)
    assert m.neutral_crossing_rate(t, both) == pytest.approx([0.4, 0.0])


def test_peak_to_peak_over_the_last_window() -> None:
    t = np.arange(0.0, 20.0, 0.01)
    e = np.where(t < 10.0, 5.0 * t, 3.0 + 0.02 * np.sin(2 * math.pi * t))
    assert float(m.peak_to_peak(t, e, 5.0)) == pytest.approx(0.04, rel=1e-3)
    with pytest.raises(ValueError, match="window"):
        m.peak_to_peak(t, e, 0.0)


def test_swings_tell_a_creep_from_an_oscillation() -> None:
    """A monotone return swings at most once over the window; a cycle of two periods at least
    twice; noise far below the peak-to-peak around a creep adds none (the quarter band)."""
    t = np.arange(0.0, 10.0, 0.02)
    creep = 0.3 * np.exp(-t / 4.0)
    noisy = creep + np.random.default_rng(0).normal(0.0, 1e-4, t.size)
    cycle = 0.03 * np.sin(2 * math.pi * 0.4 * t)  # two periods in the last 5 s
    drift_cycle = 0.004 * t + 0.03 * np.sin(2 * math.pi * 0.4 * t)  # drifting less than the cycle's p2p
    e = np.stack((creep, noisy, cycle, drift_cycle), axis=-1)
    got = m.swings(t, e, 5.0)
    assert got.shape == (4,)
    assert got[0] <= 1 and got[1] <= 1
    assert got[2] >= 2 and got[3] >= 2
    assert m.swings(t, np.zeros((t.size, 2)), 5.0).tolist() == [0.0, 0.0]  # flat: nothing beyond the band
    with pytest.raises(ValueError, match="window"):
        m.swings(t, e, 0.0)
