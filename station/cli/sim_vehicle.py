"""``rov-station sim-vehicle``: simulated vehicles that speak a real wire protocol, each in its own
process, for hardware-in-the-loop runs of the station.

``sim-vehicle mavlink`` runs the simulator behind an ArduSub-like MAVLink endpoint
(:mod:`sim.ardusub`). Other wire vehicles (CAN) add their commands to :data:`sim_vehicle_app`.

Time: ``--speed X`` runs X simulated seconds per wall second (default 1: a station on the
other end runs in wall time, so anything else only suits scripted peers). ``--realtime``
keeps sim time locked to the wall clock: a vehicle that falls behind runs its missed loops
back to back. Without it a backlog over 0.25 s is dropped and sim time slips (counted and
printed at exit) instead of bursting.
"""

from __future__ import annotations

import math
import threading
from typing import Annotated

import typer

from station.cli.app import app
from station.cli.common import (
    EXIT_FAILURE,
    SimScaleOption,
    bad_input,
    flown_vehicle,
    positive_seconds,
    stop_on_signals,
)

sim_vehicle_app = typer.Typer(
    name="sim-vehicle",
    help="Simulated vehicles on a real wire (MAVLink, CAN), each in its own process.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: no "<bool>" type column beside flags, one-line usage errors
)


@sim_vehicle_app.callback()
def _group() -> None:
    """Simulated vehicles on a real wire (MAVLink, CAN), each in its own process."""


