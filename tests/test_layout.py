"""The architecture as a reader sees it: the README's layout lists every module and
nothing that is gone, and a long module says why it is long (the import graph is
tests/test_import_cycles.py's).

Truth: the tree itself (every ``.py`` under identify/ and app/) and the README's
"Layout" section."""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("identify", "app")
LONG_MODULE_LINES = 600
"""Past this a module is hard to read as one job; one that stays longer says why in its
docstring (a line starting ``Long because``)."""


def modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py"))


def layout_block() -> str:
    text = (REPO / "README.md").read_text()
    section = text.split("\n## Layout", 1)[1]
    return section.split("\n## ", 1)[0]


def test_readme_layout_lists_every_module() -> None:
    block = layout_block()
    missing = []
    for path in modules():
        if path.name == "__init__.py":
            continue
        if not re.search(rf"(?<![\w.]){re.escape(path.stem)}(\.py)?(?![\w])", block):
            missing.append(str(path.relative_to(REPO)))
    assert not missing, f"modules the README's Layout section does not name: {missing}"


def test_readme_layout_names_no_module_that_is_gone() -> None:
    block = layout_block()
    everything = [
        p for top in (*PACKAGES, "tests", "examples") for p in (REPO / top).rglob("*.py")
    ] + [REPO / "__init__.py"]
    names = {p.stem for p in everything} | {p.parent.name for p in everything}
    listed = set(re.findall(r"\b([a-z_]+)\.py\b", block))
    assert listed <= names, f"named in the README but not in the tree: {sorted(listed - names)}"


def test_long_modules_say_why() -> None:
    unexplained = []
    for path in modules():
        lines = path.read_text().count("\n")
        if lines <= LONG_MODULE_LINES:
            continue
        doc = ast.get_docstring(ast.parse(path.read_text())) or ""
        if "Long because" not in doc:
            unexplained.append(f"{path.relative_to(REPO)} ({lines} lines)")
    assert not unexplained, f"modules over {LONG_MODULE_LINES} lines with no reason: {unexplained}"
