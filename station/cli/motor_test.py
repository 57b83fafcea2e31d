"""``rov-station motor-test --config FILE``: spin one thruster at a time, through the driver seam.

The first-dive check of every thruster's wiring and ``reversed`` flag (README, "In the pool",
checklist step 4), for any driver. Each selected thruster in turn gets a small positive thrust
along its own ``direction`` (``--thrust-fraction`` of the curve's full forward thrust, through
the station's inverse curve, so the vehicle file's ``reversed`` flag is honoured) while every
other thruster is neutral; commands are re-sent every 20 ms (ArduSub's RC overrides lapse), then
all are neutral for ``--pause``. An unhealthy driver, Ctrl-C, SIGTERM or any error stops the
test; neutral, disarm and neutral again are always the last commands.

What the vehicle did is reported where it is measured: the simulator's thrust and body wrench
with the sim driver, the servo outputs a MAVLink vehicle reports (SERVO_OUTPUT_RAW), and for
every driver a verdict from the vehicle's own response (:mod:`station.motor_verdict`: yaw, roll,
pitch, depth and DVL velocity against the file's prediction): "as the file says", "opposite" or
"unclear". Any "opposite" makes the exit code 1; ``--suggest`` prints the corrected ``reversed``
lines. Before each spin the vehicle gets up to ``--settle`` seconds more of neutral to calm
down (yaw, roll and pitch rates). With a MAVLink vehicle the parameter check of ``vehicle-params`` is printed first, as a
warning: the motor test is how a wrong file is confirmed in the water.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from drivers import Driver, DriverError, create_driver
from station.cli.app import app
from station.cli.common import EXIT_FAILURE, EXIT_OK, bad_input, config_error, could_not_start, stop_on_signals
from station.clock import Clock, RealClock
from station.config.base import ConfigError
from station.config.station import load_station
from station.logging.writer import LogWriteError
from station.motor_test import (
    SIGNAL_REASON,
    THRUST_FRACTION_MAX,
    MotorTest,
    MotorTestLog,
    MotorTestSettings,
    ThrusterResult,
    check_settings,
    select_thrusters,
)
from vehicle.params import VehicleParams


class _Interrupted(Exception):
    """Ctrl-C or SIGTERM while waiting (connecting, asking): nothing spins yet."""


def _confirm(question: str) -> bool:
    typer.echo(f"{question} [y/N] ", nl=False)
    answer = sys.stdin.readline() if sys.stdin is not None and not sys.stdin.closed else ""
    return answer.strip().lower() in ("y", "yes")


def _link_label(name: str, settings: dict[str, Any]) -> str:
    where = settings.get("connection") or settings.get("channel")
    return f"{name} ({where})" if where else name


@app.command("motor-test")
def motor_test_command(
    config: Annotated[str, typer.Option("--config", help="Station file (configs/station/*.toml).")],
    thruster: Annotated[list[str] | None, typer.Option(
        "--thruster", help="Thruster NAME or 1-based INDEX (vehicle-file order); repeat it; default all.")] = None,
    thrust_fraction: Annotated[float, typer.Option(
        "--thrust-fraction", help=f"Fraction of full forward thrust, (0, {THRUST_FRACTION_MAX}].")] = 0.1,
    seconds: Annotated[float, typer.Option("--seconds", help="Seconds of spin per thruster.")] = 1.5,
    pause: Annotated[float, typer.Option("--pause", help="Seconds of neutral after each thruster.")] = 1.0,
    settle: Annotated[float, typer.Option(
        "--settle",
        help="At most this many more seconds of neutral before a spin, until the yaw, roll and pitch rates are calm.")] = 3.0,
    suggest: Annotated[bool, typer.Option("--suggest", help="Print the corrected `reversed` lines of every 'opposite'.")] = False,
    out: Annotated[Path | None, typer.Option("--out", help="Log the test to this MCAP file.")] = None,
    yes: Annotated[bool, typer.Option("--yes", help="Do not ask before spinning.")] = False,
) -> None:
    """Spin one thruster at a time at low thrust, through the station's driver: checks wiring and
    the vehicle file's `reversed` flags before a dive."""
    try:
        settings = check_settings(thrust_fraction, seconds, pause, settle)
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    try:
        resolved = load_station(config)
    except ConfigError as exc:
        raise config_error(exc) from None
    params = resolved.vehicle.to_params()
    try:
        indices = select_thrusters(params, thruster or [])
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    driver_settings = dict(resolved.driver_settings)
    if resolved.driver_name == "sim":
        driver_settings["lockstep"] = False  # real time on the RealClock, as an operator sees it
    clock = RealClock()
    try:
        driver = create_driver(resolved.driver_name, driver_settings, vehicle=params, now=clock.now)
    except (ValueError, DriverError) as exc:
        raise bad_input(f"{resolved.path}: driver: {exc}") from None
    if getattr(getattr(driver, "settings", None), "output", None) == "manual_control":
        raise bad_input(f"{resolved.path}: driver.output = 'manual_control': ArduSub's mixer allocates a wrench and "
                        "cannot spin one thruster alone; motor-test needs output = 'passthrough'")
    label = _link_label(resolved.driver_name, driver_settings)
    log = None
    if out is not None:
        try:
            log = MotorTestLog(out, clock, [t.name for t in params.thrusters], {
                "vehicle": params.name, "driver": label, "station": str(resolved.path),
                "thrusters": ",".join(params.thrusters[i].name for i in indices),
                "thrust_fraction": str(settings.thrust_fraction), "seconds": str(settings.seconds),
                "pause_s": str(settings.pause_s)})
        except LogWriteError as exc:  # a full disk: not the user's input, and nothing has spun
            raise could_not_start(f"{exc}; nothing was armed") from None
        except OSError as exc:
            raise bad_input(f"--out {out}: {exc}") from None
    code = _run(driver, clock, params, settings, indices, log, f"spin thrusters on {params.name} via {label}?", yes,
                suggest=str(resolved.vehicle_path) if suggest else None)
    if code != EXIT_OK:
        raise typer.Exit(code)


