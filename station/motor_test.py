"""Spinning one thruster at a time through the driver seam: the runner behind
``rov-station motor-test`` (station/cli/motor_test.py), with what it needs to pick, describe,
command and report each thruster. Vehicle-independent: any Driver, any vehicle file.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drivers import Driver, Measurement, ThrusterCommands
from drivers.sim_driver import SimDriver
from station.clock import Clock
from station.logging.schemas import THRUSTERS
from station.logging.writer import RunLog
from station.motor_verdict import OPPOSITE, Sample, Verdict, judge
from station.thruster_map import PWM_NEUTRAL_US, ThrusterMap
from vehicle.params import VehicleParams

THRUST_FRACTION_MAX = 0.3  # safety limit of --thrust-fraction (of full forward thrust)
SECONDS_MAX = 10.0  # longest spin of one thruster, s
PAUSE_MAX_S = 60.0
RESEND_PERIOD_S = 0.02  # commands re-sent this often (an ArduSub RC override lapses otherwise)
SERVO_SEEN_US = 10  # a reported servo output this far from 1500 us counts as driven
ARM_WORDS_M = 0.1  # moment arms (m) at least this long are named in the description
SIGNAL_REASON = "stopped by signal (Ctrl-C or SIGTERM)"
SETTLE_MAX_S = 30.0
CALM_YAW_RATE_RAD_S = math.radians(3.0)  # calm enough to start the next spin
CALM_WINDOW_S = 0.2  # roll and pitch rates are measured over this long
# The trend before a spin is fitted over this long (s): in 0.5 s a MAVLink vehicle's 10 Hz depth
# gave five noisy points, whose trend extrapolated over a 1 s spin was off by about 1.2 cm against
# the 2 cm heave threshold (the "T5 unclear" flake, tests/station/test_motor_verdict.py); in 1 s,
# half that. The default pause is this long.
BASELINE_S = 1.0


@dataclass(frozen=True, slots=True)
class MotorTestSettings:
    """thrust_fraction of the curve's full forward thrust; seconds of spin and pause_s of neutral
    per thruster; period_s between re-sent commands."""

    thrust_fraction: float = 0.1
    seconds: float = 1.5
    pause_s: float = 1.0
    period_s: float = RESEND_PERIOD_S
    settle_s: float = 3.0  # at most this much longer before a spin, until the vehicle turns no more


def check_settings(thrust_fraction: float, seconds: float, pause_s: float, settle_s: float = 3.0) -> MotorTestSettings:
    """The settings, or ValueError naming the command-line option and its allowed range."""
    if not (math.isfinite(thrust_fraction) and 0.0 < thrust_fraction <= THRUST_FRACTION_MAX):
        raise ValueError(f"--thrust-fraction {thrust_fraction}: expected a fraction of full forward thrust "
                         f"in (0, {THRUST_FRACTION_MAX}] (a safety limit)")
    if not (math.isfinite(seconds) and 0.0 < seconds <= SECONDS_MAX):
        raise ValueError(f"--seconds {seconds}: expected seconds of spin per thruster in (0, {SECONDS_MAX:g}]")
    if not (math.isfinite(pause_s) and 0.0 <= pause_s <= PAUSE_MAX_S):
        raise ValueError(f"--pause {pause_s}: expected seconds of neutral between thrusters in [0, {PAUSE_MAX_S:g}]")
    if not (math.isfinite(settle_s) and 0.0 <= settle_s <= SETTLE_MAX_S):
        raise ValueError(f"--settle {settle_s}: expected at most this many seconds of waiting for the vehicle to "
                         f"stop turning before each spin, in [0, {SETTLE_MAX_S:g}]")
    return MotorTestSettings(thrust_fraction, seconds, pause_s, settle_s=settle_s)


def select_thrusters(params: VehicleParams, selectors: Sequence[str]) -> list[int]:
    """Indices (vehicle-file order) of the thrusters named by NAME or 1-based INDEX, in the order
    given, each once; all of them when ``selectors`` is empty. ValueError names a bad one."""
    names = [t.name for t in params.thrusters]
    chosen: list[int] = []
    for text in selectors:
        if text in names:
            index = names.index(text)
        elif text.strip().isdigit() and 1 <= int(text) <= len(names):
            index = int(text) - 1
        else:
            raise ValueError(f"--thruster {text!r}: expected a thruster name of vehicle {params.name!r} "
                             f"({', '.join(names)}) or an index 1..{len(names)}")
        if index not in chosen:
            chosen.append(index)
    return chosen or list(range(len(names)))


def _words(values: Sequence[float], names: Sequence[tuple[str, str]], threshold: float) -> list[str]:
    return [pos if v > 0 else neg for v, (pos, neg) in zip(values, names) if abs(v) >= threshold]


def describe(params: VehicleParams, index: int) -> str:
    """Where the thruster sits and which way positive thrust pushes and turns the vehicle
    (body FRD: x forward, y starboard, z down; moments from the allocation matrix column)."""
    t = params.thrusters[index]
    push = _words(t.direction, (("forward", "aft"), ("to starboard", "to port"), ("down", "up")), 0.2)
    where = _words(t.position_m[:2], (("front", "rear"), ("starboard", "port")), 0.02)
    moment = params.allocation_array()[3:, index].tolist()  # K, M, N per newton of thrust (m)
    turns = _words(moment, (("roll it starboard side down", "roll it port side down"),
                            ("pitch it nose up", "pitch it nose down"), ("turn it to starboard", "turn it to port")), ARM_WORDS_M)
    vec = ", ".join(f"{v:+.2f}" for v in t.direction)
    pos = ", ".join(f"{v:+.3f}" for v in t.position_m)
    text = (f"{t.name} ({' '.join(where) or 'centre'}, at ({pos}) m) should push the vehicle "
            f"{' and '.join(push)} (direction ({vec}) FRD)")
    if turns:
        text += f" and {' and '.join(turns)}"
    return text + ("; reversed" if t.reversed else "")


def single_thruster_commands(params: VehicleParams, thruster_map: ThrusterMap, index: int, thrust_n: float,
                             time_s: float = 0.0) -> ThrusterCommands:
    """``thrust_n`` (N, along its direction) on thruster ``index``, exactly neutral on the others,
    through the inverse curve and reversed flags; wrench = what these thrusts produce (B f)."""
    f = np.zeros(params.n_thrusters)
    f[index] = thrust_n
    normalised = thruster_map.normalised(f)
    wrench = params.allocation_array() @ f
    return ThrusterCommands(
        normalised=tuple(float(c) for c in normalised),
        pwm_us=tuple(int(p) for p in thruster_map.pwm_us(normalised)),
        wrench=tuple(float(w) for w in wrench),  # type: ignore[arg-type]
        time_s=time_s,
    )


@dataclass(frozen=True, slots=True)
class ThrusterResult:
    """One thruster's spin. sim_*: the simulator's own figures (sim driver only, else None);
    servo_us: reported servo outputs (1-based servo number -> us) driven away from 1500."""

    name: str
    thrust_n: float
    command: float
    pwm_us: int
    sends: int
    spun_s: float
    completed: bool
    sim_thrust_n: float | None = None
    sim_others_max_n: float | None = None  # largest |thrust| of the others at the end of the spin
    sim_wrench: tuple[float, ...] | None = None
    servo_us: dict[int, int] | None = None
    verdict: Verdict | None = None  # what the vehicle's own measurements say (None: not judged)
    reversed: bool = False  # the file's flag

    @property
    def opposite(self) -> bool:
        return self.verdict is not None and self.verdict.verdict == OPPOSITE

    @property
    def corrected_line(self) -> str:
        return f"{self.name}: reversed = {'false' if self.reversed else 'true'}"

    def line(self) -> str:
        head = (f"{self.name}: {'done' if self.completed else 'stopped'} after {self.spun_s:.2f} s at "
                f"{self.thrust_n:.1f} N (command {self.command:+.3f}, {self.pwm_us} us, {self.sends} sends)")
        if self.sim_thrust_n is not None and self.sim_wrench is not None:
            x, y, z, k, m, n = self.sim_wrench
            head += (f"; simulated thrust {self.sim_thrust_n:.1f} N on {self.name}, at most "
                     f"{self.sim_others_max_n:.2f} N on the others at the end; body wrench X {x:+.1f} Y {y:+.1f} "
                     f"Z {z:+.1f} N, K {k:+.2f} M {m:+.2f} N {n:+.2f} N m")
        if self.servo_us is not None:
            driven = ", ".join(f"SERVO{s} {us} us" for s, us in sorted(self.servo_us.items()))
            head += f"; vehicle reported {driven or 'no servo output away from 1500 us'}"
        if self.verdict is not None:
            head += f"; verdict: {self.verdict.text}"
        return head


class MotorTestLog:
    """The test's MCAP: ``/thrusters`` for every command sent, ``/events`` for what happened."""

    def __init__(self, path: Path, clock: Clock, names: Sequence[str], metadata: dict[str, str]) -> None:
        self.log = RunLog(path, overwrite=True).start()
        self._names = list(names)
        self._t0_ns = time.time_ns() - round(clock.now() * 1e9)
        self._channel = self.log.add_channel("/thrusters", THRUSTERS)
        self.log.add_metadata("motor_test", metadata)

    def _ns(self, t_s: float) -> int:
        return max(0, self._t0_ns + round(t_s * 1e9))

    def commands(self, c: ThrusterCommands, thrust_n: Sequence[float]) -> None:
        self.log.log(self._channel, self._ns(c.time_s), {
            "thrusters": [{"name": name, "thrust_n": float(thrust_n[i]), "command": c.normalised[i],
                           "pwm_us": c.pwm_us[i], "saturated": False} for i, name in enumerate(self._names)],
            "any_saturated": False,
        })

    def event(self, t_s: float, level: str, text: str) -> None:
        self.log.log_event(self._ns(t_s), level, text, name="motor-test")

    def close(self) -> None:
        self.log.close()


