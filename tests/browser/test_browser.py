"""The viewer in a real browser: Debian's chromium, driven headless by Playwright.

Each test starts its own server on a free port and opens the page as a user would;
GUI edits go through the DOM (clicks, option menus, file inputs), and results are
read back from the DOM (the rendered tables) and from the per-tab Python state.
Screenshots go to ``test-artifacts/`` (look at them: they are the check that the
scene draws what the numbers say).

Skipped, with the reason, when /usr/bin/chromium or the playwright package is
missing (``.ci/run`` installs both; never ``playwright install``: no internet).
"""

from __future__ import annotations

import io
import re
import time
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from viewer_clients import wait_for

from dhscope.app.viewer.app import ClientSession, ViewerApp
from tests.browser.pages import choose, dh_rows, open_tab, shot, upload
from tests.browser.pages import open_page as open_tab_page
from tests.paper_data import TABLE_II, TOL_MM

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Page

VIEWPORT = {"width": 1280, "height": 800}
"""These tests' page size (the layout at a laptop's common width)."""
UR3_TABLE_II = TABLE_II["UR3"]
TABLE_II_TOL = TOL_MM  # mm and deg alike: Table II prints 4 decimals


def open_page(
    browser: Browser, app: ViewerApp, requests: list[str] | None = None
) -> tuple[Page, ClientSession]:
    """A new tab at these tests' size (see :func:`tests.browser.pages.open_page`)."""
    return open_tab_page(browser, app, viewport=VIEWPORT, requests=requests)


def dh_values(page: Page) -> np.ndarray:
    """(n, 4) a, alpha, d, theta as displayed (mm, deg); a refined cell's `` ± std`` dropped."""
    return np.array([[float(c.split(" ±")[0]) for c in row[2:6]] for row in dh_rows(page)])


def wait_for_d2(page: Page, predicate) -> float:
    """Poll the displayed d2 (mm) until ``predicate(d2)``."""
    values: list[float] = []

    def check() -> bool:
        values.append(dh_values(page)[1, 2])
        return bool(predicate(values[-1]))

    wait_for(check, timeout=20, interval=0.2)
    return values[-1]


def test_page_renders_the_scene_and_one_row_per_joint(browser: Browser, app: ViewerApp) -> None:
    requests: list[str] = []
    page, session = open_page(browser, app, requests)
    nodes = page.evaluate("Object.keys(window.__viserMutable.nodeRefFromName)")
    for name in (
        "/dhscope/dh/points/joint1",
        "/dhscope/dh/fits/circle6",
        "/dhscope/dh/axes/arrows",
        "/dhscope/dh/frames/frame0",
        "/dhscope/dh/stick/links",
        "/dhscope/urdf",
    ):
        assert name in nodes, f"{name} not drawn"
    image = session.client.get_render(360, 480)
    assert image.std() > 5, "the canvas is blank"
    shot(page, "01_demo_load_tab")
    rows = dh_rows(page)
    assert [r[0] for r in rows] == ["1", "2", "3", "4", "5", "6"]
    shot(page, "02_demo_tables")
    local = ("http://127.0.0.1:", "ws://127.0.0.1:", "data:", "blob:")
    outside = [url for url in requests if not url.startswith(local)]
    assert not outside, f"the page contacted {outside}"
    page.close()


