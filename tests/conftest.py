"""The whole suite's rules: nothing read outside the repository, and how pytest-xdist shares
the tests between its workers (README "Tests").

**Outside the repository.** An audit hook refuses, in this process, any file opened or
listed under a folder beside the repository (``../shared``, another checkout): every clone
must run every test. Folders beside it that hold the interpreter, the temporary directory,
the home directory or a dot-folder (``~/.cache``) are allowed. Subprocesses are not watched:
what they read comes from the arguments the tests give them.

**Two workers.** With pytest-xdist installed (the test extra) the suite runs on ``WORKERS``
processes, ``--dist loadgroup``, unless the command line says ``-n`` (``-n 0``: one process,
as without xdist). Each group goes to one worker as a whole. Every module is its own group
(so its module-scoped fixtures are built once) but ``SPLIT``'s, whose tests go one by one.
Groups go out longest first (``SLOW_FIRST``, measured), so that the last one does not start
when the other worker is idle.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
WORKERS = 2  # the project's machines have 2 cores; more workers only fight over them

# Measured with --durations (2026-12-22, the suite on its 2 workers at load 2-3, wall s per
# module): the modules of about 20 s or more, longest first; the rest follow in collection order.
SLOW_FIRST = (
    "tests/station/review/test_results.py",  # 73 s (before its 5.5 s missions)
    "tests/drivers/mavlink/test_mav_closed_loop.py",  # 48 s: its flights at 1x
    "tests/sweep/test_sweep.py",  # 46 s, its tests one by one (SPLIT)
    "tests/identify/test_loop_closes.py",  # 43 s
    "tests/station/test_rehearsals.py",  # 37 s, mostly waiting on real-time runs
    "tests/identify/test_cli.py",  # 37 s (SPLIT)
    "tests/station/test_cli_errors.py",  # 33 s
    "tests/station/test_cli.py",  # 33 s
    "tests/station/review/test_tuning.py",  # 25 s
    "tests/drivers/socketcan/test_socketcan_closed_loop.py",  # 22 s at 1x
    "tests/station/test_motor_verdict.py",  # 21 s at 1x
    "tests/station/review/test_compare.py",  # 20 s
    "tests/soak/test_soak.py",  # 19 s
    "tests/station/test_incidents.py",  # 19 s
    "tests/identify/",
)
# Their tests' timeout: pyproject's 300 s is a hang detector; these take over a minute on a
# quiet machine and four times that beside other jobs (load 10 on 2 cores).
SLOW_TIMEOUT_S = 900
# Modules without module-scoped fixtures whose tests are long: each test its own group.
SPLIT = ("tests/sweep/test_sweep.py", "tests/identify/test_cli.py")
# (A session fixture shared by several modules would tie them to one worker; identify's recorded
# flights are shared between workers through a file lock instead, tests/shared_run.py.)


class ReadOutsideRepo(RuntimeError):
    """A test opened a file beside the repository (not an OSError: nothing swallows it)."""


def _forbidden_roots(repo: Path = REPO, places: list[str] | None = None) -> tuple[str, ...]:
    """The folders beside ``repo`` a test may not read: every sibling but the places the run
    needs (default: the interpreter's prefixes, the temp dir, home, sys.path)."""
    parent = repo.parent
    if parent == Path(parent.anchor):
        return ()  # a checkout at the top of the file system: nothing beside it to guard
    if places is None:
        places = [sys.prefix, sys.base_prefix, sys.exec_prefix, tempfile.gettempdir(), str(Path.home()), *sys.path]
    allowed = [Path(p).resolve() for p in places if p]
    roots = []
    try:
        siblings = list(parent.iterdir())
    except OSError:
        return ()
    for sibling in siblings:
        if sibling.name.startswith(".") or sibling.resolve() == repo.resolve():
            continue
        resolved = sibling.resolve()
        # A place the run needs (the venv, the temp dir and pytest's basetemp in it, home's
        # tool caches) or one inside it is allowed: a clone in /tmp has pytest's own
        # /tmp/pytest-of-USER beside it. ../shared, the project's own notes, never is.
        needed = any(a == resolved or resolved in a.parents or a in resolved.parents for a in allowed)
        if needed and sibling.name != "shared":
            continue
        roots.append(str(sibling) + os.sep)
        if str(resolved) != str(sibling):
            roots.append(str(resolved) + os.sep)
    return tuple(roots)


_FORBIDDEN = _forbidden_roots()
_violations: list[str] = []


def _audit(event: str, args: tuple) -> None:
    if event not in ("open", "os.listdir", "os.scandir") or not _FORBIDDEN or not args:
        return
    path = args[0]
    if isinstance(path, int) or path is None:
        return
    try:
        text = os.fsdecode(path)
    except TypeError:
        return
    if not os.path.isabs(text):
        text = os.path.abspath(text)
    text = os.path.normpath(text) + (os.sep if event != "open" else "")
    if text.startswith(_FORBIDDEN) or (text + os.sep).startswith(_FORBIDDEN):
        _violations.append(text)
        raise ReadOutsideRepo(f"a test read outside the repository {REPO}: {text} (ship what it needs in tests/data)")


sys.addaudithook(_audit)


@pytest.fixture(autouse=True)
def _nothing_read_outside_the_repo():
    before = len(_violations)
    yield
    assert len(_violations) == before, f"read outside the repository: {_violations[before:]}"


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """``-n WORKERS --dist loadgroup --no-loadscope-reorder`` unless -n was given (before
    xdist reads its options; an initial conftest's hook)."""
    if hasattr(config, "workerinput") or not config.pluginmanager.hasplugin("xdist"):
        return
    if getattr(config.option, "numprocesses", 0) is not None or config.getoption("usepdb", False):
        return
    config.option.numprocesses = WORKERS
    if config.option.dist == "no":
        config.option.dist = "loadgroup"
        config.option.loadscopereorder = False


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node) -> None:
    # a worker parses the command line again, where --dist is not: it is told to send its groups
    node.workerinput["rov_station_loadgroup"] = node.config.option.dist == "loadgroup"


def pytest_configure(config: pytest.Config) -> None:
    workerinput = getattr(config, "workerinput", None)
    if workerinput and workerinput.get("rov_station_loadgroup"):
        config.option.loadgroup = True


def _relative(item: pytest.Item) -> str:
    return item.nodeid.split("::", 1)[0]


def _rank(path: str) -> int:
    for i, prefix in enumerate(SLOW_FIRST):
        if path.startswith(prefix):
            return i
    return len(SLOW_FIRST)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    grouped = config.pluginmanager.hasplugin("xdist")
    for item in items:
        if grouped and item.get_closest_marker("xdist_group") is None:
            path = _relative(item)
            group = item.nodeid if path in SPLIT else path
            item.add_marker(pytest.mark.xdist_group(group))
    for item in items:
        if _rank(_relative(item)) < len(SLOW_FIRST) and item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT_S))
    # stable: within a rank the collection order stays (modules and their fixtures together)
    items.sort(key=lambda item: _rank(_relative(item)))

