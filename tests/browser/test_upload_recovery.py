"""A refused upload leaves its button usable, in Chromium: no reload, nothing lost.

The browser's upload button (viser's UploadButton) is disabled while its transfer is
unacknowledged; a transfer refused at its start was never acknowledged, so the button
stayed disabled for good (checked 3, 15 and 60 s later in the probe).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from viewer_clients import wait_for

from dhscope.app.viewer.app import ViewerApp
from tests.browser.pages import open_page, open_tab, serve, upload

if TYPE_CHECKING:
    from playwright.sync_api import Browser

CAP = 2**20
"""A 1 MiB upload cap: an over-cap file without 50 MB of test data."""


@pytest.fixture
def app(tmp_path: Path) -> Iterator[ViewerApp]:
    viewer = serve(tmp_path, max_upload_bytes=CAP)
    yield viewer
    viewer.stop()


@pytest.mark.slow
def test_an_over_cap_upload_is_refused_and_its_button_stays_usable(
    browser: Browser, app: ViewerApp, faria_data: Path
) -> None:
    page, session = open_page(browser, app)
    before = session.controller.computed
    open_tab(page, "Load")
    handle = session.panels.source.recording_upload
    button = page.locator(f"button[id='{handle._impl.uuid}']")
    assert button.is_enabled()
    upload(page, handle, "huge.csv", b"0" * (2 * CAP))
    page.get_by_text("Upload refused").first.wait_for(timeout=20_000)
    assert wait_for(button.is_enabled, timeout=10), "the upload button stayed disabled"
    # The same button, clicked again: an honest file arrives and is staged.
    upload(page, handle, "j1.csv", (faria_data / "UR3" / "j1.csv").read_bytes())
    assert wait_for(lambda: any(f.name == "j1.csv" for f in session.state.staged.files), 20)
    assert session.controller.computed is before  # what was loaded stays
    page.close()
