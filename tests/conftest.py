"""Shared test fixtures: the repo on sys.path, and where ../shared/ is."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import viser

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

SHARED = REPO.parent / "shared"
"""The team's shared folder (paper, recordings, URDFs): present in CI, maybe not in a clone."""

DATA = SHARED / "data" / "faria2019"
URDFS = SHARED / "urdf"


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
