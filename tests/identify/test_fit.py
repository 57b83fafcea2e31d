"""Done-when 1 of issue 12: a hidden vehicle identified within 15 % from its own log."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from station.config.vehicle import load_vehicle
from station.identify.data import Series, from_mcap
from station.identify.pipeline import identify, priors_of
from station.identify.prepare import DOF

from .conftest import hidden_vehicle

TOLERANCE = 0.15


def truth_terms(axis: str) -> dict[str, float]:
    p = hidden_vehicle()
    i = DOF[axis]
    rigid = p.mass_kg if i < 3 else p.inertia_kg_m2[2]
    return {
        "added": p.added_mass[i],
        "linear": p.linear_damping[i],
        "quadratic": p.quadratic_damping[i],
        "net": p.weight_n - p.buoyancy_n,
        "rigid": rigid,
    }


def check_identified(result, speed: float) -> None:
    for axis in ("surge", "sway", "heave", "yaw"):
        fit = result.ident.axes[axis]
        assert fit.excited, f"{axis}: {fit.reason}"
        truth = truth_terms(axis)
        added = truth["rigid"] - fit.value("inertia")
        assert added == pytest.approx(truth["added"], rel=TOLERANCE), (axis, "added mass")
        peak = fit.peak_speed
        for term in ("linear", "quadratic"):
            est = fit.terms[term]
            if truth[term] != 0.0:
                if est.fitted:
                    assert est.value == pytest.approx(truth[term], rel=TOLERANCE), (axis, term)
                else:  # held at the prior: only acceptable if it hardly matters at this speed
                    power = 1 if term == "linear" else 2
                    force = abs(truth[term]) * peak**power
                    total = abs(truth["linear"]) * peak + abs(truth["quadratic"]) * peak**2
                    assert force < TOLERANCE * total, (axis, term, "not identified")
            elif est.fitted:  # a true zero: what was fitted must be negligible at the peak speed
                assert abs(est.value) * peak < TOLERANCE * abs(truth["quadratic"]) * peak**2, (axis, term)
        if axis == "heave":
            net = fit.terms["net"]
            assert math.copysign(1.0, net.value) == math.copysign(1.0, truth["net"])
            assert net.value == pytest.approx(truth["net"], rel=TOLERANCE)
    cn, ce = result.ident.current_ne_m_s
    assert math.hypot(cn - 0.6 * speed, ce - 0.8 * speed) < 0.02
    for axis in result.changed_axes:
        assert result.nrmse_identified[axis] < result.nrmse_prior[axis], axis
    assert result.better


@pytest.mark.parametrize("speed", [0.0, 0.1])
def test_hidden_vehicle_identified_within_15_percent(hidden_logs, speed):
    prior = load_vehicle("bluerov2_heavy")
    result = identify([hidden_logs[speed]], prior)
    check_identified(result, speed)
    tc = result.ident.time_constant
    assert tc.identified and tc.value_s == pytest.approx(0.15, rel=TOLERANCE)


def test_identified_through_dropped_dvl_reports_and_a_gap(hidden_logs, monkeypatch):
    """A third of the DVL reports lost, and 4 s of the log missing altogether (nothing
    logged: no commands, no sensors): still within 15 %."""
    log = from_mcap(hidden_logs[0.0])
    rng = np.random.default_rng(1)
    t0 = log.commands.t_s[0]

    def cut(s: Series, keep: np.ndarray | None = None) -> Series:
        gap = (s.t_s > t0 + 60.0) & (s.t_s < t0 + 64.0)
        mask = ~gap if keep is None else ~gap & keep
        return Series(s.t_s[mask], s.values[mask])

    damaged = dataclasses.replace(
        log,
        commands=cut(log.commands),
        depth=cut(log.depth),
        attitude=cut(log.attitude),
        dvl=cut(log.dvl, rng.uniform(size=len(log.dvl)) > 0.33),
    )
    import station.identify.pipeline as pipeline

    monkeypatch.setattr(pipeline, "load_log", lambda path, prior: damaged)
    result = identify([hidden_logs[0.0]], load_vehicle("bluerov2_heavy"))
    check_identified(result, 0.0)


def test_priors_are_the_files_values():
    priors = priors_of(load_vehicle("bluerov2_heavy"))
    assert priors["heave"].net == pytest.approx(132.6 - 131.6)
    assert priors["yaw"].rigid == pytest.approx(0.37)
    assert priors["surge"].added == pytest.approx(-6.36)
