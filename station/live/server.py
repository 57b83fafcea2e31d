"""The vehicle live in Foxglove: a Foxglove WebSocket server (foxglove-sdk) beside the run log.

:class:`LiveSink` is the run log's mirror (station/logging/writer.py): every channel the log
has, with the same viewer-safe JSON schema, on the server's own ``foxglove.Context``, and
every message the log writes, already encoded, from the log's writer thread (so a live
client never costs the tick anything). :class:`LiveServer` serves it with

- parameters (station/live/params.py): the setpoints, the controller gains per axis and the
  mode; a set is validated like a config file, applied at the next tick through the one
  command path (source ``live``), logged as an event, and refused with the reason (a
  status message to the clients, the value left as it was);
- services ``arm``, ``disarm``, ``hold``, ``estop``, ``reset``, ``clear``, ``take_control``,
  ``release_control``, ``start_mission`` ({"name": "pool_box"}): each answers with the
  outcome the console prints, as JSON {"ok", "status", "text", "line"}.

Clients must offer the subprotocol ``foxglove.sdk.v1`` (foxglove-sdk 0.30 refuses the older
``foxglove.websocket.v1`` alone). Bytes from clients are untrusted: every payload is parsed
and checked before anything reaches the loop.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from typing import Any

import foxglove
from foxglove.websocket import (
    Capability,
    Client,
    MessageSchema,
    Parameter,
    ParameterType,
    ServerListener,
    Service,
    ServiceSchema,
    StatusLevel,
)

from station.config.mission import load_mission
from station.live.params import MISSION_NAME, request_for, values
from station.operator.commands import Outcome, Request, Ticket

SERVICE_KINDS = {
    "arm": "arm", "disarm": "disarm", "hold": "hold", "estop": "estop", "reset": "reset_estop",
    "clear": "clear_failsafe", "take_control": "take", "release_control": "release",
}
EMPTY_REQUEST = {"title": "rov_station.Empty", "type": "object", "properties": {}}
MISSION_REQUEST = {
    "title": "rov_station.StartMission", "type": "object",
    "properties": {"name": {"type": "string", "description": "a shipped mission: pool_box, depth_step, ..."}},
    "required": ["name"],
}
OUTCOME_RESPONSE = {
    "title": "rov_station.Outcome", "type": "object",
    "properties": {
        "ok": {"type": "boolean"}, "status": {"type": "string"}, "text": {"type": "string"},
        "line": {"type": "string"},
    },
}
MAX_PAYLOAD = 4096  # bytes of a service request we are willing to parse


class LiveSink:
    """The run log's mirror: the same channels and messages on a private foxglove Context."""

    def __init__(self) -> None:
        self.context = foxglove.Context()
        self._channels: list[foxglove.Channel] = []

    def add_channel(self, topic: str, schema: dict[str, Any]) -> int:
        data = json.dumps(schema, separators=(",", ":")).encode("utf-8")
        fx_schema = foxglove.Schema(name=schema["title"], encoding="jsonschema", data=data)
        self._channels.append(
            foxglove.Channel(topic, schema=fx_schema, message_encoding="json", context=self.context)
        )
        return len(self._channels) - 1

    def write(self, channel: int, log_time_ns: int, data: bytes) -> None:
        self._channels[channel].log(data, log_time=log_time_ns)

    @property
    def topics(self) -> list[str]:
        return [c.topic() for c in self._channels]


def _schema(spec: dict[str, Any]) -> MessageSchema:
    return MessageSchema(
        encoding="json",
        schema=foxglove.Schema(name=spec["title"], encoding="jsonschema", data=json.dumps(spec).encode()),
    )


def outcome_json(ticket: Ticket | None, outcome: Outcome | None, label: str) -> bytes:
    if outcome is None:
        body = {"ok": False, "status": "pending", "text": "no outcome yet; see /events", "line": f"pending: {label}"}
    else:
        line = ticket.line() if ticket is not None else f"{outcome.status}: {label}: {outcome.text}"
        body = {"ok": outcome.ok, "status": outcome.status, "text": outcome.text, "line": line}
    return json.dumps(body).encode("utf-8")


