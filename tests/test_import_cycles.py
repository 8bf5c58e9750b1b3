"""No import cycle among dhscope's modules, counting imports inside functions too.

An import moved into a function hides a cycle from Python (it no longer fails at import
time) but not from a reader: both modules still need each other. Truth: the checkout's
own source, read with :mod:`ast` (every ``import`` and ``from ... import`` of
``dhscope.*``, at module level, in functions, under ``TYPE_CHECKING``).
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from pathlib import Path

from tests.conftest import REPO

PACKAGE_FOLDERS = ("identify", "app", "assets", "sessions")
"""The checkout's folders that are ``dhscope.<folder>``."""


@functools.cache
def _module_files() -> dict[str, Path]:
    """Module name -> file, for every module of the package (folders with __init__.py)."""
    files = [REPO / "__init__.py", REPO / "__main__.py"]
    for folder in PACKAGE_FOLDERS:
        files += [p for p in (REPO / folder).rglob("*.py") if (p.parent / "__init__.py").is_file()]
    out = {}
    for path in files:
        parts = ["dhscope", *path.relative_to(REPO).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _imported(node: ast.AST, package: str) -> Iterator[str]:
    """The names an import statement imports, absolute (``from . import x`` resolved)."""
    if isinstance(node, ast.Import):
        yield from (alias.name for alias in node.names)
    elif isinstance(node, ast.ImportFrom):
        base = node.module or ""
        if node.level:
            parent = package.split(".")[: len(package.split(".")) - node.level + 1]
            base = ".".join([*parent, base] if base else parent)
        # ``from pkg import sub`` imports the submodule; ``from mod import name`` the module.
        yield from (f"{base}.{alias.name}" for alias in node.names)
        yield base


@functools.cache  # one walk for the tests here (read only)
def import_graph() -> dict[str, set[str]]:
    """Module -> the dhscope modules it imports anywhere in its source.

    A module's own packages (``__init__``) are not counted as imported by it: Python
    runs them first, but a package re-exporting its submodules is no cycle.
    """
    modules = _module_files()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            for target in _imported(node, package):
                # The longest prefix that is a module: ``a.b.NAME`` -> ``a.b``.
                while target not in modules and "." in target:
                    target = target.rpartition(".")[0]
                if target in modules and not (name + ".").startswith(target + "."):
                    edges.add(target)
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle (``[a, b, ..., a]``), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (cycle := visit(nxt)) is not None:
                return cycle
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (cycle := visit(start)) is not None:
            return cycle
    return None


def test_the_walk_sees_imports_inside_functions() -> None:
    graph = import_graph()
    # run() imports the batch module when --batch is given, to keep start-up short.
    assert "dhscope.app.batch" in graph["dhscope.app.cmd_identify"]
    assert "dhscope.identify.geometry.orientation" in graph["dhscope.identify.geometry.joint_fit"]
    assert len(graph) > 100  # every module of identify/ and app/


def test_the_walk_finds_a_cycle_when_there_is_one() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycle(graph) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_the_library_imports_neither_the_app_nor_viser() -> None:
    graph, files = import_graph(), _module_files()
    library = [m for m in graph if m.startswith("dhscope.identify")]
    assert len(library) > 30
    for module in library:
        assert not {t for t in graph[module] if t.startswith("dhscope.app")}, module
        tree = ast.parse(files[module].read_text())
        for node in ast.walk(tree):
            names = list(_imported(node, module))
            assert not [n for n in names if n.split(".")[0] == "viser"], module


def test_no_import_cycle_in_the_package() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or ())
