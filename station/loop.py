"""The tick: read -> estimate -> reference -> control -> allocate -> thruster map -> write -> log.

One :class:`ControlLoop` runs at a fixed rate on a Clock (real or lockstep). Operator
requests (arm, setpoints, hold, mission, e-stop) arrive from any thread through
:meth:`ControlLoop.request` and are applied at the start of the next tick, so the tick
itself is single-threaded and deterministic in lockstep. Every tick records its planned
time, actual start, compute time, lateness and overruns.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from drivers.base import Driver
from drivers.messages import Health, Measurement, ThrusterCommands
from station.allocation import Allocator
from station.clock import Clock
from station.config.mission import MissionConfig
from station.control.factory import Controller
from station.control.level import LevelGains, level_moments
from station.control.types import AxisOutput, AxisReference, AxisState
from station.estimator import EstimatedState, Estimator
from station.reference import MissionPlayer, ReferenceShaper
from station.safety import FailsafeAction, SafetyError, SafetyState, Supervisor
from station.telemetry import TickLogger
from station.thruster_map import ThrusterMap

HORIZONTAL = np.array([0.0, 0.0, 1.0, 1.0])  # failsafe holds: no surge/sway force
URGENT_REQUESTS = frozenset({"estop", "disarm", "stop"})  # never wait behind a pending arm
ARM_JOIN_TIMEOUT_S = 10.0  # longest wait at shutdown for an arm or disarm still in flight
STATS_WINDOW = 200_000  # ticks of timing kept in memory (over an hour at 50 Hz)


@dataclass(frozen=True, slots=True)
class Request:
    """An operator request, applied at the start of the next tick."""

    kind: str  # arm | disarm | hold | setpoint | mission | estop | reset_estop | clear_failsafe | stop
    targets: tuple[float | None, float | None, float | None, float | None] = (None, None, None, None)
    mission: MissionConfig | None = None


@dataclass
class LoopStats:
    """Counts since the start, and the timing of the most recent ticks (bounded, so a pool
    session of hours at 1 kHz does not grow without end; every tick's timing is in the log)."""

    ticks: int = 0
    overruns: int = 0
    compute_s: deque[float] = field(default_factory=lambda: deque(maxlen=STATS_WINDOW))
    lateness_s: deque[float] = field(default_factory=lambda: deque(maxlen=STATS_WINDOW))


@dataclass(frozen=True, slots=True)
class TickResult:
    """What one tick did (also what tests and the CLI summary look at)."""

    tick: int
    t_s: float
    state: EstimatedState
    reference: AxisReference
    output: AxisOutput | None
    commands: ThrusterCommands
    safety_state: SafetyState
    compute_s: float
    lateness_s: float
    overrun: bool


class ControlLoop:
    def __init__(
        self,
        *,
        driver: Driver,
        clock: Clock,
        estimator: Estimator,
        shaper: ReferenceShaper,
        controller: Controller,
        allocator: Allocator,
        thruster_map: ThrusterMap,
        supervisor: Supervisor,
        rate_hz: float = 50.0,
        logger: TickLogger | None = None,
        controller_name: str = "",
        level_gains: LevelGains | None = LevelGains(),
    ) -> None:
        self.driver = driver
        self.clock = clock
        self.estimator = estimator
        self.shaper = shaper
        self.controller = controller
        self.allocator = allocator
        self.thruster_map = thruster_map
        self.supervisor = supervisor
        self.period_s = 1.0 / rate_hz
        self.logger = logger
        self.controller_name = controller_name
        self.level_gains = level_gains
        self.n_thrusters = driver.n_thrusters
        self._requests: queue.SimpleQueue[Request] = queue.SimpleQueue()
        self._pending: list[Request] = []  # taken from the queue, waiting for a pre-arm check
        self._arm_wait_since: float | None = None
        self.arm_timeout_s = 5.0
        self._mission: MissionPlayer | None = None
        self._mission_start_s = 0.0
        self._tick = 0
        self._t_start: float | None = None
        self._driver_armed = False
        # a driver arm() or disarm() in flight on a worker thread (real time), and its error
        self._driver_request: tuple[threading.Thread, bool] | None = None
        self._driver_error: BaseException | None = None
        self._last_overrun = False
        self._last_command = ThrusterCommands.neutral(self.n_thrusters)
        self.stats = LoopStats()
        self.stop_requested = threading.Event()
        self._zero_output = np.zeros(4)
        self._neutral = ThrusterCommands.neutral(self.n_thrusters)

    # -- operator side (any thread) ------------------------------------------------------
    def request(self, req: Request) -> None:
        self._requests.put(req)

    def arm(self) -> None:
        self.request(Request("arm"))

    def start_mission(self, mission: MissionConfig) -> None:
        self.request(Request("mission", mission=mission))

    def stop(self) -> None:
        self.stop_requested.set()

    @property
    def mission_finished(self) -> bool:
        return self._mission is not None and self._mission.finished

    # -- the tick ------------------------------------------------------------------------
    def tick(self) -> TickResult:
        if self._t_start is None:
            self._t_start = self.clock.now()
        planned = self._t_start + self._tick * self.period_s
        self.clock.sleep_until(planned)
        start = self.clock.now()
        lateness = max(0.0, start - planned) if self.clock.realtime else 0.0
        wall0 = time.perf_counter()
        sup = self.supervisor

        # read
        health: Health | None = None
        try:
            measurement = self.driver.read(start)
            health = self.driver.health(start)
        except Exception as exc:  # a driver that throws is a failsafe, never a crash
            measurement = Measurement()
            self._fault(start, f"driver_error: read: {exc}")
        # estimate
        state = self.estimator.update(measurement, start)
        self._apply_requests(start, state)
        if health is not None:
            # Overrun of the previous tick: this tick's compute is not known yet.
            sup.check(start, state, health, overrun=self._last_overrun)
        elif sup.state not in (SafetyState.FAILSAFE, SafetyState.ESTOP, SafetyState.DISARMED):
            sup.trip(start, "driver_error: no health")

        # reference
        reference, source = self._reference(start, state)
        # control -> allocate -> thruster map
        output: AxisOutput | None = None
        commands = self._neutral
        tau = np.zeros(6)
        achieved = tau
        thrust = np.zeros(self.n_thrusters)
        saturated = np.zeros(self.n_thrusters, dtype=bool)
        scale = 1.0
        if sup.armed and state.is_finite():
            axis_state = AxisState(position=np.array(state.position), velocity=np.array(state.velocity))
            output = self.controller.update(axis_state, reference, self.period_s)
            force = output.force
            if sup.state == SafetyState.FAILSAFE:
                force = force * HORIZONTAL
            if not np.all(np.isfinite(force)):
                sup.trip(start, "nan: non-finite control output")
            else:
                k_level, m_level = (0.0, 0.0) if self.level_gains is None else level_moments(
                    self.level_gains, state.roll_rad, state.pitch_rad, state.roll_rate_rad_s,
                    state.pitch_rate_rad_s)
                tau = np.array([force[0], force[1], force[2], k_level, m_level, force[3]])
                alloc = self.allocator.allocate(tau)
                thrust, achieved, saturated = alloc.thrust_n, alloc.achieved, alloc.saturated
                scale = float(np.min(alloc.scale))
                normalised = self.thruster_map.normalised(thrust)
                pwm = self.thruster_map.pwm_us(normalised)
                w = tau.tolist()
                commands = ThrusterCommands(
                    normalised=tuple(normalised.tolist()),
                    pwm_us=tuple(int(p) for p in pwm.tolist()),
                    wrench=(w[0], w[1], w[2], w[3], w[4], w[5]),
                    time_s=start,
                )
        if not sup.armed:
            commands = ThrusterCommands.neutral(self.n_thrusters, start)
            thrust = np.zeros(self.n_thrusters)
            saturated = np.zeros(self.n_thrusters, dtype=bool)
            tau = achieved = np.zeros(6)
        # write: arming happens before the first thrust is sent, disarming after the neutral
        # command has gone out (a real vehicle may take a while to acknowledge either)
        if sup.armed:
            self._sync_driver_arming(start)
            if not (sup.armed and self._driver_armed and self._driver_request is None):
                # still arming (or disarming), or the driver refused
                commands = ThrusterCommands.neutral(self.n_thrusters, start)
        try:
            self.driver.write(commands)
        except Exception as exc:
            self._fault(start, f"driver_error: write: {exc}")
            commands = ThrusterCommands.neutral(self.n_thrusters, start)
        if not sup.armed:
            self._sync_driver_arming(start)
        self._last_command = commands
        compute = time.perf_counter() - wall0
        overrun = compute > self.period_s or lateness > self.period_s
        self._last_overrun = overrun
        if overrun:
            self.stats.overruns += 1

        # log
        if self.logger is not None:
            self._log(start, planned, compute, lateness, overrun, measurement, state, health,
                      reference, source, output, tau, achieved, scale, thrust, commands, saturated)
        self.stats.ticks += 1
        self.stats.compute_s.append(compute)
        self.stats.lateness_s.append(lateness)
        result = TickResult(self._tick, start, state, reference, output, commands, sup.state,
                            compute, lateness, overrun)
        self._tick += 1
        if self.clock.realtime and lateness > self.period_s:
            # Missed whole periods: re-anchor instead of bursting to catch up.
            self._tick = int(math.ceil((self.clock.now() - self._t_start) / self.period_s))
        return result

    # -- running -------------------------------------------------------------------------
    def run(
        self,
        duration_s: float | None = None,
        on_tick: Callable[[TickResult], None] | None = None,
    ) -> None:
        """Tick until ``duration_s`` of loop time has passed or :meth:`stop` is called."""
        n_ticks = None if duration_s is None else int(round(duration_s / self.period_s))
        done = 0
        while not self.stop_requested.is_set() and (n_ticks is None or done < n_ticks):
            result = self.tick()
            done += 1
            if on_tick is not None:
                on_tick(result)

    def shutdown(self, cause: str = "shutdown") -> None:
        """Neutral thrust, disarm, and log it; safe to call more than once."""
        t = self.clock.now()
        neutral = ThrusterCommands.neutral(self.n_thrusters, t)
        try:
            self.driver.write(neutral)
        except Exception:
            pass
        if self._driver_request is not None:
            # an arm still in flight must not land after the disarm below
            self._driver_request[0].join(timeout=ARM_JOIN_TIMEOUT_S)
            self._driver_request = None
        try:
            self.driver.disarm()
        except Exception:
            pass
        self._driver_armed = False
        self._last_command = neutral
        self.supervisor.disarm(t, cause)
        self._log_transitions()
        if self.logger is not None:
            self._log_final_neutral(t, neutral)

    # -- internals -----------------------------------------------------------------------
    def _fault(self, t_s: float, cause: str) -> None:
        self.supervisor.trip(t_s, cause)
        if self.logger is not None:
            self.logger.event(t_s, "error", cause)

    def _apply_requests(self, t_s: float, state: EstimatedState) -> None:
        sup = self.supervisor
        while True:  # everything queued, in order, into the pending list
            try:
                self._pending.append(self._requests.get_nowait())
            except queue.Empty:
                break
        while self._pending:
            req = self._pending[0]
            if req.kind == "arm" and sup.state == SafetyState.DISARMED and not self._prearm_ok(state):
                # Pre-arm check: wait for fresh depth and heading (sensors may still be
                # starting), and refuse once the wait is over; later requests wait behind it,
                # except an e-stop, disarm or stop, which cancels the waiting arm at once.
                if any(r.kind in URGENT_REQUESTS for r in self._pending[1:]):
                    self._pending.pop(0)
                    self._arm_wait_since = None
                    continue
                if self._arm_wait_since is None:
                    self._arm_wait_since = t_s
                if t_s - self._arm_wait_since < self.arm_timeout_s:
                    break
                self._pending.clear()
                self._arm_wait_since = None
                if self.logger is not None:
                    self.logger.event(t_s, "error", "refused arm: depth or heading not received (pre-arm check)")
                break
            self._pending.pop(0)
            self._arm_wait_since = None
            try:
                if req.kind == "arm":
                    if sup.state == SafetyState.DISARMED:
                        self.shaper.hold_at(state.position)
                        self.controller.reset()  # bumpless: integrals start at zero on arming
                        self.thruster_map.reset()  # dead-band branches picked afresh
                    sup.arm(t_s)
                elif req.kind == "disarm":
                    sup.disarm(t_s)
                    self._mission = None
                elif req.kind == "hold":
                    sup.hold(t_s)
                    self._mission = None
                    self.shaper.hold_at(state.position)
                elif req.kind == "setpoint":
                    if sup.state == SafetyState.MISSION:
                        self._mission = None
                        sup.hold(t_s, "setpoint")
                    self.shaper.set_target(*req.targets)
                elif req.kind == "mission" and req.mission is not None:
                    sup.start_mission(t_s)
                    self._mission = MissionPlayer(req.mission, self.shaper)
                    self._mission_start_s = t_s
                elif req.kind == "estop":
                    sup.estop(t_s)
                    self._mission = None
                elif req.kind == "reset_estop":
                    sup.reset_estop(t_s)
                elif req.kind == "clear_failsafe":
                    sup.clear_failsafe(t_s)
                    self.shaper.hold_at(state.position)
                elif req.kind == "stop":
                    self.stop_requested.set()
            except SafetyError as exc:
                if self.logger is not None:
                    self.logger.event(t_s, "warning", f"refused {req.kind}: {exc}")

    @staticmethod
    def _prearm_ok(state: EstimatedState) -> bool:
        return not state.depth_stale and not state.heading_stale and state.is_finite()

    def _reference(self, t_s: float, state: EstimatedState) -> tuple[AxisReference, str]:
        sup = self.supervisor
        if sup.state == SafetyState.FAILSAFE:
            if self._mission is not None:
                self._mission = None
                self.shaper.hold()
            if sup.effective_action == FailsafeAction.SURFACE:
                self.shaper.set_target(depth_m=0.0)
            return self.shaper.update(self.period_s), "hold"
        if not sup.armed:
            if state.is_finite():  # bumpless: the reference sits on the vehicle until armed
                self.shaper.hold_at(state.position)
            return self.shaper.update(self.period_s), "hold"
        if sup.state == SafetyState.MISSION and self._mission is not None:
            return self._mission.update(t_s - self._mission_start_s, self.period_s), "mission"
        source = "hold" if sup.state == SafetyState.HOLD else "setpoint"
        return self.shaper.update(self.period_s), source

    def _sync_driver_arming(self, t_s: float) -> None:
        """Bring the driver's armed state to the supervisor's.

        A real vehicle takes a while to acknowledge an arm or a disarm (MAVLink: COMMAND_ACK
        and the heartbeat's armed bit; CAN: the ARM_ACK frame), so in real time the driver's
        arm() or disarm() runs on a worker thread and the ticks go on, neutral, until it
        returns (a disarm starts only after the neutral command went out). In lockstep there
        is no deadline, and the request runs in the tick, which keeps the run deterministic.
        """
        if self._driver_request is not None:
            thread, target = self._driver_request
            if thread.is_alive():
                return  # still waiting for the vehicle: neutral meanwhile
            self._driver_request = None
            failed, self._driver_error = self._driver_error, None
            self._driver_done(t_s, target, failed)
        want = self.supervisor.armed
        if want == self._driver_armed:
            return
        if self.clock.realtime:
            thread = threading.Thread(target=self._driver_worker, args=(want,), name="driver-arming", daemon=True)
            self._driver_request = (thread, want)
            thread.start()
            return
        error: BaseException | None = None
        try:
            self.driver.arm() if want else self.driver.disarm()
        except Exception as exc:
            error = exc
        self._driver_done(t_s, want, error)

    def _driver_worker(self, arm: bool) -> None:
        try:
            self.driver.arm() if arm else self.driver.disarm()
        except Exception as exc:  # reported by the next tick
            self._driver_error = exc

    def _driver_done(self, t_s: float, target: bool, error: BaseException | None) -> None:
        if error is None:
            self._driver_armed = target
            return
        self._driver_armed = False
        if target:
            self.supervisor.disarm(t_s, f"arm failed: {error}")
        if self.logger is not None:
            self.logger.event(t_s, "error", f"driver {'arm' if target else 'disarm'} failed: {error}")

    def _log_transitions(self) -> None:
        transitions = self.supervisor.drain_transitions()
        if self.logger is not None:
            action = self.supervisor.effective_action.value
            for tr in transitions:
                self.logger.transition(tr, action)

    def _log(
        self,
        t_s: float,
        planned: float,
        compute: float,
        lateness: float,
        overrun: bool,
        measurement: Measurement,
        state: EstimatedState,
        health: Health | None,
        reference: AxisReference,
        source: str,
        output: AxisOutput | None,
        tau: np.ndarray,
        achieved: np.ndarray,
        scale: float,
        thrust: np.ndarray,
        commands: ThrusterCommands,
        saturated: np.ndarray,
    ) -> None:
        assert self.logger is not None
        self._log_transitions()
        drain = getattr(self.driver, "drain_events", None)
        if drain is not None:
            for _, level, text in drain():
                self.logger.event(t_s, level, text)
        sup = self.supervisor
        self.logger.tick(
            t_s=t_s, tick=self._tick, planned_s=planned, compute_s=compute, lateness_s=lateness,
            overrun=overrun, overruns=self.stats.overruns, period_s=self.period_s,
            measurement=measurement, state=state, health=health, reference=reference,
            reference_source=source, output=output, tau=tau, achieved=achieved, scale=scale,
            thrust_n=thrust, commands=commands, saturated=saturated, safety_state=sup.state,
            armed=sup.armed, cause=sup.cause, failsafe_action=sup.effective_action.value,
        )

    def _log_final_neutral(self, t_s: float, neutral: ThrusterCommands) -> None:
        """The last /thrusters message of a run is the neutral command that was sent."""
        assert self.logger is not None
        self.logger.thrusters_neutral(t_s + 1e-6)
