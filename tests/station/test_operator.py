import io
import math
import re
import threading

import pytest

from station.operator import line_console, parse_command
from station.operator.commands import Request


def test_simple_commands():
    assert parse_command("arm") == Request("arm", source="console")
    assert parse_command("  E ", source="live") == Request("estop", source="live")
    assert parse_command("take").kind == "take"
    assert parse_command("reset").kind == "reset_estop"
    assert parse_command("") is None


def test_setpoints_in_si_with_heading_in_degrees():
    req = parse_command("depth 1.5 heading 90")
    assert req.kind == "setpoint"
    north, east, depth, heading = req.targets
    assert north is None and east is None and depth == 1.5
    assert heading == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("line,fragment", [
    ("depth", "pairs"), ("depth x", "expected a number"), ("depth -1", "0 to 300"),
    ("depth nan", "finite"), ("fly 3", "unknown command"), ("depth 1 pitch 3", "'pitch'"),
    ("north 1e9", "north 1e+09 m: expected within +-1000 m"), ("east -5000", "east"),
])
def test_bad_lines_say_what_was_expected(line, fragment):
    with pytest.raises(ValueError, match=re.escape(fragment)):
        parse_command(line)


def test_mission_by_name_loads_the_file():
    assert parse_command("mission paper_yaw").mission.name == "paper_yaw"


def test_words_may_be_separated_by_equals_or_commas():
    req = parse_command("depth=1.5,heading=90")
    assert req.targets[2] == 1.5 and req.targets[3] == pytest.approx(math.pi / 2)


def test_console_submits_good_lines_and_refuses_bad_ones_with_the_reason():
    got, said = [], []
    thread = line_console(io.StringIO("arm\nbogus\ndepth 2\n"), got.append, said.append, threading.Event())
    thread.join(timeout=5)
    assert [r.kind for r in got] == ["arm", "setpoint"]
    assert all(r.source == "console" for r in got)
    assert any(s.startswith("refused: bogus:") and "unknown command" in s for s in said)
