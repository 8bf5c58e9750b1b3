"""The viewer's polish, read from the page in headless Chromium at 1400x900 and 1920x1080:
one row of tabs, a first step for a newcomer, legend colours apart, the Teach preset
pointing to the Step tab, a short header, a session's description, joint sliders in the
joint limits, keyboard shortcuts for the step controls, and no markdown in 3D labels.

Screenshots go to ``test-artifacts/polish_*.png``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
from viewer_clients import wait_for

from dhscope.app.viewer.app import ViewerApp
from dhscope.app.viewer.tabs.layers_tab import TEACH_NOTE
from dhscope.identify.io.robots import load_robot
from tests.browser.pages import label_nodes, open_page, open_tab, serve, shot, slider_ranges

if TYPE_CHECKING:
    from playwright.sync_api import Page

SIZES = ({"width": 1400, "height": 900}, {"width": 1920, "height": 1080})
"""The two window sizes the teaching issue was tried at."""

REPO = Path(__file__).resolve().parents[2]

URDF = REPO.parent / "shared" / "urdf" / "ur3" / "urdf" / "ur3_robot.urdf"
"""A real URDF with joint limits (the ROS UR3: the elbow limited to +-180 deg)."""

HEADER_LINES_MAX = 3
"""The header after loading a URDF: what is loaded and how (the Load tab says the rest),
and the last change. It took 5 lines at 1400x900."""

MIN_DELTA_E = 20.0
"""Legend squares: smallest CIE76 colour difference between any two (about 2.3 is
the just noticeable difference; 20 is plainly another colour at a glance)."""

MIN_CONTRAST = 3.0
"""The base, common normal and identified chain squares (near-black before): smallest
WCAG contrast ratio against the light and the dark panel (3:1, WCAG's minimum for a
graphic; near-black on dark grey is about 1.1)."""

WAS_BLACK = ("base", "common normal", "identified chain")
"""The three legend squares that were near-black."""

DARK_PANEL = (26, 27, 30)
"""Mantine's dark body colour (viser's dark mode)."""

STEP_TITLE = re.compile(r"Step (\d+) of (\d+)")


def page_step(page: Page) -> tuple[int, int] | None:
    found = STEP_TITLE.search(page.inner_text("body"))
    return (int(found.group(1)), int(found.group(2))) if found else None


@pytest.fixture(autouse=True)
def _close_pages(browser) -> Iterator[None]:
    """Close each test's pages: a module's live WebGL pages slow a new page's first
    paint past the harness's 60 s (software GL on a loaded machine)."""
    yield
    for context in list(browser.contexts):
        context.close()


# ----------------------------------------------------------------------- colour maths


