"""Regenerate the README's viewer screenshots (docs/viewer-*.png) in headless Chromium.

Run from the repository root (needs /usr/bin/chromium, playwright and the paper's
KUKA recording in ../shared/data/faria2019/KUKA)::

    python tests/browser/make_screenshots.py

Six pictures, each of the demo as a newcomer opens it (1400x900):
  viewer-teach.png        the Step tab at the UR3's parallel pair 2-3 (teach mode)
  viewer-diagnostics.png  the Checks tab with an angle tolerance of 0.003 deg,
                          the pair 2-3 then skew, its card and "treat as parallel"
  viewer-upload.png       seven KUKA files uploaded: the panel asks which robot
  viewer-conventions.png  the Tables tab in modified DH with both conventions' frames
                          drawn together ("2 (std)" near axis 3, "2 (mod)" on axis 2)
  viewer-modified-comparison.png  the Tables tab in modified DH scrolled to the nominal
                          comparison: the differences and the nominal within the panel
  viewer-plan.png         Load → Plan a recording after Predict: predicted FK error against the
                          sweep length and the samples per joint

and two of the paper's UR3 recordings (../shared/data/faria2019/UR3), refined:
  viewer-cones.png        the View tab with the axis uncertainty cones on (2σ x factor)
  viewer-residuals.png    the Tables tab's residual charts per joint
"""

from __future__ import annotations

import re
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tests"))

from viewer_clients import wait_for  # noqa: E402

from dhscope.app.viewer.app import ClientSession, ServeConfig, ViewerApp  # noqa: E402
from tests.browser.test_forms_view import (  # noqa: E402
    show_modified_comparison,
    show_side_by_side,
)

DOCS = REPO / "docs"
KUKA = REPO.parent / "shared" / "data" / "faria2019" / "KUKA"
UR3 = REPO.parent / "shared" / "data" / "faria2019" / "UR3"
CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run"]
VIEWPORT = {"width": 1400, "height": 900}
SETTLE_S = 2.5
"""Seconds for the camera's eased move and the last frame to render."""


def open_demo(browser, app: ViewerApp):
    before = set(app.sessions)
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(60_000)
    page.goto(f"{app.url}/?fixedDpr=1")
    page.wait_for_selector("canvas")
    assert wait_for(lambda: set(app.sessions) - before, timeout=60)
    session: ClientSession = app.sessions[(set(app.sessions) - before).pop()]
    assert wait_for(
        lambda: (
            session.controller.computed is not None
            and session.controller.computed.diagnoses is not None
        ),
        timeout=60,
    )
    notice = page.get_by_text("Software WebGL rendering detected")
    if notice.count():
        page.locator(".mantine-Notification-root").filter(has=notice).locator("button").click()
    return page, session


def text_box(page, label: str):
    """A text field by its label (viser's text inputs carry no id of their own)."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[.//input][1]//input"
    ).first


def fill(page, label: str, text: str) -> None:
    box = text_box(page, label)
    box.fill(text)
    box.press("Enter")


def shoot_plan(browser, app: ViewerApp) -> Path:
    """viewer-plan.png: the Load tab's "Plan a recording" of the demo UR3 after Predict,
    its two charts."""
    page, session = open_demo(browser, app)
    page.get_by_role("tab", name="Load").click()
    page.get_by_text("Plan a recording", exact=True).click()  # folded by default
    page.get_by_role("button", name="Predict").click()
    assert wait_for(lambda: session.panels.plan.samples_chart is not None, timeout=120)
    advice = page.get_by_text("Lengthen joint").first
    advice.wait_for()
    advice.scroll_into_view_if_needed()  # both charts and the advice in view
    time.sleep(SETTLE_S)
    path = DOCS / "viewer-plan.png"
    page.screenshot(path=str(path))
    page.close()
    return path


def refinement_shots(browser, tmp: Path) -> None:
    """viewer-cones.png and viewer-residuals.png, of the paper's UR3 recordings."""
    app = ViewerApp(ServeConfig(source=str(UR3), robot="ur3", port=0, sessions_dir=tmp))
    app.start()
    try:
        page, session = open_demo(browser, app)
        assert session.controller.computed.ident.refinement is not None
        page.get_by_role("tab", name="View").click()
        page.get_by_role("checkbox", name="Axis uncertainty (2σ cones, exaggerated)").check()
        cones = session.controller.layers["uncertainty"]
        assert wait_for(lambda: cones.visible and cones.spec is not None, timeout=30)
        time.sleep(SETTLE_S)
        page.screenshot(path=str(DOCS / "viewer-cones.png"))
        page.get_by_role("tab", name="Tables").click()
        page.get_by_text("Residuals per joint", exact=True).click()
        n = session.controller.computed.ident.table.n
        assert wait_for(lambda: page.locator(".uplot canvas").count() >= n, timeout=30)
        page.locator(".uplot").nth(2).scroll_into_view_if_needed()
        time.sleep(1.0)
        page.screenshot(path=str(DOCS / "viewer-residuals.png"))
        page.close()
    finally:
        app.stop()


