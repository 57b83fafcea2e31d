"""``rov-station gamepad [--index N] [--seconds S]``: name the pad and print every axis and
button event it sends, to check a mapping file's numbers (configs/gamepads) against a pad."""

from __future__ import annotations

import time
from typing import Annotated

import typer

from station.cli.app import app
from station.cli.common import EXIT_FAILURE, bad_input


@app.command("gamepad")
def gamepad_command(
    index: Annotated[int, typer.Option("--index", help="Joystick index (0 = the first pad).")] = 0,
    seconds: Annotated[float, typer.Option("--seconds", help="How long to print events.")] = 30.0,
) -> None:
    """Print a gamepad's events (axis numbers and values, button numbers) for a while."""
    from station.gamepad.input import GamepadError, PygameSource

    if index < 0:
        raise bad_input(f"--index {index}: expected a joystick index >= 0")
    if not seconds > 0:
        raise bad_input(f"--seconds {seconds}: expected a positive number of seconds")
    try:
        source = PygameSource(index)
    except GamepadError as exc:
        typer.echo(f"rov-station: error: --index {index}: {exc}", err=True)
        raise typer.Exit(EXIT_FAILURE) from None
    joystick = source.joystick
    typer.echo(f"gamepad {index}: {source.name}: {joystick.get_numaxes()} axes, {joystick.get_numbuttons()} buttons; "
               f"move each stick and press each button (Ctrl-C ends)")
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            for ev in source.poll():
                if ev.kind == "axis":
                    if abs(ev.value) > 0.2:
                        typer.echo(f"axis {ev.index} = {ev.value:+.2f}")
                elif ev.kind in ("button_down", "button_up"):
                    typer.echo(f"button {ev.index} {'down' if ev.kind == 'button_down' else 'up'}")
                else:
                    typer.echo(f"device {ev.kind}")
            time.sleep(0.01)
    except KeyboardInterrupt:
        pass
    finally:
        source.close()
