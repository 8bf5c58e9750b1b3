"""The Step tab in a real browser: Play keeps time, the controls stay in view, and a
near-parallel pair's normal says what moving it costs.

Everything is read from the page (the step title in the text, the buttons' boxes, the
colour of the cost), not from the tab's Python state alone. Screenshots go to
``test-artifacts/step_*.png`` at 1400x900 and 1920x1080.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from viewer_clients import wait_for

from dhscope.app.viewer.app import ClientSession, ViewerApp
from dhscope.app.viewer.step_schedule import MOTION_SECONDS, STEP_HOLD_SECONDS
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.urdf_export import dh_to_urdf
from tests.browser.pages import label_nodes, open_page, open_tab, serve, settle, shot
from tests.synthetic import UR3

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Page

SIZES = ({"width": 1400, "height": 900}, {"width": 1920, "height": 1080})
"""The two window sizes the teaching issue was tried at."""

STEP_TITLE = re.compile(r"Step (\d+) of (\d+)")
"""The step's title at the top of its text."""

PLAY_CHECK_SECONDS = 3.0
"""Play at speed 1 must still be at step 2 or below this long after the click."""

NEAR_PARALLEL_DEG = 0.3
"""The tilt of the test arm's pair 2-3: near parallel, and parallel under the
recommended 0.5 deg tolerance (so its normal can be moved)."""


def page_step(page: Page) -> tuple[int, int] | None:
    """(step, last step) as the page's step text says it, or None before it shows."""
    found = STEP_TITLE.search(page.inner_text("body"))
    return (int(found.group(1)), int(found.group(2))) if found else None


def start_stepping(page: Page, session: ClientSession) -> None:
    open_tab(page, "Step")
    page.get_by_role("checkbox", name="Show the construction").check()
    assert wait_for(lambda: session.state.view.stepping)
    assert wait_for(lambda: page_step(page) is not None, timeout=20)


def in_view(page: Page, name: str) -> dict[str, float]:
    """The button ``name``'s box; asserts it is inside the window and is what a click at
    its centre hits (not hidden under or scrolled out of the panel)."""
    button = page.get_by_role("button", name=name, exact=True)
    box = button.bounding_box()
    assert box is not None, f"{name}: not laid out"
    size = page.viewport_size
    assert size is not None
    assert box["y"] >= 0 and box["y"] + box["height"] <= size["height"], (name, box)
    assert box["x"] >= 0 and box["x"] + box["width"] <= size["width"], (name, box)
    hit = page.evaluate(
        "([x, y]) => document.elementFromPoint(x, y)?.closest('button')?.innerText ?? ''",
        [box["x"] + box["width"] / 2, box["y"] + box["height"] / 2],
    )
    assert name in hit, f"a click on {name}'s centre hits {hit!r}"
    return box


