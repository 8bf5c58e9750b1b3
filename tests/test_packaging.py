"""The wheel: one top-level import package, ``dhscope``, holding every module and data file.

Truth: the checkout's own files (every module of app/, identify/, assets/, sessions/
must be in the wheel, so a new subpackage missing from pyproject.toml fails here) and
the issue's rule: site-packages gets ``dhscope/`` and its dist-info, nothing else.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile

import pytest

from tests.conftest import REPO

INSTALLED_FOLDERS = ("app", "identify", "assets", "sessions")
"""The checkout's folders that install as ``dhscope.<folder>``."""

NOT_COPIED = (
    ".git",
    ".venv",
    "build",
    "dist",
    "*.egg-info",
    "__pycache__",
    ".*cache",
    "test-artifacts",
    ".typecheck",
)
"""What the wheel is not built from (VCS data, earlier builds, caches, and mypy's symlink
to the root, which a copy would follow forever)."""


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    # Built from a copy: setuptools writes build/ and *.egg-info beside the sources.
    source = out / "src"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(*NOT_COPIED))
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(source), "-w", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if build.returncode != 0 and "build dependencies" in build.stderr:
        pytest.skip(f"cannot fetch the build backend (setuptools): {build.stderr[-300:]}")
    assert build.returncode == 0, build.stderr
    (path,) = out.glob("dhscope-*.whl")
    return zipfile.ZipFile(path)


@pytest.mark.slow
def test_wheel_has_one_top_level_package(wheel: zipfile.ZipFile) -> None:
    names = wheel.namelist()
    tops = {name.split("/")[0] for name in names}
    dist_info = {t for t in tops if t.endswith(".dist-info")}
    assert tops - dist_info == {"dhscope"}, sorted(tops)
    assert len(dist_info) == 1
    top_level = wheel.read(f"{dist_info.pop()}/top_level.txt").decode().split()
    assert top_level == ["dhscope"]


@pytest.mark.slow
def test_wheel_holds_every_module_and_the_example_sessions(wheel: zipfile.ZipFile) -> None:
    names = set(wheel.namelist())
    expected = {"dhscope/__init__.py", "dhscope/__main__.py"}
    for folder in INSTALLED_FOLDERS:
        for path in (REPO / folder).rglob("*"):
            rel = path.relative_to(REPO).as_posix()
            if "__pycache__" in rel or not path.is_file():
                continue
            # Modules of packages (a folder with __init__.py; assets/robots/*.py are
            # maintainer scripts), and the data the package-data globs name.
            is_module = path.suffix == ".py" and (path.parent / "__init__.py").is_file()
            is_data = path.suffix in (".yaml", ".urdf", ".stl", ".dae") or (
                folder == "sessions" and path.suffix == ".md"
            )
            if is_module or is_data:
                expected.add(f"dhscope/{rel}")
    missing = sorted(expected - names)
    assert not missing, f"not in the wheel: {missing[:10]}"
    assert not [n for n in names if n.startswith(("dhscope/tests/", "tests/"))]
    sessions = [n for n in names if n.startswith("dhscope/sessions/") and n.endswith(".yaml")]
    assert len(sessions) == len(list((REPO / "sessions").glob("*.yaml"))) > 0


def test_readme_test_command_is_what_ci_runs() -> None:
    """The README's second set-up command and .ci/run's test line are the same line."""
    readme = (REPO / "README.md").read_text()
    section = readme[readme.index("## Set-up") : readme.index("## Identify on the command line")]
    blocks = [b.strip() for b in section.split("```bash\n")[1:]]
    commands = [b.split("```")[0].strip() for b in blocks]
    assert len(commands) == 2
    assert commands[0].startswith("python3 -m venv .venv && . .venv/bin/activate && pip install .")
    ci = (REPO / ".ci" / "run").read_text().splitlines()
    assert commands[1] in ci
