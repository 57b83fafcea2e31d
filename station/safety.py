"""The station's safety state machine: who may thrust, and why it stopped.

    DISARMED --arm--> ARMED --mission--> MISSION
                        \\----hold-----> HOLD
    any armed state --trip(cause)--> FAILSAFE --clear (causes gone)--> HOLD
    any state --estop--> ESTOP (latched until reset, which lands in DISARMED)

Neutral thrust whenever the state does not allow it. Every transition is recorded with
its time and cause, for the log. Failsafe causes come from :meth:`Supervisor.check`
(stale or NaN signals, spiking, jumping or frozen ones, driver faults, persistent overrun) or from the loop (driver
exceptions). The configured action decides what FAILSAFE does: ``neutral`` (stop and
disarm), ``hold_depth`` (hold depth and heading, no surge/sway force) or ``surface``
(ascend to the surface under control); when the signal the action needs is itself the
cause, the action falls back to neutral.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, IntEnum

from drivers.messages import Health
from station.estimator import EstimatedState
from station.sensor_checks import SPECS


class SafetyState(IntEnum):
    DISARMED = 0
    ARMED = 1
    HOLD = 2
    MISSION = 3
    MANUAL = 4
    FAILSAFE = 5
    ESTOP = 6


ACTIVE_STATES = frozenset({SafetyState.ARMED, SafetyState.HOLD, SafetyState.MISSION, SafetyState.MANUAL})


class FailsafeAction(str, Enum):
    NEUTRAL = "neutral"
    HOLD_DEPTH = "hold_depth"
    SURFACE = "surface"


CAUTION = (FailsafeAction.NEUTRAL, FailsafeAction.SURFACE, FailsafeAction.HOLD_DEPTH)  # most cautious first

# Cause kinds that take away what hold_depth and surface steer by (depth, heading, the link, a
# finite state): with any of them the failsafe action is neutral. The sensor checks' names come
# from station/sensor_checks.py, so a renamed cause cannot silently stop falling back.
NEEDED_SIGNAL_LOST = frozenset(
    {"depth_stale", "heading_stale", "nan", "driver_error", "link_lost"}
    | {cause for name in ("depth", "heading") for cause in (SPECS[name].spike_cause, SPECS[name].frozen_cause)}
)
# The DVL's check causes: a failsafe only when the station needs the DVL (require_dvl).
DVL_CHECK_CAUSES = frozenset({SPECS["dvl"].spike_cause, SPECS["dvl"].frozen_cause})


@dataclass(frozen=True, slots=True)
class SafetySettings:
    failsafe_action: FailsafeAction = FailsafeAction.HOLD_DEPTH
    require_dvl: bool = False  # DVL staleness is a failsafe cause (only when north/east are held)
    max_consecutive_overruns: int = 25
    disarm_on_neutral_failsafe: bool = True
    arm_wait_s: float = 5.0  # an arm waits this long for the pre-arm check, then is refused


@dataclass(frozen=True, slots=True)
class Transition:
    time_s: float
    previous: SafetyState
    state: SafetyState
    cause: str


def _age(age_s: float) -> str:
    return "never received" if math.isinf(age_s) else f"{age_s:.2f} s old"


def prearm_problems(
    state: EstimatedState,
    health: Health | None,
    safety_state: SafetyState,
    *,
    require_dvl: bool = False,
    failsafe_causes: tuple[str, ...] = (),
    extra: tuple[str, ...] = (),
) -> list[str]:
    """Every condition that stands between the station and flying now, one readable line
    each; an empty list means arming may go ahead. Pure: the same inputs, the same answer.

    Checked: not ESTOP and not FAILSAFE; the driver reported health and has no fault (link,
    heartbeat/status, stream rates below their floor, vehicle faults) and no arm blocker
    (:attr:`drivers.messages.Health.arm_blockers`); depth and attitude fresh, and the DVL too
    when ``require_dvl``; every value of the estimated state finite. ``extra`` are further
    conditions from the caller (e.g. an outcome limit already exceeded: roll beyond its limit).
    """
    problems: list[str] = []
    if safety_state == SafetyState.ESTOP:
        problems.append("emergency stop is latched (reset it first)")
    elif safety_state == SafetyState.FAILSAFE:
        problems.append(f"in failsafe ({', '.join(failsafe_causes) or 'unknown cause'}); clear it first")
    if health is None:
        problems.append("driver reported no health")
    else:
        for fault in health.faults:
            problems.append(f"driver fault: {fault}")
        if not health.ok and not health.faults:
            problems.append(f"driver unhealthy: {health.detail or 'no reason given'}")
        problems.extend(health.arm_blockers)
    if state.depth_stale:
        problems.append(f"depth: {_age(state.depth_age_s)}")
    if state.heading_stale:
        problems.append(f"attitude (heading): {_age(state.attitude_age_s)}")
    if require_dvl and state.dvl_stale:
        problems.append(f"DVL: {_age(state.dvl_age_s)}")
    if not state.depth_stale and not state.heading_stale:
        names = ("north_m", "east_m", "depth_m", "heading_rad", "u_m_s", "v_m_s", "w_m_s", "r_rad_s",
                 "roll_rad", "pitch_rad")
        bad = [n for n in names if not math.isfinite(getattr(state, n))]
        if bad:
            problems.append(f"non-finite estimate: {', '.join(bad)}")
    problems.extend(extra)
    return problems


class SafetyError(RuntimeError):
    """An operator request that the current state does not allow (e.g. arming in ESTOP)."""


class Supervisor:
    def __init__(self, settings: SafetySettings = SafetySettings()) -> None:
        self.settings = settings
        self.state = SafetyState.DISARMED
        self.cause = "start"
        self.failsafe_causes: tuple[str, ...] = ()
        self._cause_actions: dict[str, FailsafeAction] = {}  # cause kind -> its own action (outcome monitors)
        self._consecutive_overruns = 0
        self._transitions: list[Transition] = []

    # -- queries -------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        if self.state in ACTIVE_STATES:
            return True
        return self.state == SafetyState.FAILSAFE and self.effective_action != FailsafeAction.NEUTRAL

    @property
    def thrust_allowed(self) -> bool:
        return self.armed

    @property
    def effective_action(self) -> FailsafeAction:
        """The failsafe action that can actually be carried out given the causes: the most
        cautious of the causes' own actions (an outcome monitor's, else the configured one;
        neutral before surface before hold_depth), neutral when the action needs the very
        signal that failed."""
        action = self.settings.failsafe_action
        kinds = {c.split(":")[0] for c in self.failsafe_causes}
        if self._cause_actions:
            candidates = [self._cause_actions.get(k, self.settings.failsafe_action) for k in kinds] or [action]
            action = min(candidates, key=CAUTION.index)
        if action != FailsafeAction.NEUTRAL and not kinds.isdisjoint(NEEDED_SIGNAL_LOST):
            return FailsafeAction.NEUTRAL
        return action

    def drain_transitions(self) -> list[Transition]:
        out, self._transitions = self._transitions, []
        return out

    # -- operator requests ---------------------------------------------------------------
    def arm(self, t_s: float, cause: str = "operator") -> None:
        if self.state == SafetyState.ESTOP:
            raise SafetyError("cannot arm: emergency stop is latched (reset it first)")
        if self.state == SafetyState.FAILSAFE:
            raise SafetyError(f"cannot arm: in failsafe ({', '.join(self.failsafe_causes)}); clear it first")
        if self.state == SafetyState.DISARMED:
            self._go(t_s, SafetyState.ARMED, cause)

    def disarm(self, t_s: float, cause: str = "operator") -> None:
        if self.state != SafetyState.ESTOP and self.state != SafetyState.DISARMED:
            self._clear_causes()
            self._go(t_s, SafetyState.DISARMED, cause)

    def start_mission(self, t_s: float, cause: str = "operator") -> None:
        self._require_active("start a mission")
        self._go(t_s, SafetyState.MISSION, cause)

    def manual(self, t_s: float, cause: str = "operator") -> None:
        """Fly by the gamepad's sticks (station/gamepad); from any armed state."""
        self._require_active("fly manually")
        self._go(t_s, SafetyState.MANUAL, cause)

    def hold(self, t_s: float, cause: str = "operator") -> None:
        self._require_active("hold")
        self._go(t_s, SafetyState.HOLD, cause)

    def estop(self, t_s: float, cause: str = "operator") -> None:
        if self.state != SafetyState.ESTOP:
            self._go(t_s, SafetyState.ESTOP, cause)

    def reset_estop(self, t_s: float, cause: str = "operator") -> None:
        if self.state == SafetyState.ESTOP:
            self._clear_causes()
            self._go(t_s, SafetyState.DISARMED, cause)

    def clear_failsafe(self, t_s: float, cause: str = "operator") -> None:
        """Leave FAILSAFE for HOLD once its causes have gone (checked by the next check())."""
        if self.state != SafetyState.FAILSAFE:
            return
        if self.effective_action == FailsafeAction.NEUTRAL and self.settings.disarm_on_neutral_failsafe:
            self._clear_causes()
            self._go(t_s, SafetyState.DISARMED, cause)
        else:
            self._clear_causes()
            self._go(t_s, SafetyState.HOLD, cause)

    # -- monitoring ----------------------------------------------------------------------
    def trip(self, t_s: float, cause: str, action: FailsafeAction | None = None) -> None:
        """Enter FAILSAFE (from an armed state) for ``cause``; repeated causes accumulate.
        ``action``: this cause's own failsafe action (None: the configured one)."""
        if self.state not in ACTIVE_STATES and self.state != SafetyState.FAILSAFE:
            return  # nothing is thrusting: a stale sensor while disarmed is not a failsafe
        kind = cause.split(":")[0]
        known = {c.split(":")[0] for c in self.failsafe_causes}
        is_new = kind not in known
        if is_new:
            self.failsafe_causes = self.failsafe_causes + (cause,)
            if action is not None:
                self._cause_actions[kind] = action
        if self.state in ACTIVE_STATES:
            self._go(t_s, SafetyState.FAILSAFE, cause)
        elif self.state == SafetyState.FAILSAFE and is_new:
            # A new kind of cause may change what the action can be; record it.
            self._transitions.append(Transition(t_s, self.state, self.state, cause))

    def check(self, t_s: float, state: EstimatedState, health: Health, overrun: bool) -> tuple[str, ...]:
        """Evaluate the failsafe triggers for one tick; trips on any. Returns the causes."""
        causes: list[str] = []
        if state.depth_stale:
            causes.append(f"depth_stale: age {state.depth_age_s:.2f} s")
        if state.heading_stale:
            causes.append(f"heading_stale: age {state.attitude_age_s:.2f} s")
        if self.settings.require_dvl and state.dvl_stale:
            causes.append(f"dvl_stale: age {state.dvl_age_s:.2f} s")
        for cause in state.sensor_causes:  # spikes, jumps, frozen values (station/sensor_checks.py)
            if self.settings.require_dvl or cause.split(":")[0] not in DVL_CHECK_CAUSES:
                causes.append(cause)
        if not state.depth_stale and not state.heading_stale and not state.is_finite():
            causes.append("nan: non-finite value in the estimated state")
        if not health.ok:
            faults = ", ".join(health.faults) or "unhealthy"
            causes.append(("link_lost" if "link_lost" in health.faults else "driver_fault") + f": {faults}")
        self._consecutive_overruns = self._consecutive_overruns + 1 if overrun else 0
        if self._consecutive_overruns >= self.settings.max_consecutive_overruns:
            causes.append(f"overrun: {self._consecutive_overruns} consecutive ticks late")
        for cause in causes:
            self.trip(t_s, cause)
        return tuple(causes)

    # -- internals -----------------------------------------------------------------------
    def _clear_causes(self) -> None:
        self.failsafe_causes = ()
        self._cause_actions.clear()

    def _require_active(self, what: str) -> None:
        if self.state not in ACTIVE_STATES:
            raise SafetyError(f"cannot {what} in state {self.state.name}: arm first")

    def _go(self, t_s: float, new: SafetyState, cause: str) -> None:
        if math.isnan(t_s):
            t_s = 0.0
        self._transitions.append(Transition(t_s, self.state, new, cause))
        self.state = new
        self.cause = cause
