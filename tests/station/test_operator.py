import io
import math
import threading

import pytest

from station.loop import Request
from station.operator import console, parse_command


def test_simple_commands():
    assert parse_command("arm") == Request("arm")
    assert parse_command("  E ") == Request("estop")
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
])
def test_bad_lines_say_what_was_expected(line, fragment):
    with pytest.raises(ValueError, match=fragment):
        parse_command(line)


def test_mission_by_name_loads_the_file():
    assert parse_command("mission paper_yaw").mission.name == "paper_yaw"


def test_console_submits_good_lines_and_reports_bad_ones():
    got, said = [], []
    thread = console(io.StringIO("arm\nbogus\ndepth 2\n"), got.append, said.append, threading.Event())
    thread.join(timeout=5)
    assert [r.kind for r in got] == ["arm", "setpoint"]
    assert any(s.startswith("error:") and "bogus" in s for s in said)