def main() -> int:
    from playwright.sync_api import sync_playwright

    DOCS.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        app = ViewerApp(ServeConfig(port=0, sessions_dir=Path(tmp)))
        app.start()
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS)
        try:
            page, session = open_demo(browser, app)
            page.get_by_role("tab", name="Step").click()
            for _ in range(2):
                page.get_by_role("button", name="Next").click()
                time.sleep(0.4)
            assert wait_for(lambda: session.state.view.step == 2)
            time.sleep(SETTLE_S)
            page.screenshot(path=str(DOCS / "viewer-teach.png"))
            page.close()

            page, session = open_demo(browser, app)
            page.get_by_role("tab", name="Rules").click()
            fill(page, "Angle tol. (deg)", "0.003")
            assert wait_for(
                lambda: session.controller.computed.ident.relations[1].kind == "skew", timeout=30
            )
            assert wait_for(lambda: session.controller.computed.diagnoses is not None)
            page.get_by_role("tab", name="Checks").click()
            page.get_by_text("Treat 2-3 as parallel").first.wait_for()
            time.sleep(SETTLE_S)
            page.screenshot(path=str(DOCS / "viewer-diagnostics.png"))
            page.close()

            page, session = open_demo(browser, app)
            page.get_by_role("tab", name="Load").click()
            upload = session.panels.source.recording_upload
            for k in range(1, 8):
                page.set_input_files(
                    f"[id='file_upload_{upload._impl.uuid}']",
                    files=[
                        {
                            "name": f"j{k}.csv",
                            "mimeType": "text/csv",
                            "buffer": (KUKA / f"j{k}.csv").read_bytes(),
                        }
                    ],
                )
                assert wait_for(lambda k=k: len(session.state.staged.files) == k)
            page.get_by_text(
                re.compile(r"Identify as iiwa7, .*sawyer or none \(RRRRRRR\)\?")
            ).wait_for()
            time.sleep(1.0)
            page.screenshot(path=str(DOCS / "viewer-upload.png"))
            page.close()

            page, session = open_demo(browser, app)
            show_side_by_side(page, session)  # the browser test's view, exactly
            time.sleep(SETTLE_S)
            page.screenshot(path=str(DOCS / "viewer-conventions.png"))
            page.close()

            page, session = open_demo(browser, app)
            show_modified_comparison(page, session)  # the browser test's view, exactly
            time.sleep(SETTLE_S)
            page.screenshot(path=str(DOCS / "viewer-modified-comparison.png"))
            page.close()

            shoot_plan(browser, app)
            refinement_shots(browser, Path(tmp))
        finally:
            browser.close()
            app.stop()
    for name in (
        "viewer-teach.png",
        "viewer-diagnostics.png",
        "viewer-upload.png",
        "viewer-conventions.png",
        "viewer-modified-comparison.png",
        "viewer-plan.png",
        "viewer-cones.png",
        "viewer-residuals.png",
    ):
        print(DOCS / name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
