"""The Take tab in a real browser: ``dhscope serve take.csv --robot ur3``'s timeline drawn
(speed against time, each sweep in its joint's colour), a boundary typed into its
input re-cutting the take. Screenshot at 1400x900 in ``test-artifacts/take-timeline.png``.

Skipped like tests/browser/test_browser.py when chromium or playwright is missing.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from viewer_clients import wait_for

from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.identify.io.robots import load_robot
from dhscope.identify.simulate.continuous_take import simulate_take
from tests import tracker_files as tf
from tests.browser.pages import ARTIFACTS, open_page, open_tab

if TYPE_CHECKING:
    from playwright.sync_api import Browser

NOISE = 5e-5
"""Tracker noise per coordinate (m), as in tests/test_takes.py."""

EDIT_S = 0.8
"""Joint 1's start is moved this far (s) into its sweep."""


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
    page, session = open_page(
        browser, take_app, ready=lambda session: session.controller.computed is not None
    )
    open_tab(page, "Load")
    page.wait_for_selector(".uplot canvas")
    assert page.get_by_text("6 sweeps", exact=False).count()
    assert page.get_by_text("take.csv (one take, 6 sweeps: Continuous take)", exact=False).count()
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
