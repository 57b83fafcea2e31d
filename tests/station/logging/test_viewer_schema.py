"""Every channel's schema as the viewers read it: the port of Foxglove's ``parseJsonSchema``
refuses what the viewers refuse, and every schema that reaches an MCAP file passes it."""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from station.logging import RunLog
from station.logging.reader import read_run
from station.logging.schemas import CHANNELS, HEALTH_COUNTERS, TOPICS, VIEWER_TOPICS, errors
from station.logging.viewer_schema import ViewerSchemaError, parse_json_schema, viewer_schema

Messages = Callable[[int], dict[str, dict[str, Any]]]


def _objects(node: dict[str, Any], where: str) -> Iterator[tuple[str, dict[str, Any]]]:
    if node.get("type") == "object" or (isinstance(node.get("type"), list) and "object" in node["type"]):
        yield where, node
    for name, sub in node.get("properties", {}).items():
        yield from _objects(sub, f"{where}.{name}")
    if isinstance(node.get("items"), dict):
        yield from _objects(node["items"], f"{where}[]")


def _leaves(node: dict[str, Any], where: str = "") -> Iterator[str]:
    for name, sub in node.get("properties", {}).items():
        path = f"{where}.{name}" if where else name
        yield path
        yield from _leaves(sub, path)
        if isinstance(sub.get("items"), dict):
            yield from _leaves(sub["items"], path)


# ---- the port refuses what the viewers refuse (messages as the viewers print them) ----------
def test_port_refuses_a_type_array_with_the_viewers_message() -> None:
    with pytest.raises(ViewerSchemaError, match=r'^Unsupported type \["number","null"\] for depth_m$'):
        parse_json_schema(TOPICS["/vehicle/measurement"], "rov_station.Measurement")


def test_port_refuses_an_object_without_properties() -> None:
    schema = {"type": "object", "properties": {"counters": {"type": "object", "additionalProperties": {"type": "integer"}}}}
    with pytest.raises(ViewerSchemaError, match="Cannot convert undefined or null to object"):
        parse_json_schema(schema, "t")


@pytest.mark.parametrize(
    ("field", "message"),
    [
        ({"type": "null"}, 'Unsupported type "null" for a'),
        ({}, "Unsupported type undefined for a"),
        ({"enum": ["x", "y"]}, "Unsupported type undefined for a"),
        ({"type": "array", "items": {"type": "array", "items": {"type": "number"}}}, 'Unsupported type "array" for array item a'),
        ({"type": "array"}, "Cannot read properties of undefined \\(reading 'type'\\)"),
        ({"type": "string", "contentEncoding": "base16"}, 'Unsupported contentEncoding "base16" in a'),
        ({"oneOf": [{"const": 1}, {"const": "two"}]}, "oneOf alternatives must have number values"),
    ],
)
def test_port_refuses_the_other_shapes(field: dict[str, Any], message: str) -> None:
    with pytest.raises(ViewerSchemaError, match=message):
        parse_json_schema({"type": "object", "properties": {"a": field}}, "t")


def test_port_refuses_a_root_that_is_not_an_object() -> None:
    with pytest.raises(ViewerSchemaError, match='Expected "type": "object" for schema t, got "array"'):
        parse_json_schema({"type": "array", "items": {"type": "number"}}, "t")


def test_port_builds_the_viewers_definitions() -> None:
    types = parse_json_schema(VIEWER_TOPICS["/events"], "foxglove.Log")
    level = [f for f in types["foxglove.Log"] if f.name == "level" or f.is_constant]
    assert [(f.name, f.value) for f in level if f.is_constant][:2] == [("UNKNOWN", 0), ("DEBUG", 1)]
    assert level[-1].name == "level" and level[-1].type == "uint32"
    thr = parse_json_schema(VIEWER_TOPICS["/thrusters"], "rov_station.Thrusters")
    outer = {f.name: f for f in thr["rov_station.Thrusters"]}
    assert outer["thrusters"].is_array and outer["thrusters"].is_complex
    assert {f.name: f.type for f in thr["rov_station.Thrusters.thrusters"]} == {
        "name": "string",
        "thrust_n": "float64",
        "command": "float64",
        "pwm_us": "float64",
        "saturated": "bool",
    }


# ---- the station's schemas: strict for validation, viewer-safe in the files ------------------
@pytest.mark.parametrize("topic", list(TOPICS))
def test_every_viewer_schema_passes_the_viewers_parser_and_keeps_every_field(topic: str) -> None:
    safe = VIEWER_TOPICS[topic]
    types = parse_json_schema(safe, safe["title"])
    known = {f"{name.removeprefix(safe['title']).lstrip('.')}.{f.name}".lstrip(".") for name, fs in types.items() for f in fs}
    missing = set(_leaves(TOPICS[topic])) - known
    assert not missing, f"{topic}: the viewer would not know {sorted(missing)}"


