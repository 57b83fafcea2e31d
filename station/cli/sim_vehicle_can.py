"""``rov-station sim-vehicle can``: the simulated CAN vehicle (``configs/can/rov.dbc``) in its
own process, its bus served over the socketcand protocol on TCP, so a station reaches it
with python-can's ``socketcand`` interface across a process boundary:

    rov-station sim-vehicle can --vehicle bluerov2_heavy --serve 127.0.0.1:29536
    rov-station run --config can_sim

``--bus socketcan:vcan0`` puts the vehicle on a kernel CAN interface instead of a private
virtual bus (then a station on the same machine may also use ``interface = "socketcan"``).
While it runs, SIGUSR1 toggles a silent vehicle (it stops sending) and SIGUSR2 a leak, for
rehearsing the station's failsafes. SIGINT/SIGTERM: thrusters neutral, server closed.
"""

from __future__ import annotations

import errno
import math
import signal
import threading
import time
from pathlib import Path
from typing import Annotated

import typer

from station.cli.common import (
    EXIT_FAILURE,
    SimScaleOption,
    bad_input,
    flown_vehicle,
    positive_seconds,
    stop_on_signals,
)
from station.cli.sim_vehicle import sim_vehicle_app


def parse_serve(text: str) -> tuple[str, int] | None:
    """``HOST:PORT`` (port 0: ephemeral) or ``off``."""
    if text == "off":
        return None
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"--serve {text}: expected HOST:PORT (e.g. 127.0.0.1:29536) or off")
    return host, int(port)


def parse_bus(text: str) -> tuple[str, str | None]:
    """``virtual`` (a private in-process bus) or ``INTERFACE:CHANNEL`` (``socketcan:vcan0``)."""
    if text == "virtual":
        return "virtual", None
    interface, sep, channel = text.partition(":")
    if not sep or not interface or not channel:
        raise ValueError(f"--bus {text}: expected virtual or INTERFACE:CHANNEL (e.g. socketcan:vcan0)")
    return interface, channel


def start_problem(exc: BaseException, host: str, port: int, bus: str) -> str:
    """What stopped the vehicle from starting, with the address or bus it concerns."""
    code = getattr(exc, "errno", None)
    if code == errno.EADDRINUSE:
        return (f"socketcand port {host}:{port} is already in use (another sim-vehicle or socketcand?); "
                f"stop it or choose another --serve HOST:PORT (port 0: any free port)")
    if code == errno.EADDRNOTAVAIL:
        return f"--serve {host}:{port}: this machine has no such address"
    if code == errno.EAFNOSUPPORT:
        return f"--bus {bus}: this kernel has no SocketCAN support (Errno 97); use --bus virtual"
    if code == errno.ENODEV:
        return f"--bus {bus}: no such CAN interface (create it: ip link add dev vcan0 type vcan; ip link set up vcan0)"
    return f"{bus}, socketcand {host}:{port}: {exc}"


