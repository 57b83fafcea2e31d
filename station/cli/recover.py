"""``rov-station recover IN.mcap OUT.mcap``: rescue a run log whose process was killed."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from station.cli.app import app
from station.cli.common import bad_input


@app.command("recover")
def recover_command(
    src: Annotated[Path, typer.Argument(help="The truncated .mcap of a killed run.")],
    dst: Annotated[Path, typer.Argument(help="Where to write the re-indexed copy.")],
) -> None:
    """Copy every complete record of a truncated log into a fresh, indexed MCAP file."""
    from station.logging.reader import RunLogError, recover

    try:
        n = recover(src, dst)
    except (RunLogError, OSError) as exc:
        raise bad_input(str(exc)) from None
    typer.echo(f"recovered {n} messages into {dst}")