@pytest.mark.parametrize("topic", list(TOPICS))
def test_every_object_has_named_properties(topic: str) -> None:
    for where, node in _objects(TOPICS[topic], topic):
        assert node.get("properties"), f"{where}: an object needs properties for the viewers"


def test_nullable_fields_stay_nullable_in_the_strict_schema_and_are_marked() -> None:
    assert TOPICS["/vehicle/state"]["properties"]["north_m"]["type"] == ["number", "null"]
    assert VIEWER_TOPICS["/vehicle/state"]["properties"]["north_m"] == {"type": "number", "nullable": True}
    assert VIEWER_TOPICS["/loop"]["properties"]["compute_s"] == {"type": "number"}
    assert TOPICS["/vehicle/state"]["properties"]["north_m"]["type"] == ["number", "null"], "strict schema unchanged"


def test_viewer_schema_refuses_a_real_union() -> None:
    with pytest.raises(ViewerSchemaError, match=r'\["number","string"\]'):
        viewer_schema({"title": "t.X", "type": "object", "properties": {"a": {"type": ["number", "string"]}}})


def test_channels_list_both_forms_for_every_topic() -> None:
    assert [c.topic for c in CHANNELS] == list(TOPICS)
    for channel in CHANNELS:
        assert channel.schema is TOPICS[channel.topic] and channel.viewer_schema is VIEWER_TOPICS[channel.topic]
        assert json.loads(channel.schema_bytes()) == channel.viewer_schema
        assert channel.schema_name == channel.schema["title"] and channel.encoding == "json"


def test_health_counters_are_fields_yet_others_stay_valid(sample: Messages) -> None:
    msg = json.loads(json.dumps(sample(0)["/vehicle/health"]))
    msg["counters"] = {name: 1 for name in HEALTH_COUNTERS} | {"rx_bad_crc": 3}
    assert errors("/vehicle/health", msg) == []
    msg["counters"]["rx_frames"] = -1
    assert errors("/vehicle/health", msg)


# ---- what the writers put into the file ----------------------------------------------------
def _file_schemas(path: Path) -> dict[str, tuple[str, dict[str, Any]]]:
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return {
        ch.topic: (summary.schemas[ch.schema_id].name, json.loads(summary.schemas[ch.schema_id].data))
        for ch in summary.channels.values()
    }


@pytest.mark.parametrize("backend", ["sdk", "mcap"])
def test_every_writer_path_puts_the_viewer_safe_schema_into_the_file(tmp_path: Path, backend: str, sample: Messages) -> None:
    path = tmp_path / "run.mcap"
    with RunLog(path, backend=backend) as log:
        handles = {t: log.add_channel(t, s) for t, s in TOPICS.items() if t not in ("/tf", "/events")}
        for topic, msg in sample(1).items():
            log.log(handles[topic], 1, msg)
        log.log_tf(1, (0.0, 0.0, -1.0), (0.0, 0.0, 0.0, 1.0))
        log.log_event(1, "info", "x")
    schemas = _file_schemas(path)
    assert set(schemas) == set(TOPICS)
    for topic, (name, schema) in schemas.items():
        assert schema == VIEWER_TOPICS[topic], topic
        parse_json_schema(schema, name)
    meas = read_run(path).messages["/vehicle/measurement"][0][1]
    assert meas["altitude_m"] is None and math.isfinite(meas["depth_m"]), "nulls stay nulls in the data"


def test_a_schema_the_viewers_cannot_read_is_refused_naming_topic_and_field(tmp_path: Path) -> None:
    log = RunLog(tmp_path / "x.mcap")
    bad = {"title": "t.Bad", "type": "object", "properties": {"v": {"type": ["number", "string"]}}}
    with pytest.raises(ValueError, match=r"/bad: schema 't.Bad' cannot be read by Foxglove viewers"):
        log.add_channel("/bad", bad)
    log.close()


def test_a_sim_run_log_is_read_by_the_viewers_parser(tmp_path: Path) -> None:
    from station.config.station import load_station
    from station.runtime import build_station

    resolved = load_station("sim", mission="paper_yaw", controller="fsmc")
    st = build_station(resolved, lockstep=True, log_path=tmp_path / "run.mcap")
    st.loop.arm()
    st.loop.run(1.0)
    st.close()
    schemas = _file_schemas(tmp_path / "run.mcap")
    assert set(schemas) >= set(TOPICS)
    for name, schema in schemas.values():
        parse_json_schema(schema, name)
    run = read_run(tmp_path / "run.mcap")
    counters = {k for _, m in run.messages["/vehicle/health"] for k in m["counters"]}
    assert counters and counters <= set(HEALTH_COUNTERS), f"sim counters not named in the schema: {counters - set(HEALTH_COUNTERS)}"