def test_parallel_origin_switches_d2_between_112_and_0(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    widget = session.panels.conventions.inputs["parallel_origin"]
    open_tab(page, "Rules")
    choose(page, widget, "paper")
    d2 = wait_for_d2(page, lambda d: abs(d - 112.4) < 0.5)
    assert d2 == pytest.approx(112.37, abs=0.3)
    shot(page, "03_ur3_paper_origin_d2_112")
    open_tab(page, "Rules")
    choose(page, widget, "previous-origin")
    d2 = wait_for_d2(page, lambda d: abs(d) < 0.5)
    assert abs(d2) < 0.05
    open_tab(page, "Rules")
    assert "d2 112.3" in page.inner_text("body")  # "table: d2 112.36 -> -0.00 mm"
    assert "max FK difference" in page.inner_text("body")
    shot(page, "04_ur3_previous_origin_d2_0")
    page.close()


def test_uploading_ur3_recordings_gives_table_ii(
    browser: Browser, app: ViewerApp, faria_data: Path
) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "Rules")
    choose(page, session.panels.conventions.preset, "paper")
    open_tab(page, "Load")
    assert session.panels.source.robot.value == "ur3"  # joint types, home, nominal from the robot
    for k in range(1, 7):
        upload(
            page,
            session.panels.source.recording_upload,
            f"j{k}.csv",
            (faria_data / "UR3" / f"j{k}.csv").read_bytes(),
        )
        assert wait_for(lambda k=k: len(session.state.staged.files) == k), f"j{k}.csv not received"
    page.get_by_text("Identify as irb140, mico, ur3 or none (RRRRRR)?").wait_for()
    page.get_by_role("button", name="Identify 6 files").click()
    assert wait_for(lambda: not session.controller.computed.loaded.simulated, timeout=30)
    shown: list[np.ndarray] = []

    def matches() -> bool:
        shown.append(dh_values(page))
        return shown[-1].shape == (6, 4) and np.allclose(shown[-1], UR3_TABLE_II, atol=TABLE_II_TOL)

    assert wait_for(matches, timeout=20, interval=0.3), f"displayed {shown[-1]}"
    shot(page, "05_ur3_uploads_table_ii")
    page.close()


def test_bad_upload_notifies_and_keeps_the_table(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    before_rows = dh_rows(page)
    before = session.controller.computed
    open_tab(page, "Load")
    seen: list[str] = []
    upload(page, session.panels.source.recording_upload, "j1.csv", b"0.1,0.2,0.3\nnot,a,number\n")
    note = page.get_by_text(re.compile(r"j1\.csv: line 2"))

    def refused() -> bool:
        seen.append(page.inner_text("body"))
        return "Upload refused" in seen[-1]

    assert wait_for(refused, timeout=20, interval=0.01)
    note.first.wait_for()
    # viser's own "File uploaded successfully" never showed: it would contradict.
    assert not any("uploaded successfully" in text for text in seen)
    shot(page, "06_bad_upload_notification")
    assert session.controller.computed is before
    assert dh_rows(page) == before_rows
    page.close()


def test_a_newcomer_uploads_the_kuka_files_into_the_demo(
    browser: Browser, app: ViewerApp, faria_data: Path
) -> None:
    """The path a newcomer takes: the paper preset, seven files one per click into a
    freshly opened demo (a UR3), then the robot the panel offers for seven files."""
    page, session = open_page(browser, app)
    open_tab(page, "Rules")
    choose(page, session.panels.conventions.preset, "paper")
    open_tab(page, "Load")
    for k in range(1, 8):
        upload(
            page,
            session.panels.source.recording_upload,
            f"j{k}.csv",
            (faria_data / "KUKA" / f"j{k}.csv").read_bytes(),
        )
        assert wait_for(lambda k=k: len(session.state.staged.files) == k), f"j{k}.csv not received"
    page.get_by_text(re.compile(r"Identify as iiwa7, .*sawyer or none \(RRRRRRR\)\?")).wait_for()
    assert session.controller.computed.loaded.robot.name == "ur3"  # nothing applied yet
    assert "uploaded successfully" not in page.inner_text("body")
    shot(page, "10_kuka_uploaded_asks_which_robot")
    choose(page, session.panels.source.identify_as, "iiwa7")
    page.get_by_role("button", name="Identify 7 files").click()
    assert wait_for(lambda: session.controller.computed.loaded.n == 7, timeout=30)
    shown: list[np.ndarray] = []

    def matches() -> bool:
        shown.append(dh_values(page))
        return shown[-1].shape == (7, 4) and np.allclose(
            shown[-1], TABLE_II["KUKA"], atol=TABLE_II_TOL
        )

    assert wait_for(matches, timeout=20, interval=0.3), f"displayed {shown[-1]}"
    shot(page, "11_kuka_table_ii")
    page.close()


def test_a_zip_upload_in_the_browser(browser: Browser, app: ViewerApp, faria_data: Path) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "Rules")
    choose(page, session.panels.conventions.preset, "paper")
    open_tab(page, "Load")
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for k in range(1, 7):
            zf.write(faria_data / "UR3" / f"j{k}.csv", f"UR3/j{k}.csv")
    page.set_input_files(
        f"[id='file_upload_{session.panels.source.recording_upload._impl.uuid}']",
        files=[{"name": "ur3.zip", "mimeType": "application/zip", "buffer": buf.getvalue()}],
    )
    page.get_by_text("Identify as irb140, mico, ur3 or none (RRRRRR)?").wait_for()
    page.get_by_text("ur3.zip received").wait_for()
    page.get_by_role("button", name="Identify 6 files").click()
    shown: list[np.ndarray] = []

    def matches() -> bool:
        shown.append(dh_values(page))
        return shown[-1].shape == (6, 4) and np.allclose(shown[-1], UR3_TABLE_II, atol=TABLE_II_TOL)

    assert wait_for(matches, timeout=30, interval=0.3), f"displayed {shown[-1]}"
    page.close()