@sim_vehicle_app.command("can")
def can_vehicle(
    vehicle: Annotated[str, typer.Option("--vehicle", help="Vehicle file or shipped name.")],
    serve: Annotated[
        str, typer.Option("--serve", help="socketcand server HOST:PORT (port 0: ephemeral), or off.")
    ] = "127.0.0.1:29536",
    channel: Annotated[str, typer.Option("--channel", help="Bus name the socketcand server offers.")] = "rov0",
    bus: Annotated[str, typer.Option("--bus", help="virtual, or INTERFACE:CHANNEL such as socketcan:vcan0.")] = "virtual",
    dbc: Annotated[Path | None, typer.Option("--dbc", help="DBC file (default configs/can/rov.dbc).")] = None,
    esc: Annotated[str, typer.Option("--esc", help="Thruster input: dbc setpoint frames or dronecan RawCommand.")] = "dbc",
    command_timeout: Annotated[float, typer.Option("--command-timeout", help="No setpoints this long: neutral (s).")] = 0.5,
    heartbeat_timeout: Annotated[
        float, typer.Option("--heartbeat-timeout", help="No station heartbeat this long: disarm (s).")
    ] = 1.0,
    seed: Annotated[int, typer.Option("--seed", min=0, help="Seed of the simulator's random streams.")] = 0,
    start_depth: Annotated[float, typer.Option("--start-depth", help="Initial depth (m).")] = 0.0,
    start_heading_deg: Annotated[float, typer.Option("--start-heading-deg", help="Initial heading (deg).")] = 0.0,
    sim_scale: SimScaleOption = None,
    duration: Annotated[float | None, typer.Option("--duration", help="Stop after this many seconds.")] = None,
    status_delay: Annotated[
        float, typer.Option("--status-delay", help="First VEHICLE_STATUS this long after the station is first heard (s): a slow boot.")
    ] = 0.0,
) -> None:
    """A CAN-bus ROV behind rov.dbc, served over socketcand (TCP)."""
    import can

    from sim.can_vehicle import CanVehicleSettings
    from sim.can_vehicle import serve as serve_vehicle
    from sim.can_vehicle.protocol import DEFAULT_DBC
    from sim.can_vehicle.protocol import load as load_dbc

    try:
        address = parse_serve(serve)
        interface, bus_channel = parse_bus(bus)
    except ValueError as exc:
        raise bad_input(str(exc)) from None
    if address is None and bus_channel is None:
        raise bad_input("--serve off with --bus virtual: nothing could reach the vehicle; serve it or use a kernel bus")
    if esc not in ("dbc", "dronecan"):
        raise bad_input(f"--esc {esc}: expected dbc or dronecan")
    for name, value in (("--command-timeout", command_timeout), ("--heartbeat-timeout", heartbeat_timeout)):
        if not (math.isfinite(value) and value > 0):
            raise bad_input(f"{name} {value}: expected a positive number of seconds")
    positive_seconds("--duration", duration)
    if not (math.isfinite(status_delay) and status_delay >= 0):
        raise bad_input(f"--status-delay {status_delay}: expected zero or a positive number of seconds")
    dbc_path = dbc or DEFAULT_DBC
    if not dbc_path.is_file():
        raise bad_input(f"--dbc {dbc_path}: expected a DBC file")
    try:
        load_dbc(dbc_path)
    except Exception as exc:  # cantools raises several types, and UnicodeDecodeError on a binary file
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        reason = reason if reason.isprintable() and len(reason) <= 120 else type(exc).__name__
        raise bad_input(f"--dbc {dbc_path}: not a DBC file cantools can read ({reason})") from None
    params = flown_vehicle(vehicle, sim_scale)
    settings = CanVehicleSettings(dbc_path=dbc_path, command_timeout_s=command_timeout,
                                  heartbeat_timeout_s=heartbeat_timeout, thruster_input=esc,  # type: ignore[arg-type]
                                  status_delay_s=status_delay)
    host, port = address if address is not None else ("127.0.0.1", 0)
    try:
        served = serve_vehicle(
            params, host=host, port=port, channel=channel, seed=seed, settings=settings, interface=interface,
            bus_channel=bus_channel, initial_eta=(0.0, 0.0, start_depth, 0.0, 0.0, math.radians(start_heading_deg)),
            on_event=lambda text: typer.echo(f"sim-vehicle can: {text}"),
        )
    except (OSError, can.CanError, ValueError) as exc:
        typer.echo(f"rov-station: error: sim-vehicle can: cannot start: {start_problem(exc, host, port, bus)}", err=True)
        raise typer.Exit(EXIT_FAILURE) from None
    if address is None:
        served.server.stop()
    host, port = served.address
    where = f"socketcand {host}:{port} channel {channel}" if address is not None else "no socketcand server"
    typer.echo(
        f"sim-vehicle can: {params.name} ({params.n_thrusters} thrusters, ESC input {esc}) on {where}, "
        f"bus {bus}, DBC {dbc_path.name}, command timeout {command_timeout:g} s, heartbeat timeout "
        f"{heartbeat_timeout:g} s"
    )
    vehicle_obj = served.vehicle

    def toggle(attr: str) -> None:
        setattr(vehicle_obj, attr, not getattr(vehicle_obj, attr))
        typer.echo(f"sim-vehicle can: {attr} = {getattr(vehicle_obj, attr)}")

    stop = threading.Event()
    previous = {
        signal.SIGUSR1: signal.signal(signal.SIGUSR1, lambda *_: toggle("muted")),
        signal.SIGUSR2: signal.signal(signal.SIGUSR2, lambda *_: toggle("leak")),
    }
    start = time.monotonic()
    try:
        with stop_on_signals(stop.set):
            stop.wait(duration)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        served.stop()
    counts = ", ".join(f"{k} {v}" for k, v in sorted(vehicle_obj.counts.items()))
    typer.echo(
        f"sim-vehicle can: stopped after {time.monotonic() - start:.1f} s, sim {vehicle_obj.time_s:.1f} s, "
        f"{served.runner.reanchors} re-anchors; armed={vehicle_obj.armed}; {counts}"
    )


if __name__ == "__main__":  # python -m station.cli.sim_vehicle_can can ... (before the lead registers it)
    sim_vehicle_app()
