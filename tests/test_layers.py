"""The architecture: imports point one way, down the layers, with no cycle; public names exist.

Every module of ``statics`` and ``robots`` is parsed with :mod:`ast`; each
``import`` and ``from ... import`` (module level, in functions, in
``TYPE_CHECKING`` blocks, absolute or relative) becomes an edge of the import
graph among the project's modules. Layers, bottom to top:

    leaves (exceptions, choices, validation, types, scratch) < model < geometry (coal)
    < solvers < distributed (chunks, Dask) < analysis < manipulator
    < pictures, sim < the ``statics`` package itself < robots < cli

A module may import its own layer or a lower one, never a higher one.
"""

from __future__ import annotations

import ast
import importlib
import inspect
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import ModuleType

import pytest

import robots
import statics
from statics import exceptions

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("statics", "robots")

#: Layers from bottom to top: each is a set of module-name prefixes ("statics" alone
#: is the package's ``__init__``, which re-exports the library's public names).
LAYERS: tuple[tuple[str, frozenset[str]], ...] = (
    (
        "leaves",
        frozenset(
            {
                "statics.exceptions",
                "statics.choices",
                "statics.limits",
                "statics.validation",
                "statics.types",
                "statics.scratch",
            }
        ),
    ),
    ("model", frozenset({"statics.model"})),
    ("geometry", frozenset({"statics.geometry"})),
    ("solvers", frozenset({"statics.solvers"})),
    ("distributed", frozenset({"statics.distributed"})),
    ("analysis", frozenset({"statics.analysis"})),
    ("manipulator", frozenset({"statics.manipulator"})),
    ("pictures", frozenset({"statics.pictures", "statics.sim"})),
    ("statics package", frozenset({"statics"})),
    ("robots", frozenset({"robots"})),
    ("cli", frozenset({"statics.cli", "statics.__main__"})),
)

Graph = Mapping[str, Iterable[str]]


def project_modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted name -> file of every module of the project's packages."""
    modules = {}
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            modules[".".join(parts)] = path
    return modules