def text_box(page: Page, label: str):
    """A text field by its label (viser's text inputs carry no DOM id of their own)."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[.//input][1]//input"
    ).first


def test_a_tolerance_of_0_003_deg_is_kept_and_turns_pair_2_3_skew(
    browser: Browser, app: ViewerApp
) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "Rules")
    box = text_box(page, "Angle tol. (deg)")
    box.fill("0.003")
    box.press("Enter")
    assert wait_for(
        lambda: session.controller.computed.ident.relations[1].kind == "skew", timeout=30
    )
    assert session.controller.computed.conventions.angle_tolerance == pytest.approx(
        np.radians(0.003), rel=1e-12
    )
    assert box.input_value() == "0.003"  # not rounded to a step
    assert text_box(page, "Raw tolerance").is_disabled()  # metric mode: raw does not apply
    open_tab(page, "Checks")
    page.get_by_text("Treat 2-3 as parallel").first.wait_for()
    assert page.get_by_text(re.compile(r"Axes 2-3 · skew")).count() >= 1
    shot(page, "12_tolerance_0_003_pair_2_3_skew")
    page.get_by_role("button", name=re.compile("Treat 2-3 as parallel")).click()
    assert wait_for(
        lambda: session.controller.computed.ident.relations[1].kind == "parallel", timeout=30
    )
    page.close()


def test_two_tabs_stay_independent(browser: Browser, app: ViewerApp) -> None:
    page_a, session_a = open_page(browser, app)
    page_b, session_b = open_page(browser, app)
    assert session_a is not session_b
    open_tab(page_a, "Rules")
    choose(page_a, session_a.panels.conventions.inputs["parallel_origin"], "paper")
    assert wait_for_d2(page_a, lambda d: abs(d - 112.4) < 0.5) == pytest.approx(112.37, abs=0.3)
    open_tab(page_a, "View")
    slider = session_a.panels.layers.joint_sliders[1]
    # A slider's number box: fill and Enter (arrow keys would orbit the camera too).
    box = page_a.locator(f"[id='{slider._impl.uuid}']").locator("xpath=..").locator("input").last
    box.fill("-45")
    box.press("Enter")
    assert wait_for(lambda: session_a.state.view.q is not None)
    assert session_a.state.view.q[1] == pytest.approx(np.radians(-45.0))
    assert abs(dh_values(page_b)[1, 2]) < 0.5  # tab B: still the nominal's d2
    assert session_b.state.view.q is None
    assert session_b.panels.conventions.inputs["parallel_origin"].value == "nominal"
    shot(page_a, "07_tab_a_paper_origin_moved")
    shot(page_b, "08_tab_b_untouched")
    page_a.close()
    page_b.close()


def test_step_by_step_shows_the_construction(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "Step")
    for _ in range(2):
        page.get_by_role("button", name="Next").click()
        time.sleep(0.3)
    assert wait_for(lambda: session.state.view.step == 2)
    page.get_by_text("frame 2, from axes 2 and 3").first.wait_for()
    nodes = page.evaluate("Object.keys(window.__viserMutable.nodeRefFromName)")
    assert "/dhscope/stepper/moving" in nodes
    shot(page, "09_stepper_parallel_pair")
    page.close()