def _linear(c: float) -> float:
    c /= 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def luminance(rgb: tuple[int, ...]) -> float:
    r, g, b = (_linear(c) for c in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(a: tuple[int, ...], b: tuple[int, ...]) -> float:
    la, lb = sorted((luminance(a), luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def lab(rgb: tuple[int, ...]) -> tuple[float, float, float]:
    r, g, b = (_linear(c) for c in rgb)
    x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047
    y = 0.2126 * r + 0.7152 * g + 0.0722 * b
    z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883

    def f(t: float) -> float:
        return t ** (1 / 3) if t > 0.008856 else 7.787 * t + 16 / 116

    return 116 * f(y) - 16, 500 * (f(x) - f(y)), 200 * (f(y) - f(z))


def delta_e(a: tuple[int, ...], b: tuple[int, ...]) -> float:
    return math.dist(lab(a), lab(b))


# ------------------------------------------------------------------------------ tests


@pytest.mark.parametrize("size", SIZES, ids=["1400x900", "1920x1080"])
def test_first_screen_one_row_of_tabs_and_a_start_here(
    browser, app: ViewerApp, size: dict[str, int]
) -> None:
    page, _ = open_page(browser, app, viewport=size)
    tag = f"{size['width']}x{size['height']}"
    shot(page, f"polish_first_screen_{tag}")
    tabs = page.get_by_role("tab")
    boxes = [tabs.nth(i).bounding_box() for i in range(tabs.count())]
    assert len(boxes) >= 5 and all(b is not None for b in boxes)
    tops = {round(b["y"]) for b in boxes}  # type: ignore[index]
    assert len(tops) == 1, f"the tabs take {len(tops)} rows at {tag}: {tops}"
    # The first step is said on the first screen, above the fold.
    hint = page.locator("p", has_text="Start here.").first
    box = hint.bounding_box()
    assert box is not None and box["y"] + box["height"] <= size["height"], box
    text = hint.inner_text()
    assert "Step" in text and "Show the construction" in text, text


def test_legend_squares_are_told_apart_on_light_and_dark(browser, app: ViewerApp) -> None:
    page, _ = open_page(browser, app)
    open_tab(page, "View")
    page.get_by_text("common normal", exact=False).first.wait_for()
    shot(page, "polish_legend")
    swatches = page.evaluate(
        """() => [...document.querySelectorAll('span')]
             .filter(s => s.textContent === '\\u25A0')
             .map(s => [getComputedStyle(s).color, s.nextSibling?.textContent?.trim() ?? ''])"""
    )
    colours: dict[str, tuple[int, ...]] = {}
    for css, name in swatches:
        rgb = tuple(int(v) for v in re.findall(r"\d+", css)[:3])
        colours[name] = rgb
    assert set(WAS_BLACK) <= set(colours), colours
    names = list(colours)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            d = delta_e(colours[a], colours[b])
            assert d >= MIN_DELTA_E, f"{a} {colours[a]} and {b} {colours[b]}: delta E {d:.1f}"
    for name in WAS_BLACK:
        rgb = colours[name]
        for background in ((255, 255, 255), DARK_PANEL):
            c = contrast(rgb, background)
            assert c >= MIN_CONTRAST, f"{name} {rgb} on {background}: contrast {c:.2f}"


def test_teach_preset_points_to_the_step_tab(browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "View")
    page.get_by_role("button", name="Teach", exact=True).click()
    assert wait_for(lambda: session.state.view.stepping, timeout=10)
    note = page.locator("p", has_text="Teach mode is on")
    assert wait_for(lambda: note.count() == 1 and note.first.is_visible(), timeout=10)
    assert "Step" in note.first.inner_text()
    assert TEACH_NOTE.startswith("**Teach mode is on**")
    shot(page, "polish_teach_preset")
    page.get_by_role("button", name="Inspect", exact=True).click()
    assert wait_for(lambda: not session.state.view.stepping, timeout=10)
    assert wait_for(lambda: not note.first.is_visible(), timeout=10)


@pytest.mark.skipif(not URDF.exists(), reason=f"{URDF} not found (../shared/ is absent)")
def test_urdf_header_is_short_and_sliders_keep_its_limits(browser, tmp_path: Path) -> None:
    viewer = serve(tmp_path, str(URDF))
    try:
        page, session = open_page(browser, viewer)
        before = session.controller.computed
        upload = session.panels.source.urdf_upload
        page.set_input_files(
            f"[id='file_upload_{upload._impl.uuid}']",
            files=[{"name": "ur3_robot.urdf", "mimeType": "application/xml",
                    "buffer": URDF.read_bytes()}],
        )  # fmt: skip
        assert wait_for(lambda: session.controller.computed is not before, timeout=60)
        assert wait_for(lambda: "Last change" in session.panels.status.content, timeout=30)
        last = page.locator("p", has_text="Last change")
        assert wait_for(lambda: last.count() == 1, timeout=30)
        header = last.locator("xpath=..")  # the header's paragraphs
        height = header.bounding_box()["height"]  # type: ignore[index]
        line = last.evaluate("el => parseFloat(getComputedStyle(el).lineHeight)")
        lines = height / line
        shot(page, "polish_urdf_header")
        assert lines <= HEADER_LINES_MAX + 0.6, (
            f"the header is {lines:.1f} lines: {header.inner_text()}"
        )
        # Joint sliders: the URDF's <limit> (joint 3 +-pi, the others +-2 pi), in degrees.
        open_tab(page, "View")
        sliders = page.get_by_role("slider")
        assert wait_for(lambda: sliders.count() >= 6, timeout=10)
        ranges = slider_ranges(sliders)
        chain = session.controller.computed.loaded.chain
        expected = [(math.degrees(lo), math.degrees(hi)) for lo, hi in chain.limits]
        assert expected[2] == pytest.approx((-180.0, 180.0), abs=1e-6)
        for want in expected:
            assert any(r == pytest.approx(want, abs=0.01) for r in ranges), (want, ranges)
    finally:
        viewer.stop()


def test_session_description_and_robot_limits(browser, tmp_path: Path) -> None:
    session_file = REPO / "sessions" / "cobra650.yaml"
    viewer = serve(tmp_path, str(session_file))
    try:
        page, _ = open_page(browser, viewer)
        open_tab(page, "Load")
        said = page.locator("p", has_text="Omron Adept Cobra 650 SCARA")
        assert wait_for(lambda: said.count() >= 1, timeout=20), page.inner_text("body")[:1500]
        assert "Session:" in said.first.inner_text()
        shot(page, "polish_session_description")
        # The COBRA's limits from its bundled robot file: sliders in deg and mm.
        robot = load_robot("cobra650")
        open_tab(page, "View")
        sliders = page.get_by_role("slider")
        assert wait_for(lambda: sliders.count() >= 4, timeout=10)
        ranges = slider_ranges(sliders)
        for joint, jt in zip(robot.joints, robot.joint_types, strict=True):
            scale = 180.0 / math.pi if jt == "R" else 1e3
            want = (joint.lower * scale, joint.upper * scale)
            assert any(r == pytest.approx(want, abs=0.01) for r in ranges), (want, ranges)
        assert not any(r == pytest.approx((-360.0, 360.0)) for r in ranges[:3]), ranges
    finally:
        viewer.stop()


def test_keys_step_and_play_and_labels_have_no_markdown(browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "Step")
    page.get_by_role("checkbox", name="Show the construction").check()
    assert wait_for(lambda: page_step(page) == (0, 6), timeout=20)
    page.mouse.click(200, 450)  # the focus on the scene, as a user's would be
    n = page_step(page)[1]  # type: ignore[index]
    for step in range(1, n + 1):
        page.keyboard.press("ArrowRight")
        assert wait_for(lambda step=step: page_step(page) == (step, n), timeout=10), step
        texts = [text for _, text, _, _ in label_nodes(session)]
        assert not any("`" in t or "**" in t for t in texts), (step, texts)
    page.keyboard.press("ArrowLeft")
    assert wait_for(lambda: page_step(page) == (n - 1, n), timeout=10)
    page.keyboard.press("Space")
    assert wait_for(lambda: session.state.view.playing, timeout=10)
    assert wait_for(lambda: page.get_by_role("button", name="Pause", exact=True).count() == 1)
    page.keyboard.press("Space")
    assert wait_for(lambda: not session.state.view.playing, timeout=10)
    shot(page, "polish_keys")
