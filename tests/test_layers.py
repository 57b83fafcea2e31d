"""The packages point one way and no module imports itself in a circle (docs/architecture.md).

Every ``import`` and ``from ... import`` in station/, drivers/, sim/ and vehicle/ is read from
the source (ast), wherever it stands: at the top, inside a function (a deferred import hides
a dependency, it does not remove it) or under ``if TYPE_CHECKING``.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("station", "drivers", "sim", "vehicle")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def source_files(*packages: str) -> list[Path]:
    return sorted(p for package in packages for p in (ROOT / package).rglob("*.py"))


def imported_names(path: Path, package: str | None = None) -> Iterator[tuple[int, str]]:
    """(line, absolute module name) for every import statement in one file; ``package`` is
    the package relative imports start from (by default the file's own)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    if package is None:
        package = module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                stem = ".".join(base + ([node.module] if node.module else []))
            else:
                stem = node.module or ""
            for alias in node.names:  # `from a.b import c`: c is a module of a.b or a name in it
                yield node.lineno, f"{stem}.{alias.name}"


def known_modules() -> set[str]:
    return {module_name(p) for p in source_files(*PACKAGES)}


def import_graph() -> dict[str, set[str]]:
    """Module -> the modules of ours it imports.

    ``from pkg import mod`` is an edge to ``pkg.mod``; ``from pkg import name`` (a name that
    is not a module) an edge to ``pkg``; names that are not modules of ours are dropped."""
    modules = known_modules()
    graph: dict[str, set[str]] = {}
    for path in source_files(*PACKAGES):
        name = module_name(path)
        edges: set[str] = set()
        for _, target in imported_names(path):
            if target in modules:
                edges.add(target)
            elif target.rpartition(".")[0] in modules:  # `from module import name`
                edges.add(target.rpartition(".")[0])
        edges.discard(name)
        graph[name] = edges
    return graph


def violations(packages: tuple[str, ...], forbidden: tuple[str, ...], allowed: tuple[str, ...] = ()) -> list[str]:
    found = []
    for root in packages:
        for path in source_files(root) if (ROOT / root).is_dir() else [ROOT / f"{root}.py"]:
            for line, target in imported_names(path):
                top = target.split(".")[0]
                if top in forbidden and not any(target == a or target.startswith(a + ".") for a in allowed):
                    found.append(f"{path.relative_to(ROOT)}:{line}: imports {target}")
    return sorted(set(found))


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_wire_drivers_never_import_the_simulator() -> None:
    """The MAVLink and CAN drivers (and the protocol they implement) stand without sim/."""
    targets = ("drivers/mavlink", "drivers/socketcan", "drivers/base.py", "drivers/messages.py", "drivers/__init__.py")
    found = []
    for target in targets:
        path = ROOT / target
        for file in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            for line, name in imported_names(file):
                if name.split(".")[0] == "sim":
                    found.append(f"{file.relative_to(ROOT)}:{line}: imports {name}")
    assert found == []


def test_nothing_below_the_station_imports_it() -> None:
    assert violations(("drivers", "sim", "vehicle"), ("station",)) == []


def test_the_vehicle_vocabulary_imports_nothing_of_ours() -> None:
    assert violations(("vehicle",), ("station", "drivers", "sim")) == []


def test_the_simulator_uses_only_the_drivers_codecs() -> None:
    """A simulated vehicle speaks the drivers' protocol over the drivers' transports; it never
    reaches into a driver."""
    allowed = ("drivers.mavlink.wire", "drivers.mavlink.transport")
    assert violations(("sim",), ("drivers",), allowed=allowed) == []


def test_no_import_circle() -> None:
    assert cycles(import_graph()) == []


@pytest.mark.parametrize(
    ("graph", "expected"),
    [
        ({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}, [["a", "b", "c"]]),
        ({"a": {"b"}, "b": set(), "c": {"b"}}, []),
        ({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c"}}, [["a", "b"], ["c", "d"]]),
    ],
)
def test_the_cycle_finder_finds_circles(graph: dict[str, set[str]], expected: list[list[str]]) -> None:
    assert sorted(cycles(graph)) == expected


def test_the_import_reader_sees_deferred_relative_and_type_checking_imports(tmp_path: Path) -> None:
    """The reader must see what a circle hides behind: imports inside functions."""
    source = tmp_path / "example.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "import station.loop\n"
        "from . import sibling\n"
        "from ..config import mission\n"
        "if TYPE_CHECKING:\n"
        "    from drivers.base import Driver\n"
        "def later():\n"
        "    from sim.vehicle import SimVehicle\n"
    )
    names = {name for _, name in imported_names(source, package="station.review")}
    assert {"station.loop", "station.review.sibling", "station.config.mission", "drivers.base.Driver",
            "sim.vehicle.SimVehicle"} <= names
