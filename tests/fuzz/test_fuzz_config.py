"""Configuration files fuzzed (hypothesis): whatever a file holds, loading it gives a valid
configuration or a ConfigError whose every line names the file, a key and what was expected;
never another exception (a traceback at the user)."""

from __future__ import annotations

import copy
import tempfile
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from station.cli.check_config import check_file
from station.config.base import ConfigError
from station.config.faults import load_faults
from station.paths import config_dir

KINDS = ("vehicles", "controllers", "missions", "station")
SHIPPED = {kind: sorted((config_dir() / kind).glob("*.toml")) for kind in KINDS}
FAULTS_EXAMPLE = {"faults": {"seed": 3, "fault": [{"kind": "stale", "signal": "depth", "start_s": 5.0, "duration_s": 2.0},
                                                  {"kind": "link_down", "start_s": 9.0}],
                             "random": {"kinds": ["nan:heading", "read_error"], "until_s": 100.0}}}
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

leaf = st.one_of(
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.booleans(),
    st.lists(st.one_of(st.floats(allow_nan=True), st.integers(-5, 5)), max_size=9),
    st.dictionaries(st.text(min_size=1, max_size=6), st.integers(-3, 3), max_size=3),
)


@pytest.fixture(scope="module")
def folder() -> Iterator[Path]:
    """One folder per kind (check-config tells the kind by the folder), reused by every example."""
    with tempfile.TemporaryDirectory() as tmp:
        for kind in KINDS:
            (Path(tmp) / kind).mkdir()
        yield Path(tmp)


def check(path: Path, loader=check_file) -> None:
    try:
        loader(path)
    except ConfigError as exc:
        lines = str(exc).splitlines()
        assert lines, "an empty error"
        for line in lines:
            assert line.startswith(f"{path}: ") or line.startswith("command line: "), line
            assert " = " in line and ": " in line[len(str(path)) + 2:], line


def paths_of(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into a parsed TOML document (tables, arrays, leaves)."""
    out = []
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else []
    for key, value in items:
        out.append((*prefix, key))
        out.extend(paths_of(value, (*prefix, key)))
    return out


def mutate(doc: dict, data: st.DataObject) -> dict:
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        paths = paths_of(doc)
        op = data.draw(st.sampled_from(["replace", "delete", "add"] if paths else ["add"]), label="op")
        if op == "add":
            tables = [p for p in paths if isinstance(get(doc, p), dict)]
            where = data.draw(st.sampled_from([(), *tables]), label="table")
            get(doc, where)[data.draw(st.text(min_size=1, max_size=8), label="key")] = data.draw(leaf, label="value")
            continue
        path = data.draw(st.sampled_from(paths), label="path")
        parent = get(doc, path[:-1])
        if op == "delete":
            del parent[path[-1]]
        else:
            parent[path[-1]] = data.draw(leaf, label="value")
    return doc


def get(doc: Any, path: tuple) -> Any:
    for key in path:
        doc = doc[key]
    return doc


@FUZZ
@given(kind=st.sampled_from(KINDS), content=st.binary(max_size=300))
def test_arbitrary_bytes_as_any_kind_of_config(folder, kind, content):
    path = folder / kind / "fuzzed.toml"
    path.write_bytes(content)
    check(path)


@FUZZ
@given(kind=st.sampled_from(KINDS), text=st.text(alphabet=st.sampled_from('[]=."\'#\n abcdefgkmnorstuvy_0123456789-+e,{}'),
                                                  max_size=200))
def test_toml_like_text_as_any_kind_of_config(folder, kind, text):
    path = folder / kind / "fuzzed.toml"
    path.write_text(text)
    check(path)


@FUZZ
@given(kind=st.sampled_from(KINDS), data=st.data())
def test_shipped_files_with_mutated_values_keys_and_tables(folder, kind, data):
    source = data.draw(st.sampled_from(SHIPPED[kind]), label="file")
    doc = mutate(tomllib.loads(source.read_text()), data)
    path = folder / kind / source.name  # names in a station file resolve to the shipped ones
    path.write_text(tomli_w.dumps(doc))
    check(path)


@FUZZ
@given(data=st.data())
def test_fault_plans_mutated(folder, data):
    path = folder / "faults.toml"
    path.write_text(tomli_w.dumps(mutate(FAULTS_EXAMPLE, data)))
    check(path, loader=load_faults)


def test_the_fuzzing_reaches_valid_files_too(folder):
    """The unmutated shipped files load (so the fuzzed cases start from valid ones)."""
    for kind in KINDS:
        for source in SHIPPED[kind]:
            assert check_file(source)
    path = folder / "faults.toml"
    path.write_text(tomli_w.dumps(FAULTS_EXAMPLE))
    assert load_faults(path)["seed"] == 3
