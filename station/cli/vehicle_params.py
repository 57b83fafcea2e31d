"""``rov-station vehicle-params --config FILE``: the vehicle's own parameters against the station's
files, without arming.

Connects as the station would (the ``[driver]`` table of FILE, which must be ``mavlink``), reads
FRAME_CONFIG, MOT_1..8_DIRECTION and SERVO1..8_FUNCTION (PARAM_REQUEST_READ with the driver's
retries and timeouts) and prints, per thruster, which way the vehicle file says a pulse above
1500 us pushes and which way the vehicle says it does (:mod:`drivers.mavlink.vehicle_check`),
then the corrected ``reversed`` lines for every thruster that pushes the other way round. It is
the check the station makes before it arms in passthrough (``Health.arm_blockers``); here
nothing spins and nothing is armed.

Exit codes: 0 the file agrees with the vehicle; 1 it does not, the parameters could not be read,
or the vehicle could not be reached; 2 bad input (the file, or a driver other than MAVLink).
"""

from __future__ import annotations

from typing import Annotated

import typer

from drivers import DriverError
from station.cli.app import app
from station.cli.common import EXIT_FAILURE, bad_input, config_error
from station.clock import RealClock
from station.config.base import ConfigError
from station.config.station import load_station

EXTRA_WAIT_S = 2.0  # beyond the driver's own retries x timeout


@app.command("vehicle-params")
def vehicle_params_command(
    config: Annotated[str, typer.Option("--config", help="Station file (configs/station/*.toml) with a MAVLink driver.")],
) -> None:
    """Read FRAME_CONFIG, MOT_n_DIRECTION and SERVOn_FUNCTION from the vehicle and compare them with
    the vehicle file's thruster directions, `reversed` flags and thruster_channels (nothing armed)."""
    try:
        resolved = load_station(config)
    except ConfigError as exc:
        raise config_error(exc) from None
    if resolved.driver_name != "mavlink":
        raise bad_input(f"{resolved.path}: driver.name = {resolved.driver_name!r}: vehicle-params reads an ArduSub "
                        "vehicle's parameters over MAVLink; expected driver.name = 'mavlink'")
    from drivers.mavlink import MavlinkDriver

    params = resolved.vehicle.to_params()
    clock = RealClock()
    try:
        driver = MavlinkDriver(dict(resolved.driver_settings), vehicle=params, now=clock.now)
    except (ValueError, DriverError) as exc:
        raise bad_input(f"{resolved.path}: driver: {exc}") from None
    settings = driver.settings
    try:
        driver.open()
    except (DriverError, OSError) as exc:
        typer.echo(f"rov-station: could not connect: {exc}", err=True)
        raise typer.Exit(EXIT_FAILURE) from None
    try:
        state = driver.wait_params(settings.param_timeout_s * settings.param_retries + EXTRA_WAIT_S)
        check = driver.vehicle_check(state)
    finally:
        driver.close()
    typer.echo(f"vehicle parameters ({settings.connection}, system {settings.target_system}):")
    for name, value in state.values.items():
        typer.echo(f"  {name} = {value:g}")
    vehicle_file = resolved.vehicle_path
    typer.echo(f"vehicle file {vehicle_file} ({params.name}), output = {settings.output}:")
    if state.missing:
        typer.echo(f"  {state.blocker()}")
    for line in check.lines():
        if not (state.missing and line.startswith("vehicle parameters not read")):
            typer.echo(f"  {line}")
    if settings.output == "passthrough" and check.corrected_lines():
        typer.echo(f"corrected [[thrusters]] lines for {vehicle_file}:")
        for line in check.corrected_lines():
            typer.echo(f"  {line}")
    if state.missing or not check.consistent:
        typer.echo("vehicle-params: the station would refuse to arm")
        raise typer.Exit(EXIT_FAILURE)
    typer.echo("vehicle-params: the vehicle file agrees with the vehicle")
