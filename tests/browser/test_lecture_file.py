"""``dhscope export-html``: one HTML file that plays the construction offline.

The file is written by the command line, decoded from viser's own recording format
(:mod:`tests.lecture_files`) for its labels and length, then opened in headless
Chromium with every request that is not the file itself refused: no page error, a
canvas, and nothing asked of the network. Its screenshot is the README's.
"""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from dhscope.app.cli import main
from dhscope.app.viewer.lecture_export import MAX_BYTES
from tests.browser.pages import REPO, shot
from tests.lecture_files import read_lecture

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Route

MIN_SECONDS = 20.0
"""A lecture must be able to pause on each step: 20 s of playback or more in all."""

PAGE_TIMEOUT_MS = 120_000
"""Per action: software WebGL redraws the playing scene every frame on a loaded machine."""

LOCAL_SCHEMES = ("file:", "data:", "blob:")
"""What the page may load: the file itself and what it unpacks in memory."""


@pytest.fixture(scope="module")
def ur3_lecture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("lecture") / "ur3.html"
    assert main(["export-html", "ur3", "-o", str(out)]) == 0
    return out


def test_the_recording_labels_every_frame_and_lasts(ur3_lecture: Path) -> None:
    assert ur3_lecture.stat().st_size <= MAX_BYTES
    recording = read_lecture(ur3_lecture)
    assert recording.seconds >= MIN_SECONDS, recording.seconds
    texts = recording.label_texts()
    for k in range(7):  # the UR3's frames 0..6
        pattern = re.compile(rf"\bframe {k}\b")
        assert any(pattern.search(t) for t in texts), f"no label for frame {k}"
    # The caption: every step's title and the transform of the row played.
    captions = [t for t in texts if t.startswith("dhscope · ")]
    for step in range(7):
        assert any(f"Step {step} of 6" in t for t in captions), step
    assert any("A2 = Rz(θ2 = " in t for t in captions)
    times = [t for t, _ in recording.messages]
    assert times == sorted(times) and times[-1] <= recording.seconds


def test_the_file_plays_offline(browser: Browser, ur3_lecture: Path) -> None:
    refused: list[str] = []
    errors: list[str] = []

    def route(r: Route) -> None:
        if r.request.url.startswith(LOCAL_SCHEMES):
            r.continue_()
        else:
            refused.append(r.request.url)
            r.abort()

    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    try:
        page.route("**/*", route)
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(ur3_lecture.as_uri())
        page.wait_for_selector("canvas", timeout=120_000)
        time.sleep(12.0)  # a few steps into the playback
        notice = page.get_by_text("Software WebGL rendering detected")
        if notice.count():  # headless Chromium draws in software; a lecture hall does not
            page.locator(".mantine-Notification-root").filter(has=notice).locator(
                "button"
            ).dispatch_event("click")
        shot(page, "lecture_ur3_1400x900")
        page.screenshot(path=str(REPO / "docs" / "lecture-export.png"))
        assert not errors, errors
        assert not refused, f"the file asked the network for {refused}"
        assert page.locator("canvas").count() >= 1
    finally:
        page.close()