class _Calm:
    """``calm(measurement)``: the yaw rate, and the roll and pitch rates over the last
    CALM_WINDOW_S of attitude measurements, all below CALM_YAW_RATE_RAD_S (rad/s)."""

    def __init__(self) -> None:
        self._attitude: deque[tuple[float, float, float]] = deque()  # (measured s, roll rad, pitch rad)

    def __call__(self, m: Measurement) -> bool:
        t = m.attitude_time_s
        tilt_known = math.isfinite(t) and math.isfinite(m.roll_rad) and math.isfinite(m.pitch_rad)
        if tilt_known and (not self._attitude or t > self._attitude[-1][0]):
            self._attitude.append((t, m.roll_rad, m.pitch_rad))
        while len(self._attitude) > 2 and self._attitude[1][0] <= t - CALM_WINDOW_S:
            self._attitude.popleft()
        if not (math.isfinite(m.yaw_rate_rad_s) and abs(m.yaw_rate_rad_s) < CALM_YAW_RATE_RAD_S):
            return False
        if not tilt_known:
            return True  # no attitude times or no tilt (a made-up driver): the yaw rate alone, as before
        (t0, roll0, pitch0), (t1, roll1, pitch1) = self._attitude[0], self._attitude[-1]
        if t1 - t0 < CALM_WINDOW_S:
            return False
        return max(abs(roll1 - roll0), abs(pitch1 - pitch0)) / (t1 - t0) < CALM_YAW_RATE_RAD_S