def _run(driver: Driver, clock: Clock, params: VehicleParams, settings: MotorTestSettings, indices: list[int],
         log: MotorTestLog | None, question: str, yes: bool, suggest: str | None = None) -> int:
    """Open, ask, arm, spin, and always neutral, disarm, close; returns the exit code."""
    test = MotorTest(driver, clock, params, settings, log=log)
    waiting = [True]  # a signal while connecting or asking interrupts the wait at once
    opened = [False]

    def on_signal() -> None:
        test.request_stop(SIGNAL_REASON)
        if waiting[0]:
            raise _Interrupted

    def session() -> int:
        try:
            driver.open()
        except (DriverError, OSError) as exc:
            typer.echo(f"rov-station: could not connect: {exc}", err=True)
            return EXIT_FAILURE
        opened[0] = True
        _warn_vehicle_check(driver, clock)
        names = ", ".join(params.thrusters[i].name for i in indices)
        typer.echo(f"motor test: {names} at {test.thrust_n:.1f} N ({settings.thrust_fraction:g} of full forward "
                   f"thrust), {settings.seconds:g} s each, {settings.pause_s:g} s neutral after each")
        if not yes and not _confirm(question):
            typer.echo("aborted: nothing spun")
            test.event("info", "operator declined: nothing spun")
            return EXIT_FAILURE
        waiting[0] = False
        try:
            test.arm()
        except DriverError as exc:
            typer.echo(f"rov-station: arming failed: {exc}", err=True)
            return EXIT_FAILURE
        results[:] = test.run(indices)
        return EXIT_OK

    code, problems = EXIT_FAILURE, []
    results: list[ThrusterResult] = []
    with stop_on_signals(on_signal):  # also through the clean-up: a second Ctrl-C cannot cut it short
        try:
            code = session()
        except _Interrupted:
            typer.echo("rov-station: aborted by signal before anything spun", err=True)
        except Exception as exc:  # neutral and disarm below, then the reason
            test.request_stop(f"{type(exc).__name__}: {exc}")
        finally:
            waiting[0] = False
            problems = test.finish() if opened[0] else []
            try:
                driver.close()
            finally:
                if log is not None:
                    log.close()
    code = _report(test, problems, code)
    return _verdicts(results, code, suggest)


def _warn_vehicle_check(driver: Driver, clock: Clock) -> None:
    """A MAVLink vehicle's parameters against the file, as a warning (the station would refuse to arm)."""
    wait = getattr(driver, "wait_params", None)
    if not callable(wait):
        return
    wait(5.0)
    for blocker in driver.health(clock.now()).arm_blockers:
        typer.echo(f"warning: the station would refuse to arm: {blocker}", err=True)


def _verdicts(results: list[ThrusterResult], code: int, suggest: str | None) -> int:
    """The verdict of each thruster, the corrected lines with --suggest; 1 on any "opposite"."""
    judged = [r for r in results if r.verdict is not None]
    if not judged:
        return code
    typer.echo("verdicts: " + ", ".join(f"{r.name} {r.verdict.verdict}" for r in judged if r.verdict is not None))
    opposite = [r for r in judged if r.opposite]
    if opposite:
        typer.echo(f"rov-station: {len(opposite)} thruster(s) pushed opposite to the vehicle file: "
                   + ", ".join(r.name for r in opposite), err=True)
        if suggest is not None:
            typer.echo(f"suggested [[thrusters]] lines for {suggest}:")
            for r in opposite:
                typer.echo(f"  {r.corrected_line}")
        return EXIT_FAILURE
    return code


def _report(test: MotorTest, problems: list[str], code: int) -> int:
    """Print what went wrong and how it ended; the exit code (1 on any problem or stop)."""
    for problem in problems:
        typer.echo(f"rov-station: {problem}", err=True)
    if test.stop_reason is not None and (test.arm_attempted or test.stop_reason != SIGNAL_REASON):
        typer.echo(f"rov-station: motor test stopped: {test.stop_reason}", err=True)
    if test.stop_reason is not None or problems:
        code = EXIT_FAILURE
    if test.arm_attempted:
        ending = "neutral and disarmed" if not problems else "neutral sent; make sure the vehicle is disarmed"
        typer.echo(f"motor test {'done' if code == EXIT_OK else 'ended'}: {ending}")
    return code


if __name__ == "__main__":  # python -m station.cli.motor_test --config ... (before it is registered in app.py)
    typer.run(motor_test_command)
