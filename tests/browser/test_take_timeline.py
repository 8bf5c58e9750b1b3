"""The Take tab in a real browser: ``dhscope serve take.csv --robot ur3``'s timeline drawn
(speed against time, each sweep in its joint's colour), a boundary typed into its
input re-cutting the take. Screenshot at 1400x900 in ``test-artifacts/take-timeline.png``.

Skipped like tests/browser/test_browser.py when chromium or playwright is missing.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from test_browser import ARTIFACTS, CHROMIUM, CHROMIUM_ARGS, PAGE_TIMEOUT_MS, open_tab
from viewer_clients import wait_for

from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.identify.robots import load_robot
from dhscope.identify.take_sim import simulate_take
from tests import tracker_files as tf

pytestmark = pytest.mark.browser

from playwright.sync_api import Browser, sync_playwright  # noqa: E402

VIEWPORT = {"width": 1400, "height": 900}
"""The size the issue asks the timeline to be readable at."""

NOISE = 5e-5
"""Tracker noise per coordinate (m), as in tests/test_takes.py."""

EDIT_S = 0.8
"""Joint 1's start is moved this far (s) into its sweep."""


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield b
        b.close()


@pytest.fixture
def take_app(tmp_path: Path) -> Iterator[ViewerApp]:
    robot = load_robot("ur3")
    sweeps = [(j.home - math.radians(40), j.home + math.radians(80)) for j in robot.joints]
    take = simulate_take(robot, noise=NOISE, sweeps=sweeps, seed=6)
    path = tmp_path / "take.csv"
    tf.write_motive(path, take.times, {"Arm:tip": take.points})
    viewer = ViewerApp(
        ServeConfig(source=str(path), robot="ur3", port=0, sessions_dir=tmp_path / "s")
    )
    viewer.start()
    yield viewer
    viewer.stop()


def test_the_timeline_draws_and_a_typed_boundary_recuts(
    browser: Browser, take_app: ViewerApp
) -> None:
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(PAGE_TIMEOUT_MS)
    page.goto(f"{take_app.url}/?fixedDpr=1")
    page.wait_for_selector("canvas")
    assert wait_for(lambda: bool(take_app.sessions), timeout=60)
    session = next(iter(take_app.sessions.values()))
    assert wait_for(lambda: session.controller.computed is not None, timeout=60)
    notice = page.get_by_text("Software WebGL rendering detected")
    if notice.count():
        page.locator(".mantine-Notification-root").filter(has=notice).locator("button").click()
    open_tab(page, "Take")
    page.wait_for_selector(".uplot canvas")
    assert page.get_by_text("6 sweeps", exact=False).count()
    assert page.get_by_text("take.csv (one take, 6 sweeps: Take tab)", exact=False).count()
    before = session.controller.computed
    start = before.loaded.take.sweeps[0]
    lo = session.panels.take.bounds[0][0]
    box = page.locator(f"[id='{lo._impl.uuid}']")
    box.fill(f"{start.t_start + EDIT_S:.2f}")
    box.press("Enter")
    assert wait_for(
        lambda: (
            session.controller.computed is not before
            and session.controller.computed.loaded.take.sweeps[0].t_start
            == pytest.approx(start.t_start + EDIT_S, abs=0.011)
        ),
        timeout=30,
    ), "the typed boundary did not re-cut the take"
    page.wait_for_selector("text=edited")
    assert not np.array_equal(
        session.controller.computed.ident.table.as_array(), before.ident.table.as_array()
    )
    ARTIFACTS.mkdir(exist_ok=True)
    page.wait_for_timeout(500)  # the chart's last frame
    page.screenshot(path=str(ARTIFACTS / "take-timeline.png"))
    box.scroll_into_view_if_needed()  # the boundary inputs, below the chart
    page.wait_for_timeout(300)
    page.screenshot(path=str(ARTIFACTS / "take-boundaries.png"))
    page.close()