@dataclass
class _Watch:
    sim_peak_n: float = 0.0
    sim_others_n: float = 0.0
    sim_wrench: tuple[float, ...] = (0.0,) * 6
    servo_dev: dict[int, int] = field(default_factory=dict)
    servo_seen: bool = False


class MotorTest:
    """The test on an open driver: ``arm()``, ``run(indices)``, and always ``finish()``.

    ``request_stop(reason)`` (from a signal handler) ends the current phase within one period.
    """

    def __init__(self, driver: Driver, clock: Clock, params: VehicleParams, settings: MotorTestSettings, *,
                 log: MotorTestLog | None = None, echo: Callable[[str], None] = print) -> None:
        self.driver, self.clock, self.params, self.settings = driver, clock, params, settings
        self.log, self.echo = log, echo
        self.map = ThrusterMap(params.thrust_curve, [t.reversed for t in params.thrusters])
        self.thrust_n = settings.thrust_fraction * params.thrust_curve.max_forward_n
        self.stop_reason: str | None = None
        self.arm_attempted = False
        self._neutral = ThrusterCommands.neutral(params.n_thrusters)
        self._sim = driver if isinstance(driver, SimDriver) else None
        self._status = getattr(driver, "status", None)  # MAVLink: what the vehicle reports
        self._spin_end_s = -math.inf
        self._samples: deque[Sample] = deque(maxlen=int((SECONDS_MAX + 2 * BASELINE_S) / settings.period_s) + 64)

    def request_stop(self, reason: str) -> None:
        if self.stop_reason is None:
            self.stop_reason = reason

    def event(self, level: str, text: str) -> None:
        if self.log is not None:
            self.log.event(self.clock.now(), level, text)

    def arm(self) -> None:
        self.arm_attempted = True
        self._send(self._neutral, ())
        self.driver.arm()
        self.event("info", "armed")

    def run(self, indices: Sequence[int]) -> list[ThrusterResult]:
        """Spin each thruster, then pause; stops early once ``stop_reason`` is set. Before each
        spin the vehicle gets up to ``settle_s`` more of neutral to stop turning (the first spin
        at least min(BASELINE_S, settle_s)), and the last BASELINE_S of neutral is the baseline
        its response is judged against (``settle_s`` 0: no wait, and no baseline for the first)."""
        results = []
        for number, index in enumerate(indices):
            if self.stop_reason is not None:
                break
            if number == 0 and self.settings.settle_s > 0.0:  # a baseline for the first thruster
                self._phase(self._neutral, min(BASELINE_S, self.settings.settle_s), None)
            self._settle()
            if self.stop_reason is not None:
                break
            text = describe(self.params, index)
            self.echo(text)
            self.event("info", text)
            commands = single_thruster_commands(self.params, self.map, index, self.thrust_n)
            start = self.clock.now()
            since = max(start - BASELINE_S, self._spin_end_s)  # neutral samples only
            baseline = [x for x in self._samples if since < x.t_s < start]
            sends, spun_s, watch = self._phase(commands, self.settings.seconds, index)
            spin = [x for x in self._samples if x.t_s >= start]
            self._spin_end_s = self.clock.now()
            verdict = judge(self.params.allocation_array()[:, index].tolist(), baseline, spin, spun_s) if spin else None
            result = self._result(index, commands, sends, spun_s, watch, verdict)
            results.append(result)
            self.echo(result.line())
            self.event("info" if result.completed and not result.opposite else "warning", result.line())
            if self.stop_reason is None:
                self._phase(self._neutral, self.settings.pause_s, None)
        return results

    def _settle(self) -> None:
        """Neutral until the vehicle turns, rolls and pitches slower than CALM_YAW_RATE_RAD_S, at
        most settle_s: a vehicle still swinging from the last spin makes a baseline whose trend
        says nothing about the next one (a vertical rolled 20-35 deg by the one before it was
        judged "unclear" on its depth, tests/station/test_motor_test.py)."""
        if self.settings.settle_s <= 0.0:
            return
        self._phase(self._neutral, self.settings.settle_s, None, until=_Calm())

    def finish(self) -> list[str]:
        """Neutral, disarm (if arming was tried), neutral: the last commands sent, whatever
        happened before. Returns what failed on the way, one line each."""
        problems = []
        steps: list[tuple[str, Callable[[], None]]] = [("neutral", lambda: self._send(self._neutral, ()))]
        if self.arm_attempted:
            steps.append(("disarm", self.driver.disarm))
        steps.append(("neutral", lambda: self._send(self._neutral, ())))
        for what, step in steps:
            try:
                step()
            except Exception as exc:  # keep going: the next step may still get through
                problems.append(f"{what} failed: {exc}")
        self.event("warning" if problems else "info", "; ".join(problems) or "neutral and disarmed")
        return problems

    # -- internals -----------------------------------------------------------------------
    def _send(self, commands: ThrusterCommands, thrust_n: Sequence[float]) -> None:
        now = self.clock.now()
        stamped = ThrusterCommands(commands.normalised, commands.pwm_us, commands.wrench, now)
        self.driver.write(stamped)
        if self.log is not None:
            self.log.commands(stamped, thrust_n or (0.0,) * self.params.n_thrusters)

    def _phase(self, commands: ThrusterCommands, duration_s: float, index: int | None,
               until: Callable[[Measurement], bool] | None = None) -> tuple[int, float, _Watch]:
        """Send ``commands`` every period for ``duration_s`` (or until ``until(measurement)``),
        watching health and keeping the samples; (sends, s, watch)."""
        clock, driver, period = self.clock, self.driver, self.settings.period_s
        thrust = [0.0] * self.params.n_thrusters
        if index is not None:
            thrust[index] = self.thrust_n
        watch, sends = _Watch(), 0
        start = clock.now()
        next_t = start
        while self.stop_reason is None and clock.now() - start < duration_s:
            now = clock.now()
            measurement = driver.read(now)
            self._samples.append(Sample.of(measurement, now))
            if until is not None and until(measurement):
                break
            health = driver.health(now)
            if not health.ok:
                faults = ", ".join(health.faults) or "not ok"
                self.request_stop(f"driver unhealthy: {faults}" + (f" ({health.detail})" if health.detail else ""))
                break
            if index is not None:
                self._observe(index, watch)
            self._send(commands, thrust)
            sends += 1
            next_t = max(next_t + period, clock.now())
            clock.sleep_until(next_t)
        if index is not None and self.stop_reason is None:
            now = clock.now()
            self._samples.append(Sample.of(driver.read(now), now))
            self._observe(index, watch)  # what the whole spin produced
        return sends, clock.now() - start, watch

    def _observe(self, index: int, watch: _Watch) -> None:
        if self._sim is not None and self._sim.sim is not None:
            thrust_n = np.asarray(self._sim.sim.thrust_n, dtype=float)
            if abs(thrust_n[index]) >= abs(watch.sim_peak_n):
                watch.sim_peak_n = float(thrust_n[index])
                watch.sim_wrench = tuple(float(w) for w in self.params.allocation_array() @ thrust_n)
            watch.sim_others_n = float(np.delete(np.abs(thrust_n), index).max(initial=0.0))  # at the latest read
        if callable(self._status):
            servo_us = tuple(getattr(self._status(), "servo_us", ()) or ())
            watch.servo_seen = watch.servo_seen or bool(servo_us)
            for number, us in enumerate(servo_us, start=1):
                deviation = abs(us - PWM_NEUTRAL_US)
                best = watch.servo_dev.get(number, PWM_NEUTRAL_US)
                if us > 0 and deviation >= SERVO_SEEN_US and deviation > abs(best - PWM_NEUTRAL_US):  # 0: unused output
                    watch.servo_dev[number] = int(us)

    def _result(self, index: int, commands: ThrusterCommands, sends: int, spun_s: float, watch: _Watch,
                verdict: Verdict | None = None) -> ThrusterResult:
        sim = self._sim is not None
        return ThrusterResult(
            verdict=verdict, reversed=self.params.thrusters[index].reversed,
            name=self.params.thrusters[index].name, thrust_n=self.thrust_n, command=commands.normalised[index],
            pwm_us=commands.pwm_us[index], sends=sends, spun_s=spun_s,
            completed=self.stop_reason is None and spun_s >= self.settings.seconds,
            sim_thrust_n=watch.sim_peak_n if sim else None, sim_others_max_n=watch.sim_others_n if sim else None,
            sim_wrench=watch.sim_wrench if sim else None, servo_us=dict(watch.servo_dev) if watch.servo_seen else None,
        )
