"""The live server over its real protocol, from Python's ``websockets`` client, against
``rov-station sim --realtime --live`` in a subprocess on 127.0.0.1."""

import asyncio
import json
import math
import re
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from station.config.controller import load_controller
from station.live.params import parse_address, request_for, values
from station.logging.schemas import VIEWER_TOPICS

websockets = pytest.importorskip("websockets", reason="the websockets client is in the [test] extra")
EXE = shutil.which("rov-station") or str(Path(sys.executable).parent / "rov-station")
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]


def start_sim(tmp_path, *extra):
    """The simulator in real time with --live on a free port; returns (process, port)."""
    proc = subprocess.Popen(
        [EXE, "sim", "--realtime", "--live", "127.0.0.1:0", "--mission", "depth_step", "--duration", "120",
         "--no-progress", "--out", str(tmp_path / "live.mcap"), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        found = re.search(r"live: ws://127\.0\.0\.1:(\d+)", line)
        if found:
            return proc, int(found.group(1))
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError(f"no live line: {proc.stderr.read()}")


class Client:
    """Just enough of the Foxglove WebSocket protocol (github.com/foxglove/ws-protocol docs/spec.md)."""

    def __init__(self, ws):
        self.ws = ws
        self.channels, self.services, self.statuses = {}, {}, []
        self.subs = {}  # subscription id -> topic
        self.latest = {}  # topic -> (log_time_ns, message)
        self.replies = {}  # call id -> bytes
        self.params = {}  # request id -> parameters

    async def pump(self, until, timeout_s=20.0):
        """Read frames until ``until()`` is true; fail at the deadline."""
        deadline = time.monotonic() + timeout_s
        while not until():
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError("condition not met in time")
            try:
                frame = await asyncio.wait_for(self.ws.recv(), timeout=left)
            except TimeoutError:
                continue
            self.handle(frame)

    def handle(self, frame):
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg["op"]
            if op == "advertise":
                self.channels.update({c["topic"]: c for c in msg["channels"]})
            elif op == "advertiseServices":
                self.services.update({s["name"]: s for s in msg["services"]})
            elif op == "status":
                self.statuses.append(msg["message"])
            elif op == "parameterValues" and "id" in msg:
                self.params[msg["id"]] = {p["name"]: p["value"] for p in msg["parameters"]}
            return
        if frame[0] == 0x01:
            sub, t = struct.unpack_from("<IQ", frame, 1)
            self.latest[self.subs[sub]] = (t, json.loads(frame[13:]))
        elif frame[0] == 0x03:
            _, call, enc_len = struct.unpack_from("<III", frame, 1)
            self.replies[call] = frame[13 + enc_len:]

    async def subscribe(self, *topics):
        subs = []
        for topic in topics:
            sid = len(self.subs) + 1
            self.subs[sid] = topic
            subs.append({"id": sid, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def call(self, name, payload=b"{}", call_id=None):
        call_id = call_id or len(self.replies) + 100
        enc = b"json"
        frame = struct.pack("<BIII", 0x02, self.services[name]["id"], call_id, len(enc)) + enc + payload
        await self.ws.send(frame)
        await self.pump(lambda: call_id in self.replies)
        return json.loads(self.replies[call_id])

    async def set_params(self, rid, **params):
        await self.ws.send(json.dumps({"op": "setParameters", "id": rid,
                                       "parameters": [{"name": k, "value": v} for k, v in params.items()]}))
        await self.pump(lambda: rid in self.params)
        return self.params[rid]


@pytest.mark.integration
def test_live_channels_parameters_and_services(tmp_path):
    proc, port = start_sim(tmp_path)

    async def session():
        async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS) as ws:
            assert ws.subprotocol == "foxglove.sdk.v1"
            c = Client(ws)
            await c.pump(lambda: c.channels and c.services)
            # the same channels and viewer-safe schemas as the run log
            for topic, schema in VIEWER_TOPICS.items():
                assert topic in c.channels, topic
                assert c.channels[topic]["encoding"] == "json"
                assert json.loads(c.channels[topic]["schema"]) == schema, topic
            assert {"/tf", "/events"} <= set(c.channels)
            assert set(c.services) >= {"arm", "disarm", "hold", "estop", "reset", "start_mission"}
            await c.subscribe("/vehicle/state", "/safety", "/thrusters")
            # NaN goes out as null (no depth sample yet in the first ticks); then a number
            await c.pump(lambda: "/vehicle/state" in c.latest and c.latest["/vehicle/state"][1]["depth_m"] is not None)
            assert math.isfinite(c.latest["/vehicle/state"][1]["depth_m"])

            await ws.send(json.dumps({"op": "getParameters", "parameterNames": [], "id": "all"}))
            await c.pump(lambda: "all" in c.params)
            names = set(c.params["all"])
            assert {"setpoint.depth_m", "setpoint.heading_deg", "setpoint.north_m", "setpoint.east_m", "mode",
                    "gains.heave.c", "gains.yaw.k_max"} <= names

            # a setpoint: applied at the next tick, the vehicle goes there
            got = await c.set_params("depth", **{"setpoint.depth_m": 0.6})
            assert got["setpoint.depth_m"] == pytest.approx(0.6)
            await c.pump(lambda: abs(c.latest["/vehicle/state"][1]["depth_m"] - 0.6) < 0.1, timeout_s=30)
            assert c.latest["/safety"][1]["state"] == "HOLD"

            # bad values: refused with the reason, the value left as it was
            got = await c.set_params("bad", **{"setpoint.depth_m": -3.0})
            assert got["setpoint.depth_m"] == pytest.approx(0.6)
            await c.pump(lambda: any("setpoint.depth_m" in s for s in c.statuses))
            assert any("refused: set setpoint.depth_m:" in s and "expected 0 to 300 m" in s for s in c.statuses)
            got = await c.set_params("gain", **{"gains.heave.c": -1.0})
            assert got["gains.heave.c"] > 0
            await c.pump(lambda: any("gains.heave.c" in s for s in c.statuses))
            assert any("heave.c" in s and "greater than 0" in s for s in c.statuses), c.statuses
            got = await c.set_params("gain2", **{"gains.heave.c": 0.7})
            assert got["gains.heave.c"] == pytest.approx(0.7)

            # services answer with the console's outcome
            bad = await c.call("start_mission", b'{"name": "../../etc/passwd"}')
            assert bad["status"] == "refused" and "shipped mission" in bad["text"]
            junk = await c.call("arm", b"\xff\xfe")
            assert junk["status"] == "refused" and "JSON" in junk["text"]
            stop = await c.call("estop")
            assert stop["ok"] and stop["line"].startswith("accepted: estop: ESTOP latched")
            await c.pump(lambda: c.latest["/safety"][1]["state"] == "ESTOP")
            estop_at = c.latest["/safety"][0]
            await c.pump(lambda: c.latest["/thrusters"][0] > estop_at)
            assert all(t["pwm_us"] == 1500 for t in c.latest["/thrusters"][1]["thrusters"])
            again = await c.call("arm")
            assert again["status"] == "refused" and "emergency stop is latched" in again["text"]

    try:
        asyncio.run(session())
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    from station.logging.reader import read_run

    events = [m["message"] for _, m in read_run(tmp_path / "live.mcap").messages["/events"]]
    assert any(e.startswith("live: accepted: set setpoint.depth_m:") for e in events), events
    assert any(e.startswith("live: refused: set gains.heave.c:") for e in events), events
    assert any(e.startswith("live: accepted: set gains.heave.c:") for e in events), events
    assert any(e.startswith("live: accepted: estop:") for e in events), events


def test_parameters_validate_like_config_files():
    fsmc = load_controller("fsmc")
    assert request_for("setpoint.depth_m", 1.5, fsmc).targets == (None, None, 1.5, None)
    assert request_for("setpoint.heading_deg", 90, fsmc).targets[3] == pytest.approx(math.pi / 2)
    req = request_for("gains.heave.c", 0.9, fsmc)
    assert req.kind == "controller" and req.value.heave.c == 0.9 and fsmc.heave.c != 0.9
    for name, value, fragment in [
        ("setpoint.depth_m", "deep", "expected a number"),
        ("setpoint.north_m", 1e9, "expected within"),
        ("setpoint.east_m", math.nan, "finite"),
        ("gains.heave.c", -1.0, "greater than 0"),
        ("gains.heave.k_max", 0.01, "k_max >= k_min"),
        ("gains.pitch.c", 1.0, "unknown gain"),
        ("mode", "TURBO", "expected one of ARMED, DISARMED, HOLD"),
        ("speed", 1.0, "unknown parameter"),
    ]:
        with pytest.raises(ValueError, match=re.escape(fragment)):
            request_for(name, value, fsmc)
    now = values([1.0, 2.0, 3.0, 3 * math.pi], fsmc, "HOLD")
    assert now["setpoint.heading_deg"] == pytest.approx(180.0) and now["mode"] == "HOLD"
    assert now["gains.surge.c"] == fsmc.surge.c


@pytest.mark.parametrize("text,expected", [("8765", ("127.0.0.1", 8765)), ("0.0.0.0:9000", ("0.0.0.0", 9000)),
                                           ("localhost:0", ("localhost", 0))])
def test_live_address(text, expected):
    assert parse_address(text) == expected


@pytest.mark.parametrize("text", ["", "x", ":80", "1:99999", "host:"])
def test_bad_live_address_is_refused(text):
    with pytest.raises(ValueError, match="--live"):
        parse_address(text)


def test_bad_live_option_exits_2():
    out = subprocess.run([EXE, "sim", "--live", "nope:x", "--duration", "1", "--no-progress"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--live 'nope:x'" in out.stderr


def test_the_shipped_live_layout_is_generated_and_names_real_services():
    from station.live.layout import FILE_NAME, live_layout, render
    from station.live.server import SERVICE_KINDS
    from station.paths import config_dir

    shipped = config_dir() / "foxglove" / FILE_NAME
    assert shipped.read_text(encoding="utf-8") == render(), "regenerate: python -m station.live.layout"
    configs = live_layout()["configById"]
    assert "Parameters!live" in configs
    buttons = {k: v for k, v in configs.items() if k.startswith("ServiceCall!")}
    assert {v["serviceName"] for v in buttons.values()} <= set(SERVICE_KINDS) | {"start_mission"}
    assert {"estop", "arm", "disarm", "hold", "reset", "start_mission"} <= {v["serviceName"] for v in buttons.values()}

    def keys(node):
        return [node] if isinstance(node, str) else keys(node["first"]) + keys(node["second"])

    placed = keys(live_layout()["layout"])
    for key in ("Parameters!live", *buttons):
        assert key in placed, key
