"""``rov-station recover IN.mcap OUT.mcap``: rescue a run log whose process was killed."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from station.cli.app import app
from station.cli.common import bad_input, check_out_file


@app.command("recover")
def recover_command(
    src: Annotated[Path, typer.Argument(help="The truncated .mcap of a killed run.")],
    dst: Annotated[Path, typer.Argument(help="Where to write the re-indexed copy.")],
) -> None:
    """Copy every complete record of a truncated log into a fresh, indexed MCAP file."""
    from station.logging.reader import RunLogError, recover

    if not src.is_file():
        raise bad_input(f"{src}: {'is a folder' if src.is_dir() else 'no such file'}; expected the .mcap of a killed run")
    if dst.exists():
        raise bad_input(f"{dst}: exists; recover writes a new file (choose another OUT)")
    check_out_file(dst, "OUT")
    try:
        n = recover(src, dst)
    except (RunLogError, OSError) as exc:
        dst.unlink(missing_ok=True)  # never leave a half-written copy behind
        raise bad_input(str(exc)) from None
    if n == 0:
        dst.unlink(missing_ok=True)
        raise bad_input(f"{src}: no complete message in it, nothing to recover ({dst} not written)")
    typer.echo(f"recovered {n} messages into {dst}")
