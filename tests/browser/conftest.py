"""Browser-test fixtures: one headless Chromium per module and a fresh demo server per test.

Every test in this folder is marked ``browser`` and skipped, with the reason, where
Chromium or playwright is missing (``.ci/run`` installs both).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from dhscope.app.viewer.app import ViewerApp
from tests.browser.pages import CHROMIUM, CHROMIUM_ARGS, missing_reason, serve

if TYPE_CHECKING:
    from playwright.sync_api import Browser

HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if HERE in Path(item.path).resolve().parents:
            item.add_marker(pytest.mark.browser)


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    """Headless Chromium, or a skip saying what is missing."""
    reason = missing_reason()
    if reason:
        pytest.skip(reason)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def app(tmp_path: Path) -> Iterator[ViewerApp]:
    """A fresh demo server on a free port."""
    viewer = serve(tmp_path)
    yield viewer
    viewer.stop()


@pytest.fixture(autouse=True)
def _close_pages(request: pytest.FixtureRequest) -> Iterator[None]:
    """Close every page a test opened, when it ends: a page left open on a stopped server
    keeps software WebGL drawing (and reconnecting) for the rest of the module, which
    slowed every later test of the module on two cores."""
    yield
    if "browser" in request.fixturenames:
        b: Browser = request.getfixturevalue("browser")
        for context in b.contexts:
            context.close()
