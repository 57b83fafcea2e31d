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
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from drivers.base import Driver
from drivers.messages import Health, Measurement, ThrusterCommands
from drivers.positional import positional_maker
from station.allocation import Allocator
from station.clock import Clock
from station.config.mission import MissionConfig
from station.control.factory import Controller
from station.control.level import LevelGains, level_moments
from station.control.types import AxisOutput, AxisReference, AxisState
from station.estimator import EstimatedState, Estimator
from station.gamepad.pilot import ManualInput, reachable_forces
from station.operator.commands import (
    ControlArbiter,
    Feed,
    FeedItem,
    Outcome,
    Request,
    Ticket,
    accepted,
    check_targets,
    describe_targets,
    refused,
)
from station.outcomes import OutcomeMonitor
from station.reference import MissionPlayer, ReferenceShaper
from station.repeated import RepeatedFailure
from station.safety import ACTIVE_STATES, FailsafeAction, SafetyError, SafetyState, Supervisor, prearm_problems
from station.telemetry import TickLogger
from station.thruster_map import ThrusterMap

HORIZONTAL = np.array([0.0, 0.0, 1.0, 1.0])  # failsafe holds: no surge/sway force
URGENT_REQUESTS = frozenset({"estop", "disarm", "stop"})  # never wait behind a pending arm
ARM_JOIN_TIMEOUT_S = 10.0  # longest wait at shutdown for an arm or disarm still in flight
GAMEPAD_STALL_S = 0.5  # a gamepad reader that has not polled for this long is lost
STATS_WINDOW = 200_000  # ticks of timing kept in memory (over an hour at 50 Hz)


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


@dataclass(frozen=True, slots=True)
class Actuation:
    """What the control steps of one tick produced: for the driver (``commands``; None until
    the thrust gate has decided) and for the log (the wrench asked for and achieved, N and
    N m; thrust per thruster, N; saturation; the allocator's scale)."""

    output: AxisOutput | None
    tau: np.ndarray
    achieved: np.ndarray
    thrust_n: np.ndarray
    saturated: np.ndarray
    scale: float
    commands: ThrusterCommands | None


@dataclass(frozen=True, slots=True)
class Gated:
    """An :class:`Actuation` after the thrust gate: ``commands`` is what is to go out."""

    output: AxisOutput | None
    tau: np.ndarray
    achieved: np.ndarray
    thrust_n: np.ndarray
    saturated: np.ndarray
    scale: float
    commands: ThrusterCommands


# positional constructors of the per-tick records (drivers.positional: the same objects as their
# __init__ builds, without its object.__setattr__ per field); the order each call below passes
# is held against the fields by tests/drivers/test_positional_order.py
_make_result = positional_maker(TickResult)
_make_actuation = positional_maker(Actuation)
_make_gated = positional_maker(Gated)
_make_axis_state = positional_maker(AxisState)
_make_commands = positional_maker(ThrusterCommands)


def _all_finite(values: list[float]) -> bool:
    """Every value finite (a loop: cheaper than ``all`` over a generator, once a tick)."""
    isfinite = math.isfinite
    for value in values:
        if not isfinite(value):
            return False
    return True


