"""What Foxglove-family viewers make of a channel's JSON Schema, and the form they can read.

Foxglove Studio 1.x, the current Foxglove app and Lichtblick all read a JSON channel's
schema with ``parseJsonSchema`` (their ``mcap-support`` package, MPL-2.0): it turns the
schema into message definitions (the fields the Plot panel's path picker and the 3D panel
know), and a topic whose schema it rejects is dropped whole ("Unsupported type
["number","null"] for depth_m", then "Received message on channel N without prior channel
info" for every message). Its rules:

- every object (the root, nested, array items) has ``"type": "object"`` and a
  ``properties`` object (``Object.entries(undefined)`` throws "Cannot convert undefined or
  null to object");
- every property has ``oneOf`` of numeric ``const`` alternatives, or one string ``type``
  out of boolean, string (no ``contentEncoding`` but base64), number, integer, object,
  array; a type array, "null" or a missing type is refused;
- an array's ``items`` is one schema whose ``type`` is boolean, string, number, integer or
  object (no nested arrays, no ``contentEncoding``).

:func:`parse_json_schema` is a line-by-line port of that function (the version shipped in
``@foxglove/studio-base`` 1.48.0 and, unchanged, in Lichtblick); it raises
:class:`ViewerSchemaError` with the viewer's own message where the viewer would throw.
:func:`viewer_schema` turns the station's strict schemas into the form the viewers read:
the data stay as they are (an unknown value is still ``null``), the schema says
``"type": "number"`` with ``"nullable": true`` beside it (an annotation the viewers and
JSON-Schema validators ignore; the strict schema stays the project's contract).
"""

from __future__ import annotations

import copy
import json
from dataclasses import dataclass
from typing import Any

VIEWER_COMMENT = (
    "Viewer-safe form of the station's schema (one string type per field, properties on every "
    "object): a field marked nullable may be null in the data (unknown / NaN)."
)


class ViewerSchemaError(ValueError):
    """A schema that Foxglove's ``parseJsonSchema`` would throw on (the viewer drops the topic)."""


@dataclass(frozen=True, slots=True)
class Field:
    """One message-definition field as the viewer builds it (``MessageDefinitionField``)."""

    name: str
    type: str
    is_array: bool = False
    is_complex: bool = False
    is_constant: bool = False
    value: Any = None


def _js(value: Any) -> str:
    """``JSON.stringify`` of a value as the viewer's error messages print it."""
    if value is _UNDEFINED:
        return "undefined"
    return json.dumps(value, separators=(",", ":"))


_UNDEFINED = object()


def _get(obj: Any, key: str) -> Any:
    """``obj[key]`` with JavaScript's reading of a missing key (undefined) and of a non-object."""
    if obj is None or obj is _UNDEFINED:
        raise ViewerSchemaError(f"Cannot read properties of {_js(obj)} (reading '{key}')")
    if isinstance(obj, dict):
        return obj.get(key, _UNDEFINED)
    return _UNDEFINED


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def parse_json_schema(root: dict[str, Any], root_type_name: str) -> dict[str, tuple[Field, ...]]:
    """The viewer's datatypes of ``root``: type name -> fields. Raises ViewerSchemaError."""
    datatypes: dict[str, tuple[Field, ...]] = {}

    def add_fields(schema: Any, type_name: str, key_path: list[str]) -> None:
        fields: list[Field] = []
        if _get(schema, "type") != "object":
            raise ViewerSchemaError(
                f'Expected "type": "object" for schema {type_name}, got {_js(_get(schema, "type"))}'
            )
        properties = _get(schema, "properties")
        if properties is None or properties is _UNDEFINED:
            raise ViewerSchemaError(f"{type_name}: Cannot convert undefined or null to object (no properties)")
        entries = properties.items() if isinstance(properties, dict) else []
        for field_name, field_schema in entries:
            where = ".".join([*key_path, field_name])
            one_of = _get(field_schema, "oneOf")
            if isinstance(one_of, list):
                if all(_is_number(_get(alt, "const")) for alt in one_of):
                    for alt in one_of:
                        title = _get(alt, "title")
                        fields.append(
                            Field(None if title is _UNDEFINED else title, "uint32", is_constant=True, value=alt["const"])  # type: ignore[arg-type]
                        )
                    fields.append(Field(field_name, "uint32"))
                    continue
                raise ViewerSchemaError(f"Unsupported type for {where}: oneOf alternatives must have number values")
            kind = _get(field_schema, "type")
            if kind == "boolean":
                fields.append(Field(field_name, "bool"))
            elif kind == "string":
                encoding = _get(field_schema, "contentEncoding")
                if encoding is _UNDEFINED:
                    fields.append(Field(field_name, "string"))
                elif encoding == "base64":
                    fields.append(Field(field_name, "uint8", is_array=True))
                else:
                    raise ViewerSchemaError(f"Unsupported contentEncoding {_js(encoding)} in {where}")
            elif kind in ("number", "integer"):
                fields.append(Field(field_name, "float64"))
            elif kind == "object":
                nested = f"{type_name}.{field_name}"
                add_fields(field_schema, nested, [*key_path, field_name])
                fields.append(Field(field_name, nested, is_complex=True))
            elif kind == "array":
                items = _get(field_schema, "items")
                item_kind = _get(items, "type")
                if item_kind == "boolean":
                    fields.append(Field(field_name, "bool", is_array=True))
                elif item_kind == "string":
                    encoding = _get(items, "contentEncoding")
                    if encoding is not None and encoding is not _UNDEFINED:
                        raise ViewerSchemaError(f"Unsupported contentEncoding {_js(encoding)} for array item {where}")
                    fields.append(Field(field_name, "string", is_array=True))
                elif item_kind in ("number", "integer"):
                    fields.append(Field(field_name, "float64", is_array=True))
                elif item_kind == "object":
                    nested = f"{type_name}.{field_name}"
                    add_fields(items, nested, [*key_path, field_name])
                    fields.append(Field(field_name, nested, is_array=True, is_complex=True))
                else:
                    raise ViewerSchemaError(f"Unsupported type {_js(item_kind)} for array item {where}")
            else:
                raise ViewerSchemaError(f"Unsupported type {_js(kind)} for {where}")
        datatypes[type_name] = tuple(fields)

    add_fields(root, root_type_name, [])
    return datatypes


def viewer_schema(schema: dict[str, Any]) -> dict[str, Any]:
    """The viewer-safe form of ``schema`` (a new dict; ``schema`` is not changed).

    A ``type`` list with one type besides "null" becomes that type plus ``"nullable":
    true``; an object without ``properties`` gets an empty one. Raises ViewerSchemaError
    when the result still breaks the viewers' rules (e.g. a field that may be a number or
    a string), naming the field.
    """
    out = copy.deepcopy(schema)
    _make_safe(out)
    if isinstance(out.get("title"), str) and out.get("$comment") is None:
        out["$comment"] = VIEWER_COMMENT
    parse_json_schema(out, str(out.get("title", "schema")))
    return out


def _make_safe(node: Any) -> None:
    if not isinstance(node, dict):
        return
    kind = node.get("type")
    if isinstance(kind, list):
        others = [t for t in kind if t != "null"]
        if len(others) != 1:
            raise ViewerSchemaError(f"type {_js(kind)}: the viewers take one type per field, not a union")
        node["type"] = others[0]
        if "null" in kind:
            node["nullable"] = True
    if node.get("type") == "object" and not isinstance(node.get("properties"), dict):
        node["properties"] = {}
    for sub in (node.get("properties") or {}).values():
        _make_safe(sub)
    _make_safe(node.get("items"))
