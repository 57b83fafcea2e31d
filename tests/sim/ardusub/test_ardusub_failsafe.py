"""GCS heartbeat and pilot-input failsafes (ArduSub/failsafe.cpp semantics)."""

from __future__ import annotations

import pytest

from sim.ardusub.failsafe import Action, Failsafes, FailsafeSettings


def actions(events: list) -> list[Action]:
    return [e.action for e in events]


def test_gcs_failsafe_waits_for_a_first_heartbeat_and_acts_once_when_armed() -> None:
    fs = Failsafes(FailsafeSettings(pilot_input=0), boot_time_s=0.0)
    assert fs.update(100.0, armed=True) == []  # never saw a GCS: never triggers
    fs.gcs_heartbeat(100.0)
    assert fs.update(104.99, armed=True) == []
    events = fs.update(105.0, armed=True)
    assert actions(events) == [Action.WARN, Action.DISARM]
    assert events[0].text == "MYGCS: heartbeat lost"
    assert fs.gcs_active and fs.any_active
    assert fs.update(106.0, armed=True) == []  # acted already; next warning after 30 s
    assert actions(fs.update(135.1, armed=True)) == [Action.WARN]
    fs.gcs_heartbeat(136.0)
    assert fs.update(136.0, armed=True) == [] and not fs.gcs_active


def test_gcs_failsafe_only_warns_while_disarmed_and_follows_the_configured_action() -> None:
    fs = Failsafes(FailsafeSettings(pilot_input=0))
    fs.gcs_heartbeat(0.0)
    assert actions(fs.update(6.0, armed=False)) == [Action.WARN]
    assert actions(fs.update(7.0, armed=True)) == [Action.DISARM]
    hold = Failsafes(FailsafeSettings(gcs_enable=3, pilot_input=0))
    hold.gcs_heartbeat(0.0)
    assert actions(hold.update(5.0, armed=True)) == [Action.WARN, Action.DEPTH_HOLD]
    warn = Failsafes(FailsafeSettings(gcs_enable=1, pilot_input=0))
    warn.gcs_heartbeat(0.0)
    assert actions(warn.update(5.0, armed=True)) == [Action.WARN]
    off = Failsafes(FailsafeSettings(gcs_enable=0, pilot_input=0))
    off.gcs_heartbeat(0.0)
    assert off.update(50.0, armed=True) == []


def test_pilot_input_failsafe_neutral_then_disarm_once_per_loss() -> None:
    fs = Failsafes(FailsafeSettings(gcs_enable=0), boot_time_s=10.0)
    assert fs.update(12.9, armed=False) == []
    events = fs.update(13.0, armed=False)  # from boot, as the firmware does
    assert actions(events) == [Action.NEUTRAL, Action.DISARM]
    assert events[0].text == "Lost manual control"
    assert fs.update(14.0, armed=False) == []
    fs.pilot_input(20.0)
    assert fs.update(22.0, armed=True) == [] and not fs.pilot_active
    assert actions(fs.update(23.0, armed=True)) == [Action.NEUTRAL, Action.DISARM]
    warn_only = Failsafes(FailsafeSettings(gcs_enable=0, pilot_input=1))
    assert actions(warn_only.update(3.0, armed=True)) == [Action.NEUTRAL]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"gcs_enable": 5}, "FS_GCS_ENABLE = 5"),
        ({"pilot_input": 3}, "FS_PILOT_INPUT = 3"),
        ({"gcs_timeout_s": 0.0}, "FS_GCS_TIMEOUT"),
        ({"pilot_timeout_s": -1.0}, "FS_PILOT_TIMEOUT"),
    ],
)
def test_bad_settings_are_named(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        FailsafeSettings(**kwargs)