def test_play_keeps_its_speed_and_reaches_the_last_step(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    start_stepping(page, session)
    assert page_step(page) == (0, 6)
    page.get_by_role("button", name="Play", exact=True).click()
    clicked = time.monotonic()
    assert wait_for(lambda: session.state.view.playing, timeout=5)
    time.sleep(max(0.0, PLAY_CHECK_SECONDS - (time.monotonic() - clicked)))
    shown = page_step(page)
    shot(page, "step_play_after_3s")
    assert shown is not None and shown[0] <= 2, f"3 s after Play the page shows {shown}"
    assert page.get_by_role("button", name="Pause", exact=True).count() == 1
    # From step 0, a step of four motions takes 1.5 + 4 x 1.2 s at speed 1: the UR3's six
    # steps about 40 s. Give it that and the machine's load, then read the last step.
    budget = 6 * (STEP_HOLD_SECONDS + 4 * MOTION_SECONDS) * 2.5
    assert wait_for(lambda: page_step(page) == (6, 6), timeout=budget), page_step(page)
    assert wait_for(
        lambda: page.get_by_role("button", name="Play", exact=True).count() == 1, timeout=10
    )
    assert not session.state.view.playing


@pytest.mark.parametrize("size", SIZES, ids=["1400x900", "1920x1080"])
def test_controls_stay_in_view_with_why_and_careful_open(
    browser: Browser, app: ViewerApp, size: dict[str, int]
) -> None:
    page, session = open_page(browser, app, viewport=size)
    start_stepping(page, session)
    for _ in range(2):  # step 2: the UR3's parallel pair, with Why and Careful
        box = in_view(page, "Next")
        page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    assert wait_for(lambda: page_step(page) == (2, 6), timeout=10)
    for summary in ("Why", "Careful"):
        page.locator("summary", has_text=summary).first.click()
    assert wait_for(lambda: page.locator("details[open]").count() == 2, timeout=5)
    tag = f"{size['width']}x{size['height']}"
    shot(page, f"step_controls_{tag}")
    for name in ("Previous", "Play", "Next"):
        in_view(page, name)
    # The panel itself did not scroll: the text box scrolls inside.
    box = in_view(page, "Next")
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    assert wait_for(lambda: page_step(page) == (3, 6), timeout=10)


def near_parallel_arm(tmp_path: Path) -> Path:
    """The UR3 with axis 3 tilted :data:`NEAR_PARALLEL_DEG` from axis 2, as a URDF."""
    arr = UR3.as_array().copy()
    arr[1, 1] = math.radians(NEAR_PARALLEL_DEG)  # alpha2: the tilt between axes 2 and 3
    table = DHTable.from_array(arr, UR3.joint_types)
    path = tmp_path / "near_parallel_6r.urdf"
    path.write_text(dh_to_urdf(table, name="near_parallel_6r"))
    return path


def test_near_parallel_normal_says_what_moving_it_costs(browser: Browser, tmp_path: Path) -> None:
    viewer = serve(tmp_path, str(near_parallel_arm(tmp_path)))
    try:
        page, session = open_page(browser, viewer)
        start_stepping(page, session)
        for _ in range(2):
            page.get_by_role("button", name="Next", exact=True).click()
        assert wait_for(lambda: page_step(page) == (2, 6), timeout=10)
        ident = session.controller.computed.ident
        assert ident.frames[2].relation.kind == "parallel"
        assert settle(page, session), "the labels are not laid out for the page's camera"
        texts = [text for _, text, _, _ in label_nodes(session)]
        assert not any("every line here is a common normal" in t for t in texts), texts
        assert any("nearly parallel" in t for t in texts), texts
        slider = session.panels.step.normal
        box = page.locator(f"[id='{slider._impl.uuid}']").locator("xpath=..")
        box.locator("input").last.fill("100")
        box.locator("input").last.press("Enter")
        assert wait_for(lambda: session.state.view.normal_offset == pytest.approx(0.1))
        said = page.locator("span", has_text="forward kinematics moves by")
        assert wait_for(lambda: said.count() == 1, timeout=10), page.inner_text("body")[-2000:]
        text = said.inner_text()
        assert "unchanged" not in text
        # Independent truth: frame 2 moved 100 mm along a line 0.3 deg off axis 3 puts the
        # tracked point off by about 100 mm x sin(0.3 deg) = 0.52 mm in some pose.
        mm = float(re.search(r"moves by (\d+\.\d+) mm", text).group(1))  # type: ignore[union-attr]
        expected = 100.0 * math.sin(math.radians(NEAR_PARALLEL_DEG))
        assert 0.5 * expected <= mm <= 4.0 * expected, (mm, expected)
        color = said.evaluate("el => getComputedStyle(el).color")
        assert color in ("rgb(201, 42, 42)", "rgb(199, 119, 0)"), color  # red or amber
        shot(page, "step_near_parallel_cost")
        open_tab(page, "Checks")
        page.get_by_text("Axes 2-3", exact=False).first.click()
        time.sleep(0.5)
        body = page.inner_text("body")
        assert "(same kinematics)" not in body
        assert re.search(r"FK moves by \d+\.\d+ mm", body), body[-1500:]
        shot(page, "step_near_parallel_card")
        assert np.isfinite(mm)
    finally:
        viewer.stop()
