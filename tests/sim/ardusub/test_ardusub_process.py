"""The simulated vehicle in its own process on UDP (127.0.0.1, ephemeral ports)."""

from __future__ import annotations

import socket
import time

import pytest
from pymavlink import mavutil
from typer.testing import CliRunner

from drivers.mavlink.wire import WireCodec, mavlink
from station.cli.sim_vehicle import sim_vehicle_app

pytestmark = pytest.mark.integration


def wait_for(conn, predicate, timeout_s: float = 10.0, seen: list | None = None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = conn.recv_match(blocking=True, timeout=0.5)
        if msg is not None and seen is not None:
            seen.append(msg)
        if msg is not None and predicate(msg):
            return msg
    raise AssertionError("timed out")


def test_pymavlinks_own_client_sees_an_ardusub(vehicle_process) -> None:
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255, source_component=190,
                                      dialect="ardupilotmega")
    try:
        port = conn.port.getsockname()[1]
        vp = vehicle_process("--vehicle", "bluerov2_heavy", "--connect", f"udpout:127.0.0.1:{port}", "--speed", "2")
        assert conn.wait_heartbeat(timeout=20) is not None
        assert (conn.target_system, conn.flightmode, conn.motors_armed()) == (1, "MANUAL", False)
        assert conn.mav.srcSystem == 255 and conn.WIRE_PROTOCOL_VERSION == "2.0"
        conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4)
        conn.arducopter_arm()
        seen: list = []
        wait_for(conn, lambda m: m.get_type() == "COMMAND_ACK" and m.command == 400, seen=seen)
        wait_for(conn, lambda m: m.get_type() == "HEARTBEAT" and m.base_mode & 128, seen=seen)
        assert conn.motors_armed()
        conn.set_mode(conn.mode_mapping()["ALT_HOLD"])
        wait_for(conn, lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == 2)
        assert conn.flightmode == "ALT_HOLD"
        assert "Arming motors" in [m.text for m in seen if m.get_type() == "STATUSTEXT"]
    finally:
        conn.close()
    out, _ = vp.stop()
    assert "stopped after" in out and "armed=True" in out


def test_listening_vehicle_learns_only_the_ground_station_address(vehicle_process) -> None:
    vp = vehicle_process("--vehicle", "bluerov2_heavy", "--listen", "udpin:127.0.0.1:0")
    target = ("127.0.0.1", vp.port)
    gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stray = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs, other = WireCodec(255, 190), WireCodec(42, 190)
    try:
        for s in (gcs_sock, stray):
            s.bind(("127.0.0.1", 0))
            s.settimeout(0.3)
        stray.sendto(b"\xfe\x05junk", target)
        stray.sendto(other.encode(other.mav.heartbeat_encode(6, 8, 0, 0, 4, 3)), target)
        gcs_sock.sendto(gcs.encode(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4, 3)), target)
        gcs_sock.settimeout(10.0)
        first = gcs.decode(gcs_sock.recvfrom(65535)[0])
        assert first.messages and first.messages[0].get_srcSystem() == 1
        stray.sendto(b"\xfd\x10\x00garbage-after-the-gcs", target)
        stray.sendto(other.encode(other.mav.heartbeat_encode(6, 8, 0, 0, 4, 3)), target)
        received = 0
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            received += bool(gcs.decode(gcs_sock.recvfrom(65535)[0]).messages)
        assert received > 10  # telemetry still comes to the ground station
        with pytest.raises(TimeoutError):
            stray.recvfrom(65535)  # and never went to the stray sender
    finally:
        gcs_sock.close()
        stray.close()
    out, _ = vp.stop()
    assert "rx_truncated 2" in out and "rx_other_system 2" in out


def test_duration_runs_faster_than_real_time_and_exits(vehicle_process) -> None:
    vp = vehicle_process("--vehicle", "bluerov2_heavy", "--listen", "udpin:127.0.0.1:0", "--speed", "10",
                         "--duration", "5")
    out, err = vp.proc.communicate(timeout=20)
    assert vp.proc.returncode == 0, err
    assert "stopped after 5.0 s sim" in out
    wall = float(out.split(" s sim / ")[1].split(" s wall")[0])
    assert wall < 2.5


@pytest.mark.parametrize(
    "args, message",
    [
        (["--connect", "udpout:127.0.0.1:1", "--listen", "udpin:127.0.0.1:0"], "not both"),
        (["--listen", "udpout:127.0.0.1:9"], "--listen udpout:127.0.0.1:9: expected udpin"),
        (["--connect", "tcpin:127.0.0.1:9"], "--connect tcpin:127.0.0.1:9: expected udpout:HOST:PORT, tcp:HOST:PORT"),
        (["--connect", "ftp:127.0.0.1:9"], "expected udpin:HOST:PORT, udpout:HOST:PORT"),
        (["--connect", "serial:/nonexistent/tty"], "cannot open"),
        (["--realtime", "--speed", "3"], "real time is speed 1"),
        (["--speed", "0"], "--speed 0.0: expected"),
        (["--frame-config", "1"], "FRAME_CONFIG 1 (VECTORED) has 6 motors but vehicle 'bluerov2_heavy' has 8"),
        (["--fs-gcs-enable", "7"], "FS_GCS_ENABLE = 7"),
        (["--gcs-sysid", "1"], "expected different ids"),
        (["--servo-thrusters", "1,2,x"], "expected comma-separated integers"),
        (["--servo-thrusters", "1,1,2"], "expected distinct thruster indices"),
        (["--mot-directions", "1,0,1"], "expected each MOT_n_DIRECTION -1 or 1"),
    ],
)
def test_bad_options_exit_2_with_a_reason(args: list[str], message: str) -> None:
    result = CliRunner().invoke(sim_vehicle_app, ["mavlink", "--vehicle", "bluerov2_heavy", *args])
    assert result.exit_code == 2
    assert message in result.output


def test_unknown_vehicle_file_is_a_config_error() -> None:
    result = CliRunner().invoke(sim_vehicle_app, ["mavlink", "--vehicle", "no_such_vehicle"])
    assert result.exit_code == 2
    assert "no_such_vehicle" in result.output and "does not exist" in result.output
