"""The operator's side of the station: one command path (commands.py), the line console
(console.py), the terminal's status panel and single keys (panel.py). Rules: docs/operator.md."""

from station.operator.commands import Outcome, Request, Ticket
from station.operator.console import HELP, line_console, parse_command

__all__ = ["HELP", "Outcome", "Request", "Ticket", "line_console", "parse_command"]
