"""The tick as it was before it became a sequence of named steps (issue 14), kept verbatim as
the oracle of tests/station/test_tick_steps.py: the same seeded run through this tick and
through ControlLoop.tick must log the same messages. Delete it together with that test once
the step version has a release behind it."""

# ruff: noqa: E501
from __future__ import annotations

import math
import time

import numpy as np

from drivers.messages import Health, Measurement, ThrusterCommands
from station.control.level import level_moments
from station.control.types import AxisOutput, AxisState
from station.loop import HORIZONTAL, ControlLoop, TickResult
from station.safety import SafetyState


class OracleLoop(ControlLoop):
    """ControlLoop with the pre-refactor tick."""

    def tick(self) -> TickResult:
        if self._t_start is None:
            self._t_start = self.clock.now()
        planned = self._t_start + self._tick * self.period_s
        self.clock.sleep_until(planned)
        start = self.clock.now()
        lateness = max(0.0, start - planned) if self.clock.realtime else 0.0
        wall0 = time.perf_counter()
        sup = self.supervisor
        self._last_causes, self._tick_causes = tuple(self._tick_causes), []

        # read
        health: Health | None = None
        try:
            measurement = self.driver.read(start)
            health = self.driver.health(start)
        except Exception as exc:  # a driver that throws is a failsafe, never a crash
            measurement = Measurement()
            self._fault(start, f"driver_error: read: {exc}", self._read_failures)
        else:  # since: a failure repeated every tick is reported once, counted, and its recovery
            self._report(start, self._read_failures.succeeded(start))
        # estimate
        state = self.estimator.update(measurement, start)
        self._apply_requests(start, state, health)
        if health is not None:
            # Overrun of the previous tick: this tick's compute is not known yet.
            self._tick_causes.extend(sup.check(start, state, health, overrun=self._last_overrun))
        else:
            self._tick_causes.append("driver_error: no health")
            if sup.state not in (SafetyState.FAILSAFE, SafetyState.ESTOP, SafetyState.DISARMED):
                sup.trip(start, "driver_error: no health")
        self._check_manual_input(start)
        self.last_health = health
        self.last_measurement = measurement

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
            elif sup.state == SafetyState.MANUAL:
                force = self._manual_force(force)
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
        if self.outcomes is not None:
            self._watch_outcomes(start, state, output, saturated)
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
            self._fault(start, f"driver_error: write: {exc}", self._write_failures)
            commands = ThrusterCommands.neutral(self.n_thrusters, start)
        else:
            self._report(start, self._write_failures.succeeded(start))
        if not sup.armed:
            self._sync_driver_arming(start)
        self._settle_acks(start)
        self.estimator.driven = sup.armed and self._driver_armed and self._driver_request is None  # since: sensor checks
        self.estimator.wrench = commands.wrench
        self._last_command = commands
        compute = time.perf_counter() - wall0
        overrun = compute > self.period_s or lateness > self.period_s
        self._last_overrun = overrun
        if overrun:
            self.stats.overruns += 1

        # log
        self._publish_events(start)
        if self.logger is not None:
            self._log(start, planned, compute, lateness, overrun, measurement, state, health,
                      reference, source, output, tau, achieved, scale, thrust, commands, saturated)
        self.stats.ticks += 1
        self.stats.compute_s.append(compute)
        self.stats.lateness_s.append(lateness)
        result = TickResult(self._tick, start, state, reference, output, commands, sup.state,
                            compute, lateness, overrun)
        self.last_result = result
        self._tick += 1
        if self.clock.realtime and lateness > self.period_s:
            # Missed whole periods: re-anchor instead of bursting to catch up.
            self._tick = int(math.ceil((self.clock.now() - self._t_start) / self.period_s))
        return result
