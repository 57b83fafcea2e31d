"""Turns one tick's values into the log's topic messages (field names: docs/architecture.md
and station/logging/schemas.py). Plain dicts of floats: encoding happens on the log thread."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import orjson

from drivers.messages import Health, Measurement, ThrusterCommands
from station.control.types import AXES, AxisOutput, AxisReference
from station.estimator import EstimatedState
from station.logging.encoding import encode_json
from station.logging.foxglove_messages import level_rotation, quaternion_from_rpy, vehicle_model
from station.reference import AXIS_NAMES
from station.safety import SafetyState, Transition

if TYPE_CHECKING:
    from station.logging.writer import RunLog

WRENCH_NAMES = ("X", "Y", "Z", "K", "M", "N")
# The vehicle model is sent every tick, like /tf (period 0): Studio 1.48's 3D panel shows no
# scene entity after a seek until the next update arrives (once a second left the vehicle
# invisible while paused after a seek; every tick adds about 3 % to the log).
MODEL_PERIOD_NS = 0
EVENT_LEVELS = {"debug", "info", "warning", "error", "fatal"}
MESSAGES_PER_TICK = 13  # what one tick's record expands to (at most): counted as drops when refused


def world_pose(north_m: float, east_m: float, depth_m: float, roll: float, pitch: float, yaw: float
               ) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """The vehicle pose in the log's ``world`` frame: NED turned half a turn about north, so
    that world z points up (as Foxglove's 3D panel draws it) with x north and y west.
    base_link stays FRD. Returns (translation, quaternion x, y, z, w)."""
    qx, qy, qz, qw = quaternion_from_rpy(roll, pitch, yaw)  # body -> NED
    # q_world_ned = (1, 0, 0, 0): a rotation of pi about x; q_world = q_world_ned * q_ned
    return (north_m, -east_m, -depth_m), (qw, -qz, qy, -qx)


class TickLogger:
    """Writes each tick to a RunLog (station.logging.writer) on the standard topics."""

    def __init__(
        self, run_log: RunLog, thruster_names: Sequence[str], controller_name: str, t0_ns: int, *, lossless: bool = False
    ) -> None:
        """``lossless``: wait for room in the log queue instead of dropping (lockstep runs,
        which have no deadline; a real-time tick must never wait, so it drops and counts);
        with a synchronous run log, write it after each tick instead (RunLog.pump)."""
        from station.logging.schemas import TOPICS

        self.log = run_log
        self.thruster_names = list(thruster_names)
        self.controller_name = controller_name
        self.t0_ns = t0_ns
        self.lossless = lossless
        # a synchronous run log (lockstep) or a process one (real time, station/runtime.py) is
        # written by the tick itself (RunLog.pump does nothing for a threaded one; a stand-in
        # log without pump is not pumped)
        self._pump = getattr(run_log, "pump", None)
        self._next_model_ns: int | None = None
        self._model_parts: tuple[bytes, bytes] | None = None  # /vehicle/model's JSON around its timestamp
        self._ch = {
            topic: run_log.add_channel(topic, schema)
            for topic, schema in TOPICS.items()
            if topic not in ("/tf", "/events")
        }
        self._model_message(0)  # the scene encoded once now, not in the first tick's log

    def thrusters_neutral(self, t_s: float) -> None:
        """A /thrusters message saying every thruster is neutral (what shutdown sent)."""
        self.log.log(self._ch["/thrusters"], self.time_ns(t_s), {
            "thrusters": [
                {"name": name, "thrust_n": 0.0, "command": 0.0, "pwm_us": 1500, "saturated": False}
                for name in self.thruster_names
            ],
            "any_saturated": False,
        })

    @property
    def failure(self) -> str | None:
        """The run log's fatal write error (path and errno), once writing has stopped; else None."""
        return self.log.fatal_error

    def time_ns(self, t_s: float) -> int:
        return self.t0_ns + int(round(t_s * 1e9))

    def event(self, t_s: float, level: str, message: str) -> None:
        self.log.log_event(self.time_ns(t_s), level if level in EVENT_LEVELS else "info", message)

    def transition(self, tr: Transition, action: str) -> None:
        level = "warning" if tr.state in (SafetyState.FAILSAFE, SafetyState.ESTOP) else "info"
        self.event(tr.time_s, level, f"safety: {tr.previous.name} -> {tr.state.name} ({tr.cause})")

    def tick(
        self,
        *,
        t_s: float,
        tick: int,
        planned_s: float,
        compute_s: float,
        lateness_s: float,
        overrun: bool,
        overruns: int,
        period_s: float,
        measurement: Measurement,
        state: EstimatedState,
        health: Health | None,
        reference: AxisReference,
        reference_source: str,
        output: AxisOutput | None,
        tau: np.ndarray,
        achieved: np.ndarray,
        scale: float,
        thrust_n: np.ndarray,
        commands: ThrusterCommands,
        saturated: np.ndarray,
        safety_state: SafetyState,
        armed: bool,
        cause: str,
        failsafe_action: str,
    ) -> None:
        if self.lossless:
            self.log.wait_for_room()
        # The caller's part: a fixed-layout record of plain values (no message dicts, no JSON);
        # the writer thread builds and encodes the messages (_expand). Arrays become lists
        # here, so the record does not change when the next tick reuses a buffer.
        t = self.time_ns(t_s)
        model = self._next_model_ns is None or t >= self._next_model_ns
        if model:
            self._next_model_ns = t + MODEL_PERIOD_NS
        out = None if output is None else (output.e1.tolist(), output.e2.tolist(), output.s.tolist(),
                                            output.k.tolist(), output.u.tolist(), output.force.tolist())
        # Health.counters is a fresh dict per Health, never changed after (drivers/messages.py):
        # the record keeps it as it is, no copy
        counters = None if health is None else health.counters
        record = (
            t, measurement, state, health, counters,
            reference.position.tolist(), reference.velocity.tolist(), reference.acceleration.tolist(),
            reference_source, out, tau.tolist(), achieved.tolist(), scale, thrust_n.tolist(),
            saturated.tolist(), commands.normalised, commands.pwm_us,
            (tick, planned_s, t_s, compute_s, lateness_s, overrun, overruns, period_s, self.log.dropped),
            (safety_state, armed, cause, failsafe_action), model,
        )
        self.log.log_record(self._expand, record, MESSAGES_PER_TICK)
        if self._pump is not None:
            self._pump()

    def _expand(self, record: tuple[Any, ...]) -> list[tuple[int, int, Any]]:
        """The messages of one tick's record (runs on the log's writer thread)."""
        (t, m, state, health, counters, pos, vel, acc, reference_source, out, req, ach, scale, thrust, sat,
         normalised, pwm_us, loop, safety, model) = record
        ch = self._ch
        messages: list[tuple[int, int, Any]] = []
        log = messages.append
        dvl = m.dvl_velocity_m_s
        heading_t = m.heading_time_s  # the heading's own arrival; NaN: the attitude's (drivers/messages.py)
        if heading_t != heading_t:
            heading_t = m.attitude_time_s
        log((ch["/vehicle/measurement"], t, {
            "depth_m": m.depth_m, "heading_rad": m.heading_rad, "roll_rad": m.roll_rad,
            "pitch_rad": m.pitch_rad, "yaw_rate_rad_s": m.yaw_rate_rad_s,
            "dvl_u_m_s": dvl[0], "dvl_v_m_s": dvl[1], "dvl_w_m_s": dvl[2], "dvl_valid": m.dvl_valid,
            "altitude_m": m.altitude_m, "depth_age_s": state.depth_age_s,
            "attitude_age_s": state.attitude_age_s,
            "heading_age_s": math.inf if heading_t != heading_t else state.time_s - heading_t,
            "dvl_age_s": state.dvl_age_s,
            "depth_sample_s": m.depth_sample_s, "attitude_sample_s": m.attitude_sample_s,
            "dvl_sample_s": m.dvl_sample_s,  # NaN (none) -> null, as every number here
            "armed": m.armed, "mode": m.mode,
        }))
        log((ch["/vehicle/state"], t, {
            "north_m": state.north_m, "east_m": state.east_m, "depth_m": state.depth_m,
            "heading_rad": state.heading_rad, "heading_deg": math.degrees(state.heading_rad),
            "u_m_s": state.u_m_s, "v_m_s": state.v_m_s, "w_m_s": state.w_m_s, "r_rad_s": state.r_rad_s,
            "depth_stale": state.depth_stale, "heading_stale": state.heading_stale,
            "dvl_stale": state.dvl_stale, "heave_source": state.heave_source,
        }))
        if health is not None:
            log((ch["/vehicle/health"], t, {
                "ok": health.ok, "link_age_s": health.link_age_s, "faults": list(health.faults),
                "battery_v": health.battery_v, "latency_s": health.latency_s,
                "counters": counters,
            }))
        ref_msg: dict[str, Any] = {"source": reference_source, "heading_deg_d": math.degrees(pos[3])}
        for i, name in enumerate(AXIS_NAMES):
            ref_msg[name] = {"x_d": pos[i], "dx_d": vel[i], "ddx_d": acc[i]}
        log((ch["/control/reference"], t, ref_msg))
        axes_msg: dict[str, Any] = {"controller": self.controller_name}
        if out is not None:
            for i, axis in enumerate(AXES):
                axes_msg[axis] = {"e1": out[0][i], "e2": out[1][i], "s": out[2][i],
                                  "k": out[3][i], "u": out[4][i], "F": out[5][i]}
        else:
            for axis in AXES:
                axes_msg[axis] = {"e1": None, "e2": None, "s": None, "k": None, "u": None, "F": 0.0}
        log((ch["/control/axes"], t, axes_msg))
        log((ch["/control/wrench"], t, {
            "requested": dict(zip(WRENCH_NAMES, req)), "achieved": dict(zip(WRENCH_NAMES, ach)),
            "scale": scale,
        }))
        log((ch["/thrusters"], t, {
            "thrusters": [
                {"name": name, "thrust_n": thrust[i], "command": normalised[i],
                 "pwm_us": pwm_us[i], "saturated": sat[i]}
                for i, name in enumerate(self.thruster_names)
            ],
            "any_saturated": any(sat),
        }))
        tick, planned_s, t_s, compute_s, lateness_s, overrun, overruns, period_s, dropped = loop
        log((ch["/loop"], t, {
            "tick": tick, "planned_s": planned_s, "start_s": t_s, "compute_s": compute_s,
            "lateness_s": lateness_s, "overrun": overrun, "overruns": overruns, "period_s": period_s,
            "dropped_log_messages": dropped,
        }))
        safety_state, armed, cause, failsafe_action = safety
        log((ch["/safety"], t, {
            "state": safety_state.name, "state_code": int(safety_state), "armed": armed,
            "cause": cause, "failsafe_action": failsafe_action,
        }))
        if state.is_finite():
            translation, rotation = world_pose(
                state.north_m, state.east_m, state.depth_m, m.roll_rad, m.pitch_rad, state.heading_rad
            )
            tf = self.log.tf_handle
            log((tf, t, (translation, rotation, "world", "base_link")))
            log((tf, t, (translation, level_rotation(state.heading_rad), "world", "base_level")))
        if model:
            log((ch["/vehicle/model"], t, self._model_message(t)))
        return messages

    def _model_message(self, t: int) -> Any:
        """vehicle_model(t) already encoded: the scene is the same every tick but for its
        timestamp, so it is encoded once and the timestamp spliced in (orjson passes a
        Fragment through as it is); the same JSON as encoding vehicle_model(t)."""
        if self._model_parts is None:
            probe = 1_234_567_890_987_654_321  # a time whose {sec, nsec} appears nowhere else
            data = encode_json(vehicle_model(probe))
            marker = b'{"sec":1234567890,"nsec":987654321}'
            if data.count(marker) != 1:  # pragma: no cover - the scene changed shape
                return vehicle_model(t)
            before, after = data.split(marker)
            self._model_parts = (before, after)
        sec, nsec = divmod(int(t), 1_000_000_000)
        before, after = self._model_parts
        return orjson.Fragment(b"%b{\"sec\":%d,\"nsec\":%d}%b" % (before, sec, nsec, after))
