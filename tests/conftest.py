"""Shared test fixtures: the repo on sys.path, where ../shared/ is, and the viewer.

``app`` (the demo server, one per module) and ``tab`` (a fresh headless tab of it per
test) serve the viewer's tests; a module that needs another server defines its own
``app``, which then wins over this one."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import viser
from viewer_clients import Tab, open_tab

from dhscope.app.viewer.app import ServeConfig, ViewerApp

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

SHARED = REPO.parent / "shared"
"""The team's shared folder (paper, recordings, URDFs): present in CI, maybe not in a clone."""

DATA = SHARED / "data" / "faria2019"
URDFS = SHARED / "urdf"


def run_dhscope(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    """``python -m dhscope ARGS`` from the checkout, as a user runs it: its output, text."""
    return subprocess.run(
        [sys.executable, "-m", "dhscope", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=timeout,
    )


@pytest.fixture
def faria_data() -> Path:
    """The paper's recordings, or a skip saying why they are missing."""
    if not DATA.is_dir():
        pytest.skip(f"needs {DATA} (the paper's recordings, in ../shared/ beside the repo)")
    return DATA


@pytest.fixture
def shared_urdfs() -> Path:
    """The real URDFs, or a skip saying why they are missing."""
    if not URDFS.is_dir():
        pytest.skip(f"needs {URDFS} (real URDFs, in ../shared/ beside the repo)")
    return URDFS


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    """A viser server on a free loopback port, one per test module, always stopped."""
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ViewerApp]:
    """The demo server (UR3 simulated), one per module; every test opens its own tab."""
    sessions = tmp_path_factory.mktemp("sessions")
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=sessions))
    viewer.start()
    yield viewer
    viewer.stop()


@pytest.fixture
def tab(app: ViewerApp) -> Iterator[Tab]:
    """A fresh headless tab of ``app``, its first identification drawn; closed after."""
    t = open_tab(app)
    yield t
    t.headless.close()
