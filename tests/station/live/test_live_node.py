"""The live server from a Foxglove WebSocket client this project did not write: the
``@foxglove/ws-protocol`` npm package's ``FoxgloveClient`` under node, against
``rov-station sim --realtime --live``.

``.ci/run`` installs the package (and ``ws``) at install time into
``$ROV_STATION_WS_CLIENT_DIR`` (default ``~/.cache/rov-station/ws-client``, outside the
repo); nothing is downloaded at test time, and without node or the package the test skips
saying which is missing.
"""

import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

from station.logging.schemas import VIEWER_TOPICS

from .test_live_server import start_sim

WS_PROTOCOL_VERSION = "0.8.0"
SCRIPT = Path(__file__).with_name("foxglove_client.mjs")


def client_dir() -> Path:
    return Path(os.environ.get("ROV_STATION_WS_CLIENT_DIR", Path.home() / ".cache" / "rov-station" / "ws-client"))


def missing() -> str | None:
    if shutil.which("node") is None:
        return "node is not installed (.ci/run installs nodejs and npm from Debian)"
    pkg = client_dir() / "node_modules" / "@foxglove" / "ws-protocol" / "package.json"
    if not pkg.is_file() or not (client_dir() / "node_modules" / "ws").is_dir():
        return (f"@foxglove/ws-protocol@{WS_PROTOCOL_VERSION} and ws are not installed in {client_dir()} "
                "(.ci/run installs them with npm; set ROV_STATION_WS_CLIENT_DIR to use another folder)")
    return None


@pytest.mark.integration
@pytest.mark.skipif(missing() is not None, reason=str(missing()))
def test_foxglove_ws_protocol_client_drives_the_live_sim(tmp_path):
    proc, port = start_sim(tmp_path)
    try:
        out = subprocess.run(["node", str(SCRIPT), f"ws://127.0.0.1:{port}"], capture_output=True, text=True,
                             timeout=90, env={**os.environ, "ROV_WS_CLIENT_DIR": str(client_dir())})
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=30)
    steps = {}
    for line in out.stdout.splitlines():
        item = json.loads(line)
        assert "error" not in item, (item, out.stderr)
        steps[item["step"]] = item
    assert out.returncode == 0, (out.stdout, out.stderr)

    assert steps["connected"]["subprotocol"] == "foxglove.sdk.v1"
    assert set(VIEWER_TOPICS) <= set(steps["connected"]["topics"])
    assert {"arm", "disarm", "hold", "estop", "reset", "start_mission"} <= set(steps["connected"]["services"])
    assert steps["state"]["schema"] == VIEWER_TOPICS["/vehicle/state"]["title"]
    assert {"setpoint.depth_m", "setpoint.heading_deg", "setpoint.north_m", "setpoint.east_m", "mode",
            "gains.heave.c"} <= set(steps["parameters"]["names"])
    # set: echoed at once, and the vehicle went there (in HOLD: a setpoint ends the mission)
    assert steps["setpoint"]["echoed"] == pytest.approx(0.8)
    assert abs(steps["setpoint"]["depth_m"] - 0.8) < 0.1 and steps["setpoint"]["state"] == "HOLD"
    # a bad value: refused with the reason, the value kept
    assert steps["refusal"]["echoed"] == pytest.approx(0.8)
    assert "refused: set setpoint.depth_m:" in steps["refusal"]["status"]
    assert "expected 0 to 300 m" in steps["refusal"]["status"]
    # e-stop: the console's outcome, neutral on the next /thrusters, latched
    assert steps["estop"]["reply"]["ok"] and steps["estop"]["reply"]["line"].startswith("accepted: estop")
    assert set(steps["estop"]["pwm_us"]) == {1500}
    assert steps["arm_after_estop"]["reply"]["status"] == "refused"
    assert "emergency stop is latched" in steps["arm_after_estop"]["reply"]["text"]
