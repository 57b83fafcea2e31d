"""The suite's own rules (tests/conftest.py): a read beside the repository is refused, and the
condition wait returns as soon as its condition holds."""

from __future__ import annotations

import os
import sys
import time

import pytest

from tests.waiting import wait_until


def _rules():
    for plugin in sys.modules.values():
        if getattr(plugin, "__file__", None) and plugin.__file__.endswith(os.path.join("tests", "conftest.py")) \
                and hasattr(plugin, "_audit"):
            return plugin
    raise AssertionError("tests/conftest.py is not loaded")


def test_a_file_beside_the_repository_is_refused(tmp_path, monkeypatch):
    rules = _rules()
    beside = tmp_path / "shared"
    beside.mkdir()
    (beside / "dive.tlog").write_bytes(b"x")
    monkeypatch.setattr(rules, "_FORBIDDEN", (str(beside) + os.sep,))
    before = len(rules._violations)
    try:
        with pytest.raises(rules.ReadOutsideRepo, match="outside the repository"):
            (beside / "dive.tlog").read_bytes()
        with pytest.raises(rules.ReadOutsideRepo):
            os.listdir(beside)
        assert (tmp_path / "other.txt").write_text("fine") == 4  # elsewhere: allowed
    finally:
        seen = rules._violations[before:]
        del rules._violations[before:]  # this test's own refusals are not a failure of it
    assert len(seen) == 2 and all(str(beside) in s for s in seen)


def test_the_repository_guards_its_real_neighbours():
    rules = _rules()
    for root in rules._FORBIDDEN:
        assert not root.startswith(str(rules.REPO) + os.sep)


def test_a_clone_in_the_temp_dir_keeps_pytests_basetemp_and_guards_shared(tmp_path):
    """A clone in /tmp has /tmp/pytest-of-USER beside it (pytest's and xdist's basetemp): a
    place the run needs; a ../shared beside it is still refused."""
    rules = _rules()
    for name in ("repo", "shared", "pytest-of-ci", "other"):
        (tmp_path / name).mkdir()
    roots = rules._forbidden_roots(tmp_path / "repo", places=[str(tmp_path)])
    assert roots == (str(tmp_path / "shared") + os.sep,)
    roots = rules._forbidden_roots(tmp_path / "repo", places=[])
    assert sorted(roots) == sorted(str(tmp_path / n) + os.sep for n in ("shared", "pytest-of-ci", "other"))


def test_wait_until_returns_the_first_true_value_and_gives_up_at_the_deadline():
    t0 = time.monotonic()
    assert wait_until(lambda: time.monotonic() - t0 > 0.05 and "done", 5.0) == "done"
    assert time.monotonic() - t0 < 2.0
    t1 = time.monotonic()
    calls = []
    assert wait_until(lambda: False, 0.1, every=lambda: calls.append(1)) is False
    assert 0.1 <= time.monotonic() - t1 < 2.0 and calls
