"""The viewer's own ``parseJsonSchema`` (Foxglove Studio 1.48's bundle, run under node) reads
every channel schema the station writes, refuses the strict ones the issue saw refused, and
agrees with the Python port on every case the port's tests use."""

from __future__ import annotations

import json
import subprocess
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest

from station.logging.schemas import TOPICS, VIEWER_TOPICS
from station.logging.viewer_schema import ViewerSchemaError, parse_json_schema
from tests.viewer.viewer_env import missing_studio, node, studio_base

SCRIPT = Path(__file__).with_name("parse_json_schema.mjs")

EDGE_CASES: dict[str, dict[str, Any]] = {
    f"edge{i}": {"title": f"edge{i}", "type": "object", "properties": {"a": field}}
    for i, field in enumerate(
        [
            {"type": "null"},
            {},
            {"enum": ["x", "y"]},
            {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
            {"type": "array"},
            {"type": "string", "contentEncoding": "base16"},
            {"type": "string", "contentEncoding": "base64"},
            {"oneOf": [{"const": 1}, {"const": "two"}]},
            {"oneOf": [{"const": 1, "title": "ONE"}, {"const": 2, "title": "TWO"}]},
            {"type": "object", "additionalProperties": {"type": "integer"}},
            {"type": "object", "properties": {"b": {"type": "array", "items": {"type": "object", "properties": {}}}}},
            {"type": ["number", "null"]},
            {"type": "integer"},
        ]
    )
} | {"edge_root": {"title": "edge_root", "type": "array", "items": {"type": "number"}}}


def _port(schema: dict[str, Any]) -> dict[str, Any]:
    try:
        types = parse_json_schema(schema, schema["title"])
    except ViewerSchemaError as exc:
        return {"ok": False, "error": str(exc)}
    return {"ok": True, "datatypes": {name: [_js_field(asdict(f)) for f in fields] for name, fields in types.items()}}


def _js_field(f: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {"name": f["name"], "type": f["type"]}
    for py, js in (("is_constant", "isConstant"), ("value", "value"), ("is_complex", "isComplex"), ("is_array", "isArray")):
        if f[py] not in (False, None):
            out[js] = f[py]
    if f["is_constant"]:
        out["value"] = f["value"]
    return out


def _sorted(fields: list[dict[str, Any]]) -> list[str]:
    return [json.dumps(f, sort_keys=True) for f in fields]


@pytest.fixture(scope="module")
def viewer_parse() -> dict[str, Any]:
    if node() is None:
        pytest.skip("node is not installed (the Debian package nodejs runs the viewer's parser)")
    why = missing_studio()
    if why:
        pytest.skip(why)
    schemas = {f"strict{t}": s for t, s in TOPICS.items()} | {f"viewer{t}": s for t, s in VIEWER_TOPICS.items()} | EDGE_CASES
    done = subprocess.run(
        [str(node()), str(SCRIPT), str(studio_base())],
        input=json.dumps(schemas), capture_output=True, text=True, timeout=120, check=False,
    )
    assert done.returncode == 0, done.stderr
    result: dict[str, Any] = json.loads(done.stdout)
    result["_schemas"] = schemas
    return result


@pytest.mark.parametrize("topic", list(VIEWER_TOPICS))
def test_the_viewer_reads_every_schema_the_station_writes(viewer_parse: dict[str, Any], topic: str) -> None:
    got = viewer_parse[f"viewer{topic}"]
    assert got["ok"], f"{topic}: Foxglove Studio 1.48 drops this topic: {got.get('error')}"


def test_the_viewer_refuses_the_strict_schemas_as_the_issue_saw(viewer_parse: dict[str, Any]) -> None:
    refused = {t for t in TOPICS if not viewer_parse[f"strict{t}"]["ok"]}
    assert len(refused) == 7 and "/loop" not in refused
    assert viewer_parse["strict/vehicle/measurement"]["error"] == 'Unsupported type ["number","null"] for depth_m'


def test_the_port_agrees_with_the_viewer_on_every_case(viewer_parse: dict[str, Any]) -> None:
    schemas = viewer_parse["_schemas"]
    for name, schema in schemas.items():
        theirs, ours = viewer_parse[name], _port(schema)
        assert ours["ok"] == theirs["ok"], f"{name}: viewer {theirs}, port {ours}"
        if theirs["ok"]:
            assert set(ours["datatypes"]) == set(theirs["datatypes"]), name
            for type_name, definitions in theirs["datatypes"].items():
                assert _sorted(ours["datatypes"][type_name]) == _sorted(definitions["definitions"]), f"{name} {type_name}"
        elif "Cannot" not in theirs["error"]:
            assert ours["error"] == theirs["error"], name
        else:  # JavaScript's own TypeError text: the port names the same failure
            assert theirs["error"].split(" (")[0] in ours["error"] or theirs["error"] in ours["error"], (name, theirs, ours)
