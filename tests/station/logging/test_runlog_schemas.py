"""Topic schemas: valid draft 2020-12, accept the loop's messages, reject broken ones."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

import jsonschema
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from station.logging.encoding import encode_json
from station.logging.foxglove_messages import frame_transform, log_level, log_message, quaternion_from_rpy
from station.logging.schemas import TOPICS, errors, validate

Messages = Callable[[int], dict[str, dict[str, Any]]]

OWN_TOPICS = [t for t in TOPICS if TOPICS[t]["title"].startswith("rov_station.")]
FOXGLOVE_TOPICS = {"/tf": "foxglove.FrameTransform", "/events": "foxglove.Log", "/vehicle/model": "foxglove.SceneUpdate"}


def test_own_and_official_topics_are_all_the_topics() -> None:
    assert set(OWN_TOPICS) | set(FOXGLOVE_TOPICS) == set(TOPICS)
    assert {t: TOPICS[t]["title"] for t in FOXGLOVE_TOPICS} == FOXGLOVE_TOPICS


@pytest.mark.parametrize("topic", list(TOPICS))
def test_schema_is_valid_draft_2020_12_object(topic: str) -> None:
    schema = TOPICS[topic]
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["type"] == "object"
    assert isinstance(schema["title"], str) and schema["title"]


@pytest.mark.parametrize("topic", OWN_TOPICS)
def test_own_schemas_are_titled_rov_station_and_type_every_field(topic: str) -> None:
    schema = TOPICS[topic]
    assert schema["title"].startswith("rov_station.")

    def check(node: dict, where: str) -> None:
        assert "type" in node or "enum" in node, f"{where} has no type"
        for name, sub in node.get("properties", {}).items():
            check(sub, f"{where}.{name}")
        if isinstance(node.get("items"), dict):
            check(node["items"], f"{where}[]")

    check(schema, topic)


@pytest.mark.parametrize("topic", [*OWN_TOPICS, "/vehicle/model"])
def test_loop_messages_validate_after_encoding(topic: str, sample: Messages) -> None:
    msg = json.loads(encode_json(sample(3)[topic]))
    assert errors(topic, msg) == []


def test_schema_fields_are_exactly_the_contract() -> None:
    assert list(TOPICS["/vehicle/measurement"]["properties"]) == [
        "depth_m",
        "heading_rad",
        "roll_rad",
        "pitch_rad",
        "yaw_rate_rad_s",
        "dvl_u_m_s",
        "dvl_v_m_s",
        "dvl_w_m_s",
        "dvl_valid",
        "altitude_m",
        "depth_age_s",
        "attitude_age_s",
        "heading_age_s",
        "dvl_age_s",
        "depth_sample_s",
        "attitude_sample_s",
        "dvl_sample_s",
        "armed",
        "mode",
    ]
    assert list(TOPICS["/control/axes"]["properties"]["yaw"]["properties"]) == [
        "e1",
        "e2",
        "s",
        "k",
        "u",
        "F",
    ]
    assert set(TOPICS["/control/reference"]["properties"]) == {
        "source",
        "north",
        "east",
        "depth",
        "heading",
        "heading_deg_d",
    }
    assert TOPICS["/safety"]["properties"]["state"]["enum"] == [
        "DISARMED",
        "ARMED",
        "HOLD",
        "MISSION",
        "MANUAL",
        "FAILSAFE",
        "ESTOP",
    ]


def test_missing_wrong_and_extra_fields_are_named(sample: Messages) -> None:
    msg = json.loads(encode_json(sample(0)["/vehicle/state"]))
    del msg["depth_m"]
    msg["heading_deg"] = "ninety"
    msg["speed"] = 1.0
    problems = errors("/vehicle/state", msg)
    text = "\n".join(problems)
    assert len(problems) == 3
    assert "'depth_m' is a required property" in text
    assert "$.heading_deg" in text and "'ninety' is not of type" in text
    assert "'speed' was unexpected" in text
    with pytest.raises(ValueError, match="/vehicle/state"):
        validate("/vehicle/state", msg)


def test_enums_and_integers_are_enforced(sample: Messages) -> None:
    msg = json.loads(encode_json(sample(0)["/safety"]))
    msg["state"] = "PANIC"
    msg["state_code"] = 2.5
    assert len(errors("/safety", msg)) == 2
    thr = json.loads(encode_json(sample(0)["/thrusters"]))
    thr["thrusters"][2]["pwm_us"] = None
    assert errors("/thrusters", thr) and "$.thrusters[2].pwm_us" in errors("/thrusters", thr)[0]


def test_loop_timing_may_not_be_null_but_measurements_may(sample: Messages) -> None:
    loop = json.loads(encode_json({**sample(0)["/loop"], "compute_s": math.nan}))
    assert errors("/loop", loop)
    meas = json.loads(encode_json({**sample(0)["/vehicle/measurement"], "depth_m": math.nan}))
    assert errors("/vehicle/measurement", meas) == []


def test_unknown_topic_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match=r"'/nope'.*expected one of"):
        validate("/nope", {})


def test_frame_transform_and_log_follow_the_official_schemas() -> None:
    tf = frame_transform(3_500_000_001, (1.0, 2.0, 3.0), (0.0, 0.0, 0.0, 1.0), "world", "base_link")
    assert tf["timestamp"] == {"sec": 3, "nsec": 500_000_001}
    validate("/tf", json.loads(encode_json(tf)))
    ev = log_message(7, log_level("warning"), "failsafe: depth stale", "rov-station")
    assert ev["level"] == 3
    validate("/events", json.loads(encode_json(ev)))
    broken = dict(ev, level=9)
    assert errors("/events", broken)


def test_frame_transform_refuses_non_finite_pose() -> None:
    with pytest.raises(ValueError, match="finite"):
        frame_transform(0, (math.nan, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), "world", "base_link")


def test_bad_event_level_names_the_choices() -> None:
    with pytest.raises(ValueError, match="debug, info, warning, error, fatal"):
        log_level("warn")


def test_quaternion_of_known_rotations() -> None:
    assert quaternion_from_rpy(0.0, 0.0, 0.0) == pytest.approx((0.0, 0.0, 0.0, 1.0))
    h = math.sqrt(0.5)
    assert quaternion_from_rpy(0.0, 0.0, math.pi / 2) == pytest.approx((0.0, 0.0, h, h))
    assert quaternion_from_rpy(math.pi / 2, 0.0, 0.0) == pytest.approx((h, 0.0, 0.0, h))
    assert quaternion_from_rpy(0.0, math.pi / 2, 0.0) == pytest.approx((0.0, h, 0.0, h))


@settings(max_examples=50, deadline=None)
@given(*(st.floats(-math.pi, math.pi) for _ in range(3)))
def test_quaternion_is_unit_and_rotates_like_zyx_euler(roll: float, pitch: float, yaw: float) -> None:
    x, y, z, w = quaternion_from_rpy(roll, pitch, yaw)
    assert x * x + y * y + z * z + w * w == pytest.approx(1.0)
    # heading recovered from the quaternion (standard ZYX extraction)
    yaw_back = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    if abs(pitch) < 1.5:
        assert math.remainder(yaw_back - yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