def imported_modules(module: str, is_package: bool, source: str, known: Iterable[str]) -> set[str]:
    """The project modules that ``source`` (the code of ``module``) imports, anywhere in it.

    ``from a import b`` counts as an import of ``a.b`` when that is a module, else of ``a``.
    Names outside ``known`` (third-party modules) are dropped.
    """
    known = set(known)
    package = module if is_package else module.rpartition(".")[0]

    def resolve(name: str) -> str | None:
        while name and name not in known:
            name = name.rpartition(".")[0]
        return name or None

    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: level 1 is the module's package, 2 its parent...
                parts = package.split(".")
                base = parts[: len(parts) - node.level + 1]
                stem = ".".join([*base, node.module] if node.module else base)
            else:
                stem = node.module or ""
            targets = [
                f"{stem}.{alias.name}" if f"{stem}.{alias.name}" in known else stem
                for alias in node.names
            ]
        else:
            continue
        found.update(t for t in map(resolve, targets) if t is not None and t != module)
    return found


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Module -> the project modules it imports."""
    modules = project_modules(root)
    return {
        name: imported_modules(name, path.name == "__init__.py", path.read_text(), modules)
        for name, path in modules.items()
    }


def find_cycle(graph: Graph) -> list[str] | None:
    """One import cycle as ``[a, b, ..., a]``, or None if the graph is acyclic (depth-first)."""
    state: dict[str, str] = {}  # "open" while on the current path, "done" once finished
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = "open"
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = "done"
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def layer_of(module: str) -> int:
    """Index in :data:`LAYERS` of the layer holding ``module`` (the longest matching prefix)."""
    best, best_length = None, -1
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            matches = module == prefix or module.startswith(prefix + ".")
            if matches and len(prefix) > best_length:
                best, best_length = index, len(prefix)
    if best is None:
        raise KeyError(f"module {module!r} is in no layer; add it to LAYERS")
    return best


def upward_imports(graph: Graph) -> list[str]:
    """Every edge from a module to one in a higher layer, as readable lines."""
    return [
        f"{a} ({LAYERS[layer_of(a)][0]}) imports {b} ({LAYERS[layer_of(b)][0]})"
        for a in sorted(graph)
        for b in sorted(graph[a])
        if layer_of(b) > layer_of(a)
    ]


def statics_importing_robots(graph: Graph) -> list[str]:
    """Modules of ``statics`` outside ``statics.cli`` that import ``robots``."""
    return [
        f"{a} imports {b}"
        for a in sorted(graph)
        if a.split(".")[0] == "statics" and not (a + ".").startswith("statics.cli.")
        for b in sorted(graph[a])
        if b.split(".")[0] == "robots"
    ]


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


# --- the checks on the project ---------------------------------------------------------


def test_the_graph_sees_every_module_and_known_edges(graph: dict[str, set[str]]) -> None:
    assert {"statics", "statics.model.grasp", "statics.cli.main", "robots.assembly"} <= set(graph)
    assert "statics.model.contacts" in graph["statics.model.grasp"]
    assert "statics.model.contacts" in graph["statics.geometry.detection"]
    assert "statics.exceptions" in graph["robots"]
    assert "robots" in graph["statics.cli.budget"]


def test_no_import_cycle(graph: dict[str, set[str]]) -> None:
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_statics_imports_robots_only_in_the_command_line(graph: dict[str, set[str]]) -> None:
    offenders = statics_importing_robots(graph)
    assert not offenders, "\n".join(offenders)


def test_imports_point_down_the_layers(graph: dict[str, set[str]]) -> None:
    offenders = upward_imports(graph)
    assert not offenders, "\n".join(offenders)


def test_every_module_is_in_a_layer(graph: dict[str, set[str]]) -> None:
    for module in graph:
        layer_of(module)


# --- the checkers themselves fail on graphs built to fail --------------------------------


def test_find_cycle_on_small_graphs() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None  # a diamond is fine
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"x": {"y"}, "y": {"y"}}) == ["y", "y"]
    assert find_cycle({"a": set(), "p": {"q"}, "q": {"r"}, "r": {"q"}}) == ["q", "r", "q"]


def test_the_project_graph_with_one_more_edge_has_a_cycle(graph: dict[str, set[str]]) -> None:
    broken = {name: set(targets) for name, targets in graph.items()}
    broken["statics.model.contacts"].add("statics.model.grasp")  # grasp imports contacts
    cycle = find_cycle(broken)
    assert cycle is not None
    assert {"statics.model.contacts", "statics.model.grasp"} <= set(cycle)
    assert cycle[0] == cycle[-1]


def test_upward_and_robots_imports_are_caught() -> None:
    graph = {
        "statics.model.grasp": {"statics.analysis.forces", "statics.exceptions"},
        "statics.analysis.forces": {"statics.model.grasp"},
        "statics.pictures.viz": {"robots.assembly"},
        "statics.cli.main": {"robots", "statics"},
        "robots": {"statics.exceptions", "statics"},
        "robots.assembly": {"statics.manipulator.torques"},
        "statics.exceptions": set(),
        "statics": {"statics.model.grasp"},
        "statics.manipulator.torques": {"statics"},
    }
    assert upward_imports(graph) == [
        "statics.manipulator.torques (manipulator) imports statics (statics package)",
        "statics.model.grasp (model) imports statics.analysis.forces (analysis)",
        "statics.pictures.viz (pictures) imports robots.assembly (robots)",
    ]
    assert statics_importing_robots(graph) == ["statics.pictures.viz imports robots.assembly"]


def test_layer_of_takes_the_longest_prefix() -> None:
    names = [LAYERS[layer_of(m)][0] for m in ("statics", "statics.types", "statics.cli.main")]
    assert names == ["statics package", "leaves", "cli"]
    assert LAYERS[layer_of("statics.sim.mujoco")][0] == "pictures"
    with pytest.raises(KeyError, match="statics_extra"):
        layer_of("statics_extra")


def test_imports_are_found_everywhere_in_a_module() -> None:
    known = {
        "statics",
        "statics.model",
        "statics.model.grasp",
        "statics.model.cones",
        "statics.model.contacts",
        "statics.exceptions",
        "statics.analysis.forces",
        "statics.types",
        "robots",
        "robots.assembly",
    }
    source = """
from __future__ import annotations
import numpy as np
from typing import TYPE_CHECKING
from . import cones
from .contacts import Contact
from ..exceptions import StaticsError
if TYPE_CHECKING:
    from statics.types import Robot

def lazy():
    import robots.assembly
    from statics.analysis import forces
    from statics import model
    return forces
"""
    found = imported_modules("statics.model.grasp", False, source, known)
    assert found == {
        "statics.model.cones",
        "statics.model.contacts",
        "statics.exceptions",
        "statics.types",
        "robots.assembly",
        "statics.analysis.forces",
        "statics.model",
    }
    in_package = imported_modules("statics.model", True, "from . import cones\n", known)
    assert in_package == {"statics.model.cones"}


# --- public names ------------------------------------------------------------------------


@pytest.mark.parametrize("package", [statics, robots], ids=lambda p: p.__name__)
def test_every_public_name_exists(package: ModuleType) -> None:
    names = package.__all__
    assert len(names) == len(set(names)), "duplicates in __all__"
    missing = [name for name in names if not hasattr(package, name)]
    assert not missing


@pytest.mark.parametrize("name", ["statics", "robots"])
def test_star_import_gives_exactly_all(name: str) -> None:
    namespace: dict[str, object] = {}
    exec(f"from {name} import *", namespace)
    del namespace["__builtins__"]
    assert set(namespace) == set(importlib.import_module(name).__all__)


def test_every_error_class_is_exported() -> None:
    errors = {
        name
        for name, value in vars(exceptions).items()
        if inspect.isclass(value) and issubclass(value, exceptions.StaticsError)
    }
    assert errors - set(statics.__all__) == set()
