"""JSON Schemas (draft 2020-12) of every run-log topic: the contract between the loop that
builds the message dicts and the review tools that read them.

Each topic's message is a flat-ish dict of SI values with the unit in the field name. Every
field is typed and required, and no other field is allowed. A float that may be unknown
(a sensor not yet heard, an age of a signal never seen, a NaN anywhere in the tick) is
typed ``["number", "null"]``: the writer turns NaN and infinity into ``null``. Loop timing
is always known and typed ``number``. ``/tf``, ``/events`` and ``/vehicle/model`` use the
official Foxglove schemas (foxglove.FrameTransform, foxglove.Log, foxglove.SceneUpdate;
vendored in ``foxglove_schemas/``, MIT).

``TOPICS`` maps topic -> strict schema; :func:`validate` checks a message against its topic.
What goes into an MCAP file or over a live WebSocket is the viewer-safe form of the same
schema (``VIEWER_TOPICS``, built by :func:`station.logging.viewer_schema.viewer_schema`):
Foxglove-family viewers refuse a type array, so a nullable number is written
``"type": "number", "nullable": true`` there, and every object has ``properties``.
``CHANNELS`` lists the channels with both forms, for every writer (the run log, the live
server) to take from this one place.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

import jsonschema

from station.logging.viewer_schema import viewer_schema

DRAFT = "https://json-schema.org/draft/2020-12/schema"
TF_TOPIC = "/tf"
EVENTS_TOPIC = "/events"
MODEL_TOPIC = "/vehicle/model"

NUMBER_OR_NULL: dict[str, Any] = {"type": ["number", "null"]}
NUMBER: dict[str, Any] = {"type": "number"}
INTEGER: dict[str, Any] = {"type": "integer"}
COUNT: dict[str, Any] = {"type": "integer", "minimum": 0}
BOOLEAN: dict[str, Any] = {"type": "boolean"}
STRING: dict[str, Any] = {"type": "string"}

SAFETY_STATES = ("DISARMED", "ARMED", "HOLD", "MISSION", "MANUAL", "FAILSAFE", "ESTOP")
REFERENCE_SOURCES = ("mission", "setpoint", "hold", "manual")
HEAVE_SOURCES = ("dvl", "depth")
AXES = ("surge", "sway", "heave", "yaw")
REFERENCE_AXES = ("north", "east", "depth", "heading")
WRENCH = ("X", "Y", "Z", "K", "M", "N")


def _object(properties: dict[str, dict[str, Any]], title: str | None = None) -> dict[str, Any]:
    """A closed object: every property required, nothing else allowed."""
    schema: dict[str, Any] = {
        "type": "object",
        "properties": properties,
        "required": list(properties),
        "additionalProperties": False,
    }
    return {"title": title, **schema} if title else schema


def _topic(title: str, description: str, properties: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return {"$schema": DRAFT, "description": description, **_object(properties, title)}


def _enum(values: tuple[str, ...]) -> dict[str, Any]:
    return {"type": "string", "enum": list(values)}


MEASUREMENT = _topic(
    "rov_station.Measurement",
    "What the driver last received from the vehicle; ages in seconds at the tick (null: never seen; "
    "attitude_age_s covers heading and yaw rate, heading_age_s is the heading's own as received, "
    "the sensor checks judge it on that arrival); "
    "each signal's sample time (s, on the sender's own clock, untrusted: the sensor checks' rate limits "
    "run on it, station/sensor_checks.py) as the driver read it (null: the sender stamps none).",
    {
        "depth_m": NUMBER_OR_NULL,
        "heading_rad": NUMBER_OR_NULL,
        "roll_rad": NUMBER_OR_NULL,
        "pitch_rad": NUMBER_OR_NULL,
        "yaw_rate_rad_s": NUMBER_OR_NULL,
        "dvl_u_m_s": NUMBER_OR_NULL,
        "dvl_v_m_s": NUMBER_OR_NULL,
        "dvl_w_m_s": NUMBER_OR_NULL,
        "dvl_valid": BOOLEAN,
        "altitude_m": NUMBER_OR_NULL,
        "depth_age_s": NUMBER_OR_NULL,
        "attitude_age_s": NUMBER_OR_NULL,
        "heading_age_s": NUMBER_OR_NULL,
        "dvl_age_s": NUMBER_OR_NULL,
        "depth_sample_s": NUMBER_OR_NULL,
        "attitude_sample_s": NUMBER_OR_NULL,
        "dvl_sample_s": NUMBER_OR_NULL,
        "armed": BOOLEAN,
        "mode": STRING,
    },
)

STATE = _topic(
    "rov_station.State",
    "Estimator output: NED position (m), heading, FRD body velocity (m/s, rad/s), stale flags.",
    {
        "north_m": NUMBER_OR_NULL,
        "east_m": NUMBER_OR_NULL,
        "depth_m": NUMBER_OR_NULL,
        "heading_rad": NUMBER_OR_NULL,
        "heading_deg": NUMBER_OR_NULL,
        "u_m_s": NUMBER_OR_NULL,
        "v_m_s": NUMBER_OR_NULL,
        "w_m_s": NUMBER_OR_NULL,
        "r_rad_s": NUMBER_OR_NULL,
        "depth_stale": BOOLEAN,
        "heading_stale": BOOLEAN,
        "dvl_stale": BOOLEAN,
        "heave_source": _enum(HEAVE_SOURCES),
    },
)

# Counters the shipped drivers report (sim: writes, samples; MAVLink link and driver;
# SocketCAN store and driver). Named here so that the viewers offer them as fields (their
# schema reader only knows listed properties); any other counter a driver adds is still
# logged and valid (additionalProperties) and shows in the Raw Messages panel.
HEALTH_COUNTERS = (
    "writes",
    "samples",
    "rx_datagrams",
    "rx_frames",
    "rx_dropped",
    "rx_other_system",
    "rx_out_of_range",
    "rx_bad_crc",
    "rx_truncated",
    "rx_unknown_id",
    "rx_bad_prefix",
    "rx_bad_header",
    "rx_bad_signature",
    "rx_unsigned",
    "rx_foreign_datagrams",
    "rx_socket_errors",
    "rx_total",
    "rx_bus_exceptions",
    "tx_frames",
    "tx_errors",
    "tx_no_peer",
    "tx_socket_errors",
    "events_dropped",
    "rate_rerequests",
    "vehicle_address_changes",
)

HEALTH = _topic(
    "rov_station.Health",
    "Link and vehicle health as the driver sees it; counters only ever increase.",
    {
        "ok": BOOLEAN,
        "link_age_s": NUMBER_OR_NULL,
        "faults": {"type": "array", "items": STRING},
        "battery_v": NUMBER_OR_NULL,
        "latency_s": NUMBER_OR_NULL,
        "counters": {
            "type": "object",
            "properties": {name: COUNT for name in HEALTH_COUNTERS},
            "additionalProperties": COUNT,
        },
    },
)

_REFERENCE_AXIS = _object({"x_d": NUMBER_OR_NULL, "dx_d": NUMBER_OR_NULL, "ddx_d": NUMBER_OR_NULL})
REFERENCE = _topic(
    "rov_station.Reference",
    "Desired position, velocity, acceleration per earth axis (m, m/s, m/s^2; heading rad, rad/s, rad/s^2).",
    {
        "source": _enum(REFERENCE_SOURCES),
        **{axis: _REFERENCE_AXIS for axis in REFERENCE_AXES},
        "heading_deg_d": NUMBER_OR_NULL,
    },
)

_AXIS_OUTPUT = _object({k: NUMBER_OR_NULL for k in ("e1", "e2", "s", "k", "u", "F")})
AXES_SCHEMA = _topic(
    "rov_station.AxisOutputs",
    "Per axis: errors e1 (m | rad), e2 (m/s | rad/s), sliding variable s, gain k, "
    "acceleration command u, force F (N | N m).",
    {"controller": STRING, **{axis: _AXIS_OUTPUT for axis in AXES}},
)

_WRENCH = _object({k: NUMBER_OR_NULL for k in WRENCH})
WRENCH_SCHEMA = _topic(
    "rov_station.Wrench",
    "Body wrench [X, Y, Z] N and [K, M, N] N m asked of the allocator and achieved by it; "
    "scale is the factor saturation applied (1 = none).",
    {"requested": _WRENCH, "achieved": _WRENCH, "scale": NUMBER_OR_NULL},
)

_THRUSTER = _object(
    {
        "name": STRING,
        "thrust_n": NUMBER_OR_NULL,
        "command": NUMBER_OR_NULL,
        "pwm_us": INTEGER,
        "saturated": BOOLEAN,
    }
)
THRUSTERS = _topic(
    "rov_station.Thrusters",
    "Per thruster in vehicle-file order: thrust (N), normalised command [-1, 1], PWM (us).",
    {"thrusters": {"type": "array", "items": _THRUSTER}, "any_saturated": BOOLEAN},
)

LOOP = _topic(
    "rov_station.LoopTiming",
    "Timing of one tick, seconds on the station clock.",
    {
        "tick": COUNT,
        "planned_s": NUMBER,
        "start_s": NUMBER,
        "compute_s": NUMBER,
        "lateness_s": NUMBER,
        "overrun": BOOLEAN,
        "overruns": COUNT,
        "period_s": NUMBER,
        "dropped_log_messages": COUNT,
    },
)

SAFETY = _topic(
    "rov_station.Safety",
    "Safety state machine; state_code is the state as an integer for plotting.",
    {
        "state": _enum(SAFETY_STATES),
        "state_code": COUNT,
        "armed": BOOLEAN,
        "cause": STRING,
        "failsafe_action": STRING,
    },
)


def _vendored(name: str) -> dict[str, Any]:
    text = resources.files("station.logging.foxglove_schemas").joinpath(name).read_text("utf-8")
    schema: dict[str, Any] = json.loads(text)
    return schema


FRAME_TRANSFORM_SCHEMA = _vendored("FrameTransform.json")
LOG_SCHEMA = _vendored("Log.json")
SCENE_UPDATE_SCHEMA = _vendored("SceneUpdate.json")

TOPICS: dict[str, dict[str, Any]] = {
    "/vehicle/measurement": MEASUREMENT,
    "/vehicle/state": STATE,
    "/vehicle/health": HEALTH,
    "/control/reference": REFERENCE,
    "/control/axes": AXES_SCHEMA,
    "/control/wrench": WRENCH_SCHEMA,
    "/thrusters": THRUSTERS,
    "/loop": LOOP,
    "/safety": SAFETY,
    MODEL_TOPIC: SCENE_UPDATE_SCHEMA,
    EVENTS_TOPIC: LOG_SCHEMA,
    TF_TOPIC: FRAME_TRANSFORM_SCHEMA,
}


VIEWER_TOPICS: dict[str, dict[str, Any]] = {topic: viewer_schema(schema) for topic, schema in TOPICS.items()}


@dataclass(frozen=True, slots=True)
class ChannelSpec:
    """One channel of the log and the live view: topic, strict schema, viewer-safe schema.

    ``encoding`` is the message encoding ("json"); ``schema_name`` is the schema's title.
    """

    topic: str
    schema: dict[str, Any]
    viewer_schema: dict[str, Any]

    @property
    def schema_name(self) -> str:
        return str(self.schema["title"])

    @property
    def encoding(self) -> str:
        return "json"

    def schema_bytes(self) -> bytes:
        """The viewer-safe schema as compact UTF-8 JSON (what a Schema record holds)."""
        return json.dumps(self.viewer_schema, separators=(",", ":")).encode("utf-8")


CHANNELS: tuple[ChannelSpec, ...] = tuple(
    ChannelSpec(topic, TOPICS[topic], VIEWER_TOPICS[topic]) for topic in TOPICS
)


@cache
def _validator(topic: str) -> jsonschema.Draft202012Validator:
    try:
        schema = TOPICS[topic]
    except KeyError:
        raise ValueError(f"topic {topic!r}: expected one of {', '.join(TOPICS)}") from None
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def errors(topic: str, message: Any) -> list[str]:
    """Every way ``message`` breaks the schema of ``topic``, one line each (empty if none)."""
    found = sorted(_validator(topic).iter_errors(message), key=lambda e: e.json_path)
    return [f"{topic}: {e.json_path}: {e.message}" for e in found]


def validate(topic: str, message: Any) -> None:
    """Raise ValueError naming the topic, field and problem if ``message`` breaks its schema."""
    problems = errors(topic, message)
    if problems:
        raise ValueError("\n".join(problems))