class LiveServer:
    """Serve ``sink`` and the loop's parameters and services on ``host:port``.

    loop: the ControlLoop (submit, shaper, supervisor, controller_config).
    build_controller: ControllerConfig -> Controller (station.control.make_controller on the
    vehicle's nominal model), run on the server's thread, never the tick's.
    wait_s: how long a parameter set or a service call waits for the loop's outcome.
    """

    def __init__(self, sink: LiveSink, loop: Any, build_controller: Callable[[Any], Any], *,
                 host: str = "127.0.0.1", port: int = 8765, wait_s: float = 15.0) -> None:
        self.sink, self.loop, self.build_controller = sink, loop, build_controller
        self.wait_s = wait_s
        self._lock = threading.Lock()  # one parameter set at a time (they read-modify-write the gains)
        services = [self._service(name) for name in (*SERVICE_KINDS, "start_mission")]
        self.server = foxglove.start_server(
            name="rov-station", host=host, port=port,
            capabilities=[Capability.Parameters, Capability.Services],
            server_listener=_Listener(self), supported_encodings=["json"], services=services,
            context=sink.context,
        )

    @property
    def port(self) -> int:
        return int(self.server.port)

    def app_url(self) -> str:
        return str(self.server.app_url())

    def stop(self) -> None:
        self.server.stop()

    # -- parameters ----------------------------------------------------------------------
    def current(self) -> dict[str, Any]:
        loop = self.loop
        return values(list(loop.shaper.target), loop.controller_config, loop.supervisor.state.name)

    def parameters(self, names: list[str] | None = None) -> list[Parameter]:
        now = self.current()
        wanted = [n for n in (names or list(now)) if n in now]
        return [_parameter(name, now[name]) for name in wanted]

    def set_parameters(self, parameters: list[Parameter]) -> list[Parameter]:
        names = []
        with self._lock:
            for p in parameters:
                names.append(p.name)
                self.set_one(p.name, p.get_value())
        return self.parameters(None)

    def set_one(self, name: str, value: Any) -> Outcome:
        """Validate, submit, wait for the outcome; a refusal goes to the clients as a status."""
        try:
            req = request_for(name, value, self.loop.controller_config)
            if req.kind == "controller":
                req = Request("controller", source="live", name=name, value=(req.value, self.build_controller(req.value)))
        except ValueError as exc:  # logged and answered by the loop like any other refusal
            req = Request("invalid", source="live", name=f"set {name}", value=str(exc))
        ticket = self.loop.submit(req)
        got = ticket.wait(self.wait_s)
        if got is None:
            self._status(f"pending: set {name}: no outcome within {self.wait_s:g} s", StatusLevel.Warning)
            return Outcome("refused", "no outcome in time")
        if not got.ok:
            self._status(ticket.line(), StatusLevel.Error)
        return got

    def _status(self, text: str, level: StatusLevel) -> None:
        self.server.publish_status(text, level)

    # -- services ------------------------------------------------------------------------
    def _service(self, name: str) -> Service:
        request = MISSION_REQUEST if name == "start_mission" else EMPTY_REQUEST
        schema = ServiceSchema(f"rov_station.{name}", request=_schema(request), response=_schema(OUTCOME_RESPONSE))
        return Service(name, schema=schema, handler=lambda call: self.call(name, call.payload))

    def call(self, name: str, payload: bytes) -> bytes:
        """One service call -> the outcome JSON (never raises: bad bytes are a refusal)."""
        try:
            req = self._service_request(name, payload)
        except ValueError as exc:  # logged and answered by the loop like any other refusal
            req = Request("invalid", source="live", name=name, value=str(exc))
        ticket = self.loop.submit(req)
        return outcome_json(ticket, ticket.wait(self.wait_s), req.label)

    @staticmethod
    def _service_request(name: str, payload: bytes) -> Request:
        body: Any = {}
        if payload:
            if len(payload) > MAX_PAYLOAD:
                raise ValueError(f"request of {len(payload)} bytes: expected at most {MAX_PAYLOAD}")
            try:
                body = json.loads(payload.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise ValueError(f"request: expected a JSON object ({exc})") from None
            if not isinstance(body, dict):
                raise ValueError(f"request: expected a JSON object, got {type(body).__name__}")
        if name == "start_mission":
            mission = body.get("name")
            if not isinstance(mission, str) or not MISSION_NAME.match(mission):
                raise ValueError(f"name = {mission!r}: expected the name of a shipped mission (letters, digits, _ or -)")
            try:
                loaded = load_mission(mission)
            except Exception as exc:
                raise ValueError(str(exc).splitlines()[0]) from None
            return Request("mission", mission=loaded, source="live")
        return Request(SERVICE_KINDS[name], source="live")


def _parameter(name: str, value: Any) -> Parameter:
    if isinstance(value, float):
        return Parameter(name, value=value, type=ParameterType.Float64)
    return Parameter(name, value=value)


class _Listener(ServerListener):
    """foxglove-sdk ServerListener: parameters (runs on the SDK's threads)."""

    def __init__(self, live: LiveServer) -> None:
        self.live = live

    def on_get_parameters(self, client: Client, param_names: list[str], request_id: str | None = None) -> list[Parameter]:
        return self.live.parameters(list(param_names) or None)

    def on_set_parameters(self, client: Client, parameters: list[Parameter], request_id: str | None = None) -> list[Parameter]:
        return self.live.set_parameters(list(parameters))


def serve(sink: LiveSink, station: Any, host: str, port: int) -> LiveServer:
    """The live server for a built station (gains rebuild the controller on the vehicle's
    nominal model, as runtime.build_station does)."""
    from station.control import make_controller, nominal_model

    model = nominal_model(station.resolved.vehicle.to_params())
    return LiveServer(sink, station.loop, lambda config: make_controller(config, model), host=host, port=port)