def _frozen(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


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
        outcomes: OutcomeMonitor | None = None,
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
        self.controller_config: Any = None  # the ControllerConfig the controller was built from, when known
        self.level_gains = level_gains
        self.outcomes = outcomes  # outcome failsafes (attitude, spin, depth, tracking, limit cycle, saturation)
        self._outcomes_running = False
        self.n_thrusters = driver.n_thrusters
        self._requests: queue.SimpleQueue[Ticket] = queue.SimpleQueue()
        self._pending: list[Ticket] = []  # taken from the queue, waiting for a pre-arm check
        self._awaiting_ack: list[tuple[Ticket, bool]] = []  # arm (True) / disarm (False) sent to the driver
        self.arbiter = ControlArbiter()
        self.feed = Feed()  # outcomes, transitions, causes, events: for the console, panel, live
        self._tick_causes: list[str] = []  # failsafe causes seen this tick (checks and faults)
        self._last_causes: tuple[str, ...] = ()  # ... and those of the previous tick
        self.last_result: TickResult | None = None  # for the status panel (read from other threads)
        self.last_health: Health | None = None
        self.last_measurement: Measurement | None = None
        self.manual_input: ManualInput | None = None  # the gamepad's latest sticks (station/gamepad)
        self._reach: np.ndarray | None = None  # the thrusters' reachable X, Y, Z, N (MANUAL)
        self._known_faults: frozenset[str] = frozenset()  # the driver's faults at the last tick
        self._arm_wait_since: float | None = None
        self.arm_timeout_s = supervisor.settings.arm_wait_s
        self.arm_waiting_on: tuple[str, ...] = ()  # the unmet pre-arm conditions of a waiting arm
        self._mission: MissionPlayer | None = None
        self._mission_start_s = 0.0
        self._tick = 0
        self._t_start: float | None = None
        self._driver_armed = False
        # a driver arm() or disarm() in flight on a worker thread (real time), and its error
        self._driver_request: tuple[threading.Thread, bool] | None = None
        self._driver_error: BaseException | None = None
        self._disarm_unconfirmed: BaseException | None = None  # the last driver disarm() failed
        self._last_overrun = False
        self._last_command = ThrusterCommands.neutral(self.n_thrusters)
        self.stats = LoopStats()
        self.stop_requested = threading.Event()
        # a read or write failing every tick: the first, a count a second, the recovery (station/repeated.py)
        self._read_failures = RepeatedFailure("driver read")
        self._write_failures = RepeatedFailure("driver write")
        self._log_failure_told = False  # the run log's fatal write error has been reported
        self._zero_output = np.zeros(4)
        self._neutral = ThrusterCommands.neutral(self.n_thrusters)
        # shared read-only zeros: a tick without thrust allocates nothing for them
        self._zero_wrench = _frozen(np.zeros(6))
        self._zero_thrust = _frozen(np.zeros(self.n_thrusters))
        self._no_saturation = _frozen(np.zeros(self.n_thrusters, dtype=bool))
        self._idle = Actuation(None, self._zero_wrench, self._zero_wrench, self._zero_thrust, self._no_saturation, 1.0, None)

    # -- operator side (any thread) ------------------------------------------------------
    def submit(self, req: Request) -> Ticket:
        """Queue ``req`` for the next tick; the returned ticket gets its outcome."""
        ticket = Ticket(req)
        self._requests.put(ticket)
        return ticket

    def request(self, req: Request) -> Ticket:
        return self.submit(req)

    def arm(self, source: str = "script") -> Ticket:
        return self.submit(Request("arm", source=source))

    def start_mission(self, mission: MissionConfig, source: str = "script") -> Ticket:
        return self.submit(Request("mission", mission=mission, source=source))

    def stop(self) -> None:
        self.stop_requested.set()

    @property
    def vehicle_armed(self) -> bool:
        """The driver's armed state as the station last settled it (the vehicle's ACK)."""
        return self._driver_armed

    @property
    def mission_finished(self) -> bool:
        return self._mission is not None and self._mission.finished

    # -- the tick ------------------------------------------------------------------------
    def tick(self) -> TickResult:
        """One period, step by step as in docs/architecture.md ("One tick")."""
        planned, start, lateness = self._wait_for_period()
        wall0 = time.perf_counter()
        self._begin_causes()
        measurement, health = self._read(start)
        state = self.estimator.update(measurement, start)
        self._apply_requests(start, state, health)
        self._supervise(start, state, health, measurement)
        reference, source = self._reference(start, state)
        computed = self._control(start, state, reference)
        if self.outcomes is not None:
            self._watch_outcomes(start, state, computed.output, computed.saturated)
        act = self._thrust_gate(start, computed)
        commands = self._write(start, act.commands)
        compute, overrun = self._account(wall0, lateness)
        self._publish_events(start)
        if self.logger is not None:
            self._log(start, planned, compute, lateness, overrun, measurement, state, health,
                      reference, source, act.output, act.tau, act.achieved, act.scale, act.thrust_n,
                      commands, act.saturated)
        return self._finish_tick(start, state, reference, act.output, commands, compute, lateness, overrun)

    # -- the tick's steps (each testable alone) ---------------------------------------------
    def _wait_for_period(self) -> tuple[float, float, float]:
        """Sleep to this tick's planned time; (planned, start, lateness) in clock seconds
        (lateness is 0 in lockstep, where the clock jumps to the plan)."""
        if self._t_start is None:
            self._t_start = self.clock.now()
        planned = self._t_start + self._tick * self.period_s
        self.clock.sleep_until(planned)
        start = self.clock.now()
        return planned, start, max(0.0, start - planned) if self.clock.realtime else 0.0

    def _begin_causes(self) -> None:
        """The failsafe causes of the previous tick become the last ones; this tick's start empty."""
        self._last_causes, self._tick_causes = tuple(self._tick_causes), []

    def _read(self, t_s: float) -> tuple[Measurement, Health | None]:
        """The driver's latest values and health; a driver that throws is a failsafe cause
        (empty measurement, no health), never a crash."""
        try:
            measurement = self.driver.read(t_s)
            health = self.driver.health(t_s)
        except Exception as exc:
            self._fault(t_s, f"driver_error: read: {exc}", self._read_failures)
            return Measurement(), None
        if self._read_failures.failing:
            self._report(t_s, self._read_failures.succeeded(t_s))
        return measurement, health

    def _supervise(self, t_s: float, state: EstimatedState, health: Health | None, measurement: Measurement) -> None:
        """The supervisor's checks (stale/NaN signals, driver faults, the previous tick's
        overrun: this tick's compute is not known yet); no health is itself a failsafe; the
        manual input's own watchdog."""
        sup = self.supervisor
        if health is not None:
            self._tick_causes.extend(sup.check(t_s, state, health, overrun=self._last_overrun))
        else:
            self._tick_causes.append("driver_error: no health")
            if sup.state not in (SafetyState.FAILSAFE, SafetyState.ESTOP, SafetyState.DISARMED):
                sup.trip(t_s, "driver_error: no health")
        self._check_manual_input(t_s)
        self.last_health = health
        self.last_measurement = measurement

    def _control(self, t_s: float, state: EstimatedState, reference: AxisReference) -> Actuation:
        """controller (the pilot's axes in MANUAL) -> leveller -> allocator -> thruster map,
        when armed on a finite state; ``commands`` is None when nothing could be computed
        (the gate sends neutral then)."""
        sup = self.supervisor
        if not (sup.armed and state.is_finite()):
            return self._idle
        # one vehicle: the estimate's own float tuples (the law's float path takes them as they are)
        output = self.controller.update(_make_axis_state(state.position, state.velocity), reference, self.period_s)
        force = output.force
        if sup.state == SafetyState.FAILSAFE:
            force = force * HORIZONTAL  # hold depth and heading, no surge/sway force
        elif sup.state == SafetyState.MANUAL:
            force = self._manual_force(force)
        f = force.tolist()
        if not _all_finite(f):
            sup.trip(t_s, "nan: non-finite control output")
            return replace(self._idle, output=output)
        return self._allocate(t_s, state, output, f)

    def _allocate(self, t_s: float, state: EstimatedState, output: AxisOutput, force: list[float]) -> Actuation:
        """The wrench [X, Y, Z, K, M, N] (roll and pitch from the leveller) through the
        allocator and the thruster map into thruster commands; ``force`` is the law's
        [X, Y, Z, N] (N, N m) as floats."""
        gains = self.level_gains
        k_level, m_level = (0.0, 0.0) if gains is None else level_moments(
            gains, state.roll_rad, state.pitch_rad, state.roll_rate_rad_s, state.pitch_rate_rad_s)
        w = (force[0], force[1], force[2], float(k_level), float(m_level), force[3])
        tau = np.array(w)
        alloc = self.allocator.allocate(tau)
        # one vehicle: the thruster map in floats (the same values as normalised() and pwm_us())
        normalised, pwm = self.thruster_map.commands_one(alloc.thrust_n.tolist())
        return _make_actuation(output, tau, alloc.achieved, alloc.thrust_n, alloc.saturated,
                               float(alloc.scale), _make_commands(normalised, pwm, w, t_s))  # a 0-d scale

    def _thrust_gate(self, t_s: float, act: Actuation) -> Gated:
        """The one place that decides whether this tick's thrust goes out, else neutral.

        - disarmed (by request, e-stop or a failsafe that disarms): neutral, and nothing is
          reported as thrust;
        - armed, the driver is brought to armed first (a vehicle must be armed before its
          first thrust; in real time that runs on a worker thread), and until it is (or
          while an arm or disarm is in flight, or when the driver refused) neutral: the
          computed thrust is still reported, it is what would have gone out;
        - armed and nothing computed (non-finite state or control output): neutral.
        """
        sup = self.supervisor
        if not sup.armed:
            return _make_gated(act.output, self._zero_wrench, self._zero_wrench, self._zero_thrust, self._no_saturation,
                         act.scale, ThrusterCommands.neutral(self.n_thrusters, t_s))
        self._sync_driver_arming(t_s)
        if not (sup.armed and self._driver_armed and self._driver_request is None):
            commands = ThrusterCommands.neutral(self.n_thrusters, t_s)
        else:
            commands = self._neutral if act.commands is None else act.commands
        return _make_gated(act.output, act.tau, act.achieved, act.thrust_n, act.saturated, act.scale, commands)

    def _write(self, t_s: float, commands: ThrusterCommands) -> ThrusterCommands:
        """Send the gated commands; returns what went out (a failed write is a failsafe cause
        and counts as neutral). Then a disarm reaches the driver (after the neutral command
        went out) and the vehicle's arming acknowledgements are settled."""
        try:
            self.driver.write(commands)
        except Exception as exc:
            self._fault(t_s, f"driver_error: write: {exc}", self._write_failures)
            commands = ThrusterCommands.neutral(self.n_thrusters, t_s)
        else:
            if self._write_failures.failing:
                self._report(t_s, self._write_failures.succeeded(t_s))
        if not self.supervisor.armed:
            self._sync_driver_arming(t_s)
        self._settle_acks(t_s)
        # the sensor checks' frozen test runs while the vehicle is driven (station/sensor_checks.py)
        self.estimator.driven = self.supervisor.armed and self._driver_armed and self._driver_request is None
        self.estimator.wrench = commands.wrench
        self._last_command = commands
        return commands

    def _account(self, wall0: float, lateness: float) -> tuple[float, bool]:
        """This tick's compute time (read to write, s) and whether it overran its period."""
        compute = time.perf_counter() - wall0
        overrun = compute > self.period_s or lateness > self.period_s
        self._last_overrun = overrun
        if overrun:
            self.stats.overruns += 1
        return compute, overrun

    def _finish_tick(self, t_s: float, state: EstimatedState, reference: AxisReference, output: AxisOutput | None,
                     commands: ThrusterCommands, compute: float, lateness: float, overrun: bool) -> TickResult:
        """Statistics, the result, and the next tick's number (re-anchored after whole missed periods)."""
        self.stats.ticks += 1
        self.stats.compute_s.append(compute)
        self.stats.lateness_s.append(lateness)
        result = _make_result(self._tick, t_s, state, reference, output, commands, self.supervisor.state,
                            compute, lateness, overrun)
        self.last_result = result
        self._tick += 1
        if self.clock.realtime and lateness > self.period_s:
            # Missed whole periods: re-anchor instead of bursting to catch up.
            assert self._t_start is not None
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
        for ticket in [t_ for t_, _ in self._awaiting_ack] + self._pending:
            self._answer(t, ticket, refused(f"station {cause}"))
        self._awaiting_ack, self._pending = [], []
        self._publish_events(t)
        if self.logger is not None:
            self._log_final_neutral(t, neutral)

    # -- internals -----------------------------------------------------------------------
    def _fault(self, t_s: float, cause: str, repeated: RepeatedFailure | None = None) -> None:
        self._tick_causes.append(cause)
        self.supervisor.trip(t_s, cause)
        if repeated is None:
            self._event(t_s, "error", cause)
        else:
            self._report(t_s, repeated.failed(t_s, cause))

    def _report(self, t_s: float, events: list[tuple[str, str]]) -> None:
        for level, text in events:
            self._event(t_s, level, text)

    def _event(self, t_s: float, level: str, text: str, kind: str = "event", source: str = "") -> None:
        """An event for the log (/events) and the operator's feed."""
        if self.logger is not None:
            self.logger.event(t_s, level, text)
        self.feed.publish(FeedItem(t_s, kind, level, text, source))

    # -- command intake (station/operator/commands.py; rules in docs/operator.md) ---------
    def _apply_requests(self, t_s: float, state: EstimatedState, health: Health | None) -> None:
        """Apply the queued requests in order and answer each one."""
        self._take_requests(t_s)
        sup = self.supervisor
        while self._pending:
            ticket = self._pending[0]
            req = ticket.request
            if req.kind == "arm" and sup.state == SafetyState.DISARMED:
                verdict = self._prearm_verdict(t_s, state, health)
                if verdict == "wait":
                    break
                if verdict == "dropped":
                    continue
            self._pending.pop(0)
            self._arm_wait_since = None
            try:
                outcome = self._apply(t_s, state, ticket)
            except SafetyError as exc:
                outcome = refused(str(exc))
            if outcome is not None:  # None: waiting for the vehicle's acknowledgement
                self._answer(t_s, ticket, outcome)

    def _take_requests(self, t_s: float) -> None:
        """Queue -> pending, in order; a source that may not command now (ControlArbiter)
        is answered at once. An e-stop is never refused and never waits (it cancels an arm
        held by the pre-arm check)."""
        taken: list[Ticket] = []
        requests = self._requests
        while not requests.empty():  # the common tick has none: no Empty raised and caught
            try:
                taken.append(requests.get_nowait())
            except queue.Empty:  # pragma: no cover - the loop is the only reader
                break
        for ticket in taken:
            reason = self.arbiter.decide(ticket.request.source, ticket.request.kind)
            for change in self.arbiter.drain():
                self._event(t_s, "info", change, kind="control", source=ticket.request.source)
            if reason is not None:
                self._answer(t_s, ticket, refused(reason))
            else:
                self._pending.append(ticket)

    def _apply(self, t_s: float, state: EstimatedState, ticket: Ticket) -> Outcome | None:
        """One request, applied; its outcome (None while waiting for the vehicle).
        Raises SafetyError for what the state does not allow."""
        sup, req = self.supervisor, ticket.request
        kind, who = req.kind, req.source
        if kind == "arm":
            if sup.state in ACTIVE_STATES:
                return accepted(f"already armed ({sup.state.name})")
            if sup.state == SafetyState.DISARMED:
                self.shaper.hold_at(state.position)
                self.controller.reset()  # bumpless: integrals start at zero on arming
                self.thruster_map.reset()  # dead-band branches picked afresh
            sup.arm(t_s, who)
            self._awaiting_ack.append((ticket, True))
            return None
        if kind == "disarm":
            if sup.state == SafetyState.ESTOP:
                return accepted("emergency stop latched: thrust already neutral, vehicle disarmed")
            self._mission = None
            if sup.state != SafetyState.DISARMED:
                sup.disarm(t_s, who)
            if self._disarm_unconfirmed is not None and self._driver_request is None:
                self._driver_armed = True  # unknown since a disarm failed: send it again
            self._awaiting_ack.append((ticket, False))
            return None
        if kind == "hold":
            sup.hold(t_s, who)
            self._mission = None
            self.shaper.hold_at(state.position)
            return accepted("HOLD at the present position")
        if kind == "setpoint":
            reason = check_targets(req.targets)
            if reason is not None:
                return refused(reason)
            if sup.state not in ACTIVE_STATES:
                return refused(f"not applied in {sup.state.name}: setpoints steer only an armed vehicle")
            if sup.state == SafetyState.MISSION:
                self._mission = None
                sup.hold(t_s, f"setpoint ({who})")
            self.shaper.set_target(*req.targets)
            return accepted(describe_targets(req.targets))
        if kind == "mission":
            if req.mission is None:
                return refused("no mission given")
            sup.start_mission(t_s, who)
            self._mission = MissionPlayer(req.mission, self.shaper)
            self._mission_start_s = t_s
            return accepted(f"mission {req.mission.name} started")
        if kind == "estop":
            if sup.state == SafetyState.ESTOP:
                return accepted("emergency stop already latched")
            sup.estop(t_s, who)
            self._mission = None
            return accepted("ESTOP latched: thrust neutral ('reset' to leave it)")
        if kind == "reset_estop":
            if sup.state != SafetyState.ESTOP:
                return refused(f"no emergency stop to reset (state {sup.state.name})")
            sup.reset_estop(t_s, who)
            return accepted("emergency stop reset: DISARMED")
        if kind == "clear_failsafe":
            if sup.state != SafetyState.FAILSAFE:
                return refused(f"not in failsafe (state {sup.state.name})")
            if self._last_causes:
                return refused(f"cause remains: {'; '.join(self._last_causes)}")
            sup.clear_failsafe(t_s, who)
            self.shaper.hold_at(state.position)
            return accepted(f"failsafe cleared: {sup.state.name}")
        if kind == "stop":
            self.stop_requested.set()
            return accepted("stopping the station: neutral, disarm, log closed")
        if kind in ("take", "release"):
            holder = self.arbiter.holder
            return accepted(f"{holder} holds control" if holder else "nobody holds control")
        return self._apply_other(t_s, state, ticket)

    def _apply_other(self, t_s: float, state: EstimatedState, ticket: Ticket) -> Outcome | None:
        """Requests beyond the basic set: a new controller (live gains), manual flying."""
        req = ticket.request
        if req.kind == "invalid":
            return refused(str(req.value))
        if req.kind == "manual":
            mi = self.manual_input
            if mi is None or mi.lost:
                return refused(f"no gamepad input ({mi.lost if mi else 'start the station with --gamepad'})")
            self.supervisor.manual(t_s, req.source)
            self._mission = None
            self.shaper.hold_at(state.position)
            holds = [name for name, on in (("depth", mi.depth_hold), ("heading", mi.heading_hold)) if on]
            return accepted("MANUAL: sticks fly the vehicle (deadman held)"
                            + (f"; {' and '.join(holds)} hold on" if holds else "; no holds"))
        if req.kind == "pilot":
            return accepted(req.name)
        if req.kind == "controller":
            config, controller = req.value
            self.controller = controller
            self.controller_config = config
            return accepted(f"{req.name} applied at tick {self._tick}; controller rebuilt (integrators restart at zero)")
        return refused(f"unknown request {req.kind!r}")

    def _answer(self, t_s: float, ticket: Ticket, outcome: Outcome) -> None:
        """Resolve a ticket; log the command and its outcome with its source."""
        if not ticket.resolve(outcome):
            return
        self._publish_transitions()  # the transition it caused, then the outcome
        level = "info" if outcome.ok else "warning"
        self._event(t_s, level, f"{ticket.source}: {ticket.line()}", kind="outcome", source=ticket.source)

    def _settle_acks(self, t_s: float) -> None:
        """Answer arm/disarm tickets once the driver's state is settled (after the write)."""
        if not self._awaiting_ack or self._driver_request is not None:
            return
        sup = self.supervisor
        for ticket, target in self._awaiting_ack:
            if target and self._driver_armed and sup.armed:
                self._answer(t_s, ticket, Outcome("acked", f"vehicle armed ({sup.state.name})"))
            elif not target and not self._driver_armed:
                self._answer(t_s, ticket, Outcome("acked", "vehicle disarmed; thrust neutral"))
            else:
                self._answer(t_s, ticket, refused(f"superseded: state is now {sup.state.name} ({sup.cause})"))
        self._awaiting_ack = []

    def prearm_problems(self, state: EstimatedState, health: Health | None) -> list[str]:
        """The unmet pre-arm conditions now (empty: arming may go ahead); see
        :func:`station.safety.prearm_problems`."""
        sup = self.supervisor
        extra = () if self.outcomes is None else tuple(self.outcomes.instant_problems(state))
        failure = None if self.logger is None else self.logger.failure
        if failure is not None:
            extra += (f"the run log cannot be written: {failure}",)
        return prearm_problems(state, health, sup.state, require_dvl=sup.settings.require_dvl,
                               failsafe_causes=sup.failsafe_causes, extra=extra)

    def _watch_outcomes(self, t_s: float, state: EstimatedState, output: AxisOutput | None,
                        saturated: np.ndarray) -> None:
        """The outcome monitors (station/outcomes.py), while thrust is being sent: each trip
        is a failsafe with its own action (or a warning event), its measured value in the
        cause. They start afresh whenever thrust stops."""
        sup = self.supervisor
        assert self.outcomes is not None
        if not (sup.armed and self._driver_armed and self._driver_request is None):
            if self._outcomes_running:
                self.outcomes.reset()
                self._outcomes_running = False
            return
        self._outcomes_running = True
        e1 = None if output is None else output.e1
        trips = self.outcomes.update(t_s, state, e1, any(saturated.tolist()), tracking=sup.state in ACTIVE_STATES)
        for cause, action in trips:
            if action == "warn":
                self._event(t_s, "warning", f"outcome limit (warn only): {cause}")
                continue
            self._tick_causes.append(cause)
            sup.trip(t_s, cause, FailsafeAction(action))
            self._event(t_s, "error", f"outcome failsafe ({action}): {cause}")

    def _prearm_verdict(self, t_s: float, state: EstimatedState, health: Health | None) -> str:
        """The pre-arm check for the arm at the head of the pending list: ``go`` (arm now),
        ``wait`` or ``dropped`` (answered and taken off the list). It waits while sensors and
        the link are still starting (ticks go on, neutral; an event says what it waits for),
        and later requests wait behind it, except an e-stop, disarm or stop, which cancels it
        at once; once ``arm_timeout_s`` has passed it is refused naming every unmet condition
        (the ticket's outcome, and an error event in the log)."""
        ticket = self._pending[0]
        problems = tuple(self.prearm_problems(state, health))
        if not problems:
            self.arm_waiting_on = ()
            return "go"
        urgent = next((t.request for t in self._pending[1:] if t.request.kind in URGENT_REQUESTS), None)
        if urgent is not None:
            self._pending.pop(0)
            self._arm_wait_since = None
            self.arm_waiting_on = ()
            self._answer(t_s, ticket, refused(f"cancelled by {urgent.label} from {urgent.source}"))
            return "dropped"
        self.arm_waiting_on = problems
        if self._arm_wait_since is None:
            self._arm_wait_since = t_s
            self._event(t_s, "info", "arm waiting for the pre-arm check (up to "
                        f"{self.arm_timeout_s:g} s): " + "; ".join(problems), source=ticket.source)
            return "wait"
        if t_s - self._arm_wait_since < self.arm_timeout_s:
            return "wait"
        waited = t_s - self._arm_wait_since
        self._arm_wait_since = None
        self.arm_waiting_on = ()
        reason = f"pre-arm check after {waited:.1f} s: " + "; ".join(problems)
        self._event(t_s, "error", f"refused arm: {reason}", source=ticket.source)
        self._answer(t_s, self._pending.pop(0), refused(reason))
        for later in self._pending:
            self._answer(t_s, later, refused("dropped: queued behind an arm that was refused (pre-arm check)"))
        self._pending.clear()
        return "wait"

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
        if sup.state == SafetyState.MANUAL:
            self._manual_targets(state)
            return self.shaper.update(self.period_s), "manual"
        source = "hold" if sup.state == SafetyState.HOLD else "setpoint"
        return self.shaper.update(self.period_s), source

    # -- manual flying (station/gamepad) ----------------------------------------------------
    def _check_manual_input(self, t_s: float) -> None:
        """In MANUAL, a lost gamepad (unplugged, reader stalled, or no input event for its
        timeout) is a failsafe cause."""
        if self.supervisor.state not in (SafetyState.MANUAL, SafetyState.FAILSAFE):
            return
        mi = self.manual_input
        if self.supervisor.state == SafetyState.FAILSAFE and not any(
                c.startswith("gamepad_lost") for c in self.supervisor.failsafe_causes):
            return
        cause = ""
        if mi is None:
            cause = "gamepad_lost: no input"
        elif mi.lost:
            cause = f"gamepad_lost: {mi.lost}"
        elif t_s - mi.polled_s > GAMEPAD_STALL_S:
            cause = f"gamepad_lost: reader silent for {t_s - mi.polled_s:.1f} s"
        elif mi.timeout_s > 0 and t_s - mi.last_event_s > mi.timeout_s:
            cause = f"gamepad_lost: no input event for {t_s - mi.last_event_s:.1f} s"
        if cause:
            self._tick_causes.append(cause)
            self.supervisor.trip(t_s, cause)

    def _manual_targets(self, state: EstimatedState) -> None:
        """MANUAL: the held axes' setpoints move with their sticks (at the shaper's speed
        limit at full stick); the free axes' setpoints sit on the vehicle."""
        mi = self.manual_input or ManualInput()
        dt = self.period_s
        v_max = self.shaper.limits.max_velocity
        target = self.shaper.target
        north, east = state.north_m, state.east_m
        depth = (min(300.0, max(0.0, target[2] + mi.sticks[2] * v_max[2] * dt)) if mi.depth_hold
                 else state.depth_m)
        heading = target[3] + mi.sticks[3] * v_max[3] * dt if mi.heading_hold else state.heading_rad
        values = [north, east, depth, heading]
        if all(math.isfinite(v) for v in values):
            self.shaper.set_target(north, east, depth, heading)

    def _manual_force(self, force: np.ndarray) -> np.ndarray:
        """MANUAL: surge and sway (and heave/yaw without their hold) from the sticks, scaled
        to what the thrusters reach; the held axes keep the controller's force."""
        mi = self.manual_input or ManualInput()
        if self._reach is None:
            self._reach = reachable_forces(self.allocator.allocate)
        stick = np.array(mi.sticks) * self._reach * mi.max_fraction
        free = np.array([True, True, not mi.depth_hold, not mi.heading_hold])
        return np.where(free, stick, force)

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
            if not target:
                self._disarm_unconfirmed = None
            return
        self._driver_armed = False
        if not target:
            self._disarm_unconfirmed = error
        if target:
            self.supervisor.disarm(t_s, f"arm failed: {error}")
        self._event(t_s, "error", f"driver {'arm' if target else 'disarm'} failed: {error}")
        waiting = [t for t, want in self._awaiting_ack if want == target]
        self._awaiting_ack = [(t, want) for t, want in self._awaiting_ack if want != target]
        text = (f"vehicle did not arm: {error}" if target
                else f"disarm sent, not acknowledged: {error}; thrust stays neutral")
        for ticket in waiting:
            self._answer(t_s, ticket, Outcome("no_ack", text))

    def _publish_events(self, t_s: float) -> None:
        """Safety transitions, new failsafe causes, the driver's faults and events: to the
        log and the operator's feed (every one of them, not only the first)."""
        self._publish_transitions()
        faults = frozenset(self.last_health.faults) if self.last_health is not None else self._known_faults
        for name in sorted(faults - self._known_faults):
            self._event(t_s, "warning", f"driver fault: {name}", kind="fault", source="vehicle")
        for name in sorted(self._known_faults - faults):
            self._event(t_s, "info", f"driver fault cleared: {name}", kind="fault", source="vehicle")
        self._known_faults = faults
        drain = getattr(self.driver, "drain_events", None)
        if drain is not None:
            for _, level, text in drain():
                self._event(t_s, level, text, kind="event", source="vehicle")
        for _, level, text in self.estimator.drain_events():  # rejected, frozen samples
            self._event(t_s, level, text, kind="sensor")
        failure = None if self._log_failure_told or self.logger is None else self.logger.failure
        if failure is not None:
            self._log_failure_told = True
            self._event(t_s, "error", f"log: {failure}; writing stopped, control goes on", kind="log")

    def _publish_transitions(self) -> None:
        transitions = self.supervisor.drain_transitions()
        if not transitions:  # the common tick (effective_action is not free)
            return
        action = self.supervisor.effective_action.value
        for tr in transitions:
            if self.logger is not None:
                self.logger.transition(tr, action)
            if tr.previous == tr.state:
                self.feed.publish(FeedItem(tr.time_s, "fault", "warning", f"new cause: {tr.cause} (still {tr.state.name})"))
            else:
                level = "warning" if tr.state in (SafetyState.FAILSAFE, SafetyState.ESTOP) else "info"
                self.feed.publish(FeedItem(tr.time_s, "safety", level, f"{tr.previous.name} -> {tr.state.name} ({tr.cause})"))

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
