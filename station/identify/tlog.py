"""MAVLink telemetry logs (``.tlog``, what a ground station records) -> :class:`IdentLog`.

Read with pymavlink (``mavutil.mavlink_connection`` on the file). What is taken:

- commands: SERVO_OUTPUT_RAW ``servo1_raw`` .. ``servoN_raw`` (the motor PWMs the autopilot
  sent), normalised (pwm - 1500) / 400, neutral while HEARTBEAT says disarmed; servo n is
  ArduSub's motor n, pushing along the frame's factor row for motor n (FRAME_CONFIG), from
  where the vehicle file's thruster n sits (what ArduSub SITL and a correctly set-up vehicle
  do; the file's own directions and ``reversed`` flags describe the station's passthrough);
- depth: GLOBAL_POSITION_INT (depth = -relative_alt / 1000);
- attitude: ATTITUDE roll, pitch, yaw, yawspeed;
- no body velocity: a tlog carries no DVL velocity in body axes, so surge and sway are
  reported as not identifiable.

Times: each message's boot time (``time_boot_ms`` / ``time_usec``) mapped onto the receive
clock (``_timestamp``) by the smallest receive-minus-boot offset of the log, so link delays
do not smear the samples. MANUAL_CONTROL is the pilot's request, not the thrust: a log
with it but without SERVO_OUTPUT_RAW is refused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from station.identify.data import IdentDataError, IdentLog, Series, unique_samples

PWM_NEUTRAL_US = 1500.0
PWM_HALF_RANGE_US = 400.0
ARMED_FLAG = 128  # MAV_MODE_FLAG_SAFETY_ARMED


def from_tlog(path: Path | str, thruster_names: Sequence[str], frame_config: int | None = None) -> IdentLog:
    """Read a telemetry log for a vehicle with ``thruster_names`` (in servo order) on the
    ArduSub frame ``frame_config`` (FRAME_CONFIG from the log's PARAM_VALUE when it has one,
    else this argument, else 2 (vectored_6dof) for 8 thrusters and 1 (vectored) for 6).

    Raises IdentDataError naming the file and the message type that is missing.
    """
    from pymavlink import mavutil

    path = Path(path)
    n = len(thruster_names)
    servo: list[tuple[float, float, list[float]]] = []
    depth: list[tuple[float, float, float]] = []
    attitude: list[tuple[float, float, tuple[float, float, float, float]]] = []
    armed: list[tuple[float, bool]] = []
    counts: dict[str, int] = {}
    logged_frame: int | None = None
    try:
        conn = mavutil.mavlink_connection(str(path))
        while True:
            msg = conn.recv_match()
            if msg is None:
                break
            kind = msg.get_type()
            counts[kind] = counts.get(kind, 0) + 1
            rx = float(getattr(msg, "_timestamp", math.nan))
            if kind == "SERVO_OUTPUT_RAW":
                pwm = [float(getattr(msg, f"servo{i + 1}_raw", 0) or 0) for i in range(n)]
                servo.append((rx, msg.time_usec / 1e6, pwm))
            elif kind == "GLOBAL_POSITION_INT":
                depth.append((rx, msg.time_boot_ms / 1e3, -msg.relative_alt / 1000.0))
            elif kind == "ATTITUDE":
                attitude.append((rx, msg.time_boot_ms / 1e3, (msg.roll, msg.pitch, msg.yaw, msg.yawspeed)))
            elif kind == "PARAM_VALUE" and msg.param_id == "FRAME_CONFIG":
                logged_frame = int(msg.param_value)
            elif kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                armed.append((rx, bool(msg.base_mode & ARMED_FLAG)))
    except Exception as exc:  # the file's bytes are untrusted: any parser failure is a bad log
        raise IdentDataError(f"{path}: not a readable MAVLink telemetry log ({type(exc).__name__}: {exc})") from None
    if not counts:
        raise IdentDataError(f"{path}: no MAVLink message in the file (expected a .tlog telemetry log)")
    if not servo:
        has_manual = "MANUAL_CONTROL" in counts
        raise IdentDataError(
            f"{path}: no SERVO_OUTPUT_RAW messages: identification needs the motor outputs (thrust), "
            + ("MANUAL_CONTROL is only the pilot's request" if has_manual else "and the log has none")
            + "; ask the autopilot for SERVO_OUTPUT_RAW (SET_MESSAGE_INTERVAL) while logging"
        )
    unused = sorted({i + 1 for _, _, pwm in servo for i, us in enumerate(pwm) if us == 0.0})
    if unused:
        raise IdentDataError(
            f"{path}: SERVO_OUTPUT_RAW servo{unused[0]}_raw is 0 (output not assigned): the vehicle file has {n} "
            f"thrusters ({', '.join(thruster_names)}), expected servo1..servo{n} to carry their PWMs"
        )
    offsets = [rx - boot for rx, boot, _ in servo] + [rx - boot for rx, boot, _ in depth] + \
              [rx - boot for rx, boot, _ in attitude]
    offset = float(np.min(offsets))
    t_cmd = np.array([boot + offset for _, boot, _ in servo])
    cmd = (np.array([pwm for _, _, pwm in servo]) - PWM_NEUTRAL_US) / PWM_HALF_RANGE_US
    if armed:
        rx_armed = np.array([rx for rx, _ in armed])
        state = np.array([a for _, a in armed])
        idx = np.searchsorted(rx_armed, [rx for rx, _, _ in servo], side="right") - 1
        is_armed = np.where(idx >= 0, state[np.clip(idx, 0, len(state) - 1)], False)
        cmd = np.where(is_armed[:, None], cmd, 0.0)
    commands = unique_samples(t_cmd, cmd)
    notes = ["no body velocity (no DVL) in a telemetry log: surge and sway cannot be identified"]
    depth_s = unique_samples(np.array([b + offset for _, b, _ in depth]), np.array([d for _, _, d in depth])) \
        if depth else Series(np.zeros(0), np.zeros(0))
    if not depth:
        notes.append("no GLOBAL_POSITION_INT: no depth")
    att_s = unique_samples(np.array([b + offset for _, b, _ in attitude]), np.array([a for _, _, a in attitude])) \
        if attitude else Series(np.zeros(0), np.zeros((0, 4)))
    if not attitude:
        notes.append("no ATTITUDE: no heading or yaw rate")
    dvl = Series(np.zeros(0), np.zeros((0, 3)))
    frame = logged_frame if logged_frame is not None else frame_config
    if frame is None:
        frame = {8: 2, 6: 1}.get(n)
        if frame is None:
            raise IdentDataError(f"{path}: no FRAME_CONFIG in the log and {n} thrusters: give the frame explicitly")
        notes.append(f"no FRAME_CONFIG in the log: taken as {frame} for {n} motors")
    return IdentLog(str(path), commands, depth_s, att_s, dvl, tuple(thruster_names), tuple(notes), frame)