@sim_vehicle_app.command("mavlink")
def mavlink_vehicle(
    vehicle: Annotated[str, typer.Option("--vehicle", help="Vehicle file or shipped name.")],
    connect: Annotated[
        str | None,
        typer.Option("--connect", help="Go to the station: udpout:HOST:PORT (BlueOS GCS Client Link), tcp:HOST:PORT "
                     "or serial:DEVICE[:BAUD]."),
    ] = None,
    listen: Annotated[
        str | None,
        typer.Option("--listen", help="Listen for the station: udpin:HOST:PORT or tcpin:HOST:PORT (port 0: ephemeral)."),
    ] = None,
    realtime: Annotated[bool, typer.Option("--realtime", help="Lock sim time to the wall clock (catch up when late).")] = False,
    speed: Annotated[float, typer.Option("--speed", help="Sim seconds per wall second.")] = 1.0,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the simulator's random streams.")] = 0,
    frame_config: Annotated[
        int | None, typer.Option("--frame-config", help="FRAME_CONFIG: 1 VECTORED (6), 2 VECTORED_6DOF (8).")
    ] = None,
    gcs_sysid: Annotated[int, typer.Option("--gcs-sysid", help="SYSID_MYGCS.")] = 255,
    passthrough: Annotated[
        bool, typer.Option("--passthrough", help="SERVOn_FUNCTION = RCINn: thrusters follow RC overrides.")
    ] = False,
    servo_thrusters: Annotated[
        str | None,
        typer.Option("--servo-thrusters",
                    help="Wiring: the thruster (1-based, in motor n's place) on SERVO1, SERVO2, ... e.g. 1,2,3,4,5,6,7,8."),
    ] = None,
    mot_directions: Annotated[
        str | None,
        typer.Option("--mot-directions", help="MOT_1..n_DIRECTION, e.g. -1,-1,-1,-1,-1,1,1,-1 (default: all +1, as ArduSub ships)."),
    ] = None,
    pilot_gain: Annotated[float, typer.Option("--pilot-gain", help="JS_GAIN_DEFAULT.")] = 0.5,
    fs_gcs_enable: Annotated[int, typer.Option("--fs-gcs-enable", help="FS_GCS_ENABLE 0..4.")] = 2,
    fs_gcs_timeout: Annotated[float, typer.Option("--fs-gcs-timeout", help="FS_GCS_TIMEOUT (s).")] = 5.0,
    fs_pilot_input: Annotated[int, typer.Option("--fs-pilot-input", help="FS_PILOT_INPUT 0..2.")] = 2,
    fs_pilot_timeout: Annotated[float, typer.Option("--fs-pilot-timeout", help="FS_PILOT_TIMEOUT (s).")] = 3.0,
    signing_key: Annotated[
        str | None, typer.Option("--signing-key", help="MAVLink 2 signing key file (raw, hex or passphrase).")
    ] = None,
    start_depth: Annotated[float, typer.Option("--start-depth", help="Initial depth (m).")] = 0.0,
    start_heading_deg: Annotated[float, typer.Option("--start-heading-deg", help="Initial heading (deg).")] = 0.0,
    plant: Annotated[str, typer.Option("--plant", help="6dof or 4dof.")] = "6dof",
    sim_scale: SimScaleOption = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Stop after this many sim seconds.")] = None,
) -> None:
    """An ArduSub-like vehicle (system 1, MAV_TYPE_SUBMARINE) on UDP, TCP or a serial port. Its
    thrusters push as ArduSub's frame table times its MOT_n_DIRECTION; the vehicle file gives only
    the physics (mass, damping, thrust curve, thruster positions)."""
    from drivers.mavlink.signing import load_signing_key
    from drivers.mavlink.wire import parse_endpoint
    from drivers.messages import DriverError
    from sim.ardusub.failsafe import FailsafeSettings
    from sim.ardusub.frame_plant import build_plant
    from sim.ardusub.mixer import FRAME_NAMES
    from sim.ardusub.runner import VehicleSocket, run_vehicle
    from sim.ardusub.settings import ArduSubSettings, passthrough_functions
    from sim.ardusub.vehicle import ArduSubVehicle

    if connect and listen:
        raise bad_input("--connect and --listen: expected one of them, not both")
    try:
        spec = parse_endpoint(listen or connect or "udpout:127.0.0.1:14550")
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    if listen and not spec.listens:
        raise bad_input(f"--listen {listen}: expected udpin:HOST:PORT or tcpin:HOST:PORT")
    if connect and spec.listens:
        raise bad_input(f"--connect {connect}: expected udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE[:BAUD]")
    if not (math.isfinite(speed) and speed > 0):
        raise bad_input(f"--speed {speed}: expected sim seconds per wall second > 0")
    positive_seconds("--duration", duration)
    if realtime and speed != 1.0:
        raise bad_input(f"--realtime with --speed {speed}: real time is speed 1")
    params = flown_vehicle(vehicle, sim_scale)
    n = params.n_thrusters
    frame = frame_config if frame_config is not None else (2 if n == 8 else 1)
    wiring = _int_list("--servo-thrusters", servo_thrusters)
    directions = _int_list("--mot-directions", mot_directions)
    try:
        key = load_signing_key(signing_key) if signing_key else None
        settings = ArduSubSettings(
            gcs_system_id=gcs_sysid,
            frame_config=frame,
            pilot_gain=pilot_gain,
            failsafe=FailsafeSettings(
                gcs_enable=fs_gcs_enable, gcs_timeout_s=fs_gcs_timeout,
                pilot_input=fs_pilot_input, pilot_timeout_s=fs_pilot_timeout,
            ),
            servo_functions=passthrough_functions(n) if passthrough else None,
            wiring=None if wiring is None else tuple(t - 1 for t in wiring),
            motor_directions=None if directions is None else tuple(directions),
        )
        sim = build_plant(
            params, frame, settings.resolved_motor_directions(), seed=seed, model=plant,
            initial_eta=(0.0, 0.0, start_depth, 0.0, 0.0, math.radians(start_heading_deg)),
        )
        autopilot = ArduSubVehicle(sim, settings, signing_key=key)
        vsock = VehicleSocket(spec)
    except (ValueError, DriverError) as exc:
        raise bad_input(str(exc)) from None
    except OSError as exc:
        what = "cannot open" if spec.mode == "serial" else "cannot bind"
        raise bad_input(f"{spec}: {what} ({exc.strerror or exc})") from None
    host, port = vsock.local_address
    where = f"{spec.mode}:{host}:{port}" if spec.listens else str(spec)
    outputs = f"{'RCIN passthrough' if passthrough else 'motors'}, MOT_n_DIRECTION {list(autopilot.motor_directions)}"
    typer.echo(
        f"sim-vehicle mavlink: ArduSub system {settings.system_id} {FRAME_NAMES[frame]} ({params.name}, {outputs}) "
        f"on {where}, GCS system {gcs_sysid}, speed {speed:g}{', signed' if key else ''}",
        err=False,
    )
    stop = threading.Event()
    try:
        with stop_on_signals(stop.set):
            stats = run_vehicle(autopilot, vsock, speed=speed, realtime=realtime, stop=stop, duration_s=duration)
    except Exception as exc:  # the vehicle process must say why it died
        typer.echo(f"rov-station: sim-vehicle mavlink failed: {exc}", err=True)
        raise typer.Exit(EXIT_FAILURE) from None
    finally:
        vsock.close()
    typer.echo(
        f"sim-vehicle mavlink: stopped after {stats.sim_time_s:.1f} s sim / {stats.wall_time_s:.1f} s wall, "
        f"{stats.loops} loops, {stats.slips} slips; armed={autopilot.armed} mode={autopilot.mode_name}; "
        + ", ".join(f"{k} {v}" for k, v in sorted(stats.counters.items()))
    )


def _int_list(option: str, text: str | None) -> list[int] | None:
    if text is None:
        return None
    try:
        return [int(part) for part in text.split(",")]
    except ValueError:
        raise bad_input(f"{option} {text}: expected comma-separated integers") from None


app.add_typer(sim_vehicle_app, name="sim-vehicle")

if __name__ == "__main__":  # python -m station.cli.sim_vehicle mavlink ... also works
    sim_vehicle_app()
