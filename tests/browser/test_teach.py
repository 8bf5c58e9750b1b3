"""Teach mode and scene hygiene in a real browser (headless Chromium, 1400x900).

For every step of the UR3 demo and the COBRA 650: the labels drawn must not overlap
(their screen rectangles are computed in the page, from the three.js nodes viser
draws them at and the text measured in the label font), and the step's objects must
project inside the canvas and left of the panel (measured from the DOM). Then the
frames must follow a joint slider, and a tolerance that turns a pair skew must keep
the robot framed. Screenshots go to ``test-artifacts/teach_*.png``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from viewer_clients import wait_for

from dhscope.app.viewer.app import ClientSession, ViewerApp
from dhscope.app.viewer.layers import riding_poses
from tests.browser.pages import (
    VIEWPORT,
    measure,
    open_page,
    open_tab,
    overlaps,
    panel_left,
    serve,
    settle,
    shot,
)

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Page


def check_every_step(page: Page, session: ClientSession, tag: str) -> None:
    open_tab(page, "Step")
    page.get_by_role("checkbox", name="Show the construction").check()
    assert wait_for(lambda: session.state.view.stepping)
    ident = session.controller.computed.ident
    n = len(ident.axes)
    left = panel_left(page)
    for step in range(n + 1):
        if step > 0:
            page.get_by_role("button", name="Next").click()
        assert wait_for(lambda step=step: session.state.view.step == step)
        assert settle(page, session), "the labels are not laid out for the page's camera"
        for phase_label in ("start", "end"):
            if phase_label == "end" and step > 0:
                # The motion slider's number box: the moving frame at frame i.
                slider = session.panels.step.phase
                box = page.locator(f"[id='{slider._impl.uuid}']").locator("xpath=..")
                box.locator("input").last.fill("4")
                box.locator("input").last.press("Enter")
                assert wait_for(lambda: session.state.view.phase == 4.0)
                time.sleep(0.5)  # the moving frame and its label redrawn
            focus = session.controller.stepper.focus_points(ident, step)
            got = measure(page, session, focus)
            shot(page, f"teach_{tag}_step{step}_{phase_label}")
            clash = overlaps(got["labels"])
            assert not clash, f"{tag} step {step} ({phase_label}): labels overlap: {clash}"
            texts = [lab["text"] for lab in got["labels"]]
            assert sum(t.count("frame 0") for t in texts) <= 1, texts
            for lab in got["labels"]:
                x0, y0, x1, y1 = lab["rect"]
                assert x1 <= left + 1 and x0 >= -1, f"{tag} step {step}: {lab} under the panel"
                assert y0 >= -1 and y1 <= VIEWPORT["height"] + 1, f"{tag} step {step}: {lab} cut"
            for x, y, _ in got["points"]:
                assert 0 <= x <= left and 0 <= y <= VIEWPORT["height"], (
                    f"{tag} step {step}: a focus point at ({x:.0f}, {y:.0f}) is out of view "
                    f"(panel from x = {left:.0f})"
                )


def test_every_ur3_step_is_framed_and_readable(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    shot(page, "teach_ur3_first_view")
    # First view: strict normals off, the robot left of the panel.
    assert session.state.view.layers["diagnosis"] is False
    corners = session.controller.layers.scale.corners
    left = panel_left(page)
    assert left <= 0.8 * VIEWPORT["width"]
    assert settle(page, session), "the labels are not laid out for the page's camera"
    got = measure(page, session, corners)
    assert all(0 <= x <= left + 1 for x, _, _ in got["points"]), got["points"]
    # Inspect mode too: the axes' and frames' labels never overlap, none under the panel.
    assert len(got["labels"]) >= 13, [lab["text"] for lab in got["labels"]]
    assert not overlaps(got["labels"]), overlaps(got["labels"])
    assert all(lab["rect"][2] <= left + 1 for lab in got["labels"])
    check_every_step(page, session, "ur3")
    page.close()


def test_every_cobra_step_is_framed_and_readable(browser: Browser, tmp_path: Path) -> None:
    viewer = serve(tmp_path, "cobra650")
    try:
        page, session = open_page(browser, viewer)
        check_every_step(page, session, "cobra")
        page.close()
    finally:
        viewer.stop()


def test_frames_follow_a_joint_slider(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "View")
    slider = session.panels.layers.joint_sliders[1]
    box = page.locator(f"[id='{slider._impl.uuid}']").locator("xpath=..").locator("input").last
    box.fill("-60")
    box.press("Enter")
    assert wait_for(lambda: session.state.view.q is not None)
    ident = session.controller.computed.ident
    want = riding_poses(ident, np.asarray(session.state.view.q))

    def drawn() -> np.ndarray:
        return np.array(
            page.evaluate(
                """(n) => {
                  const m = window.__viserMutable;
                  const back = m.nodeRefFromName["/dhscope/dh"].matrixWorld.clone().invert();
                  return Array.from({length: n}, (_, i) => {
                    const o = m.nodeRefFromName[`/dhscope/dh/frames/frame${i}`];
                    const v = o.position.clone();
                    o.getWorldPosition(v);
                    v.applyMatrix4(back);  // three's world -> viser's (z up)
                    return [v.x, v.y, v.z];
                  });
                }""",
                len(ident.frames),
            )
        )

    assert wait_for(lambda: np.allclose(drawn(), want[:, :3, 3], atol=1e-4), timeout=10)
    moved = np.linalg.norm(want[3, :3, 3] - ident.frames[3].origin)
    assert moved > 0.05  # frame 3 rode with joint 2: far from the recording pose
    got = measure(page, session, want[:, :3, 3])
    frame_labels = [lab for lab in got["labels"] if lab["name"].startswith("/dhscope/labels/frame")]
    assert len(frame_labels) == len(ident.frames)  # the labels ride with their frames
    assert not overlaps(got["labels"]), overlaps(got["labels"])
    shot(page, "teach_frames_ride_on_joint2")
    page.close()


def test_a_skew_pair_keeps_the_scene_framed(browser: Browser, app: ViewerApp) -> None:
    page, session = open_page(browser, app)
    open_tab(page, "Rules")
    # Typed as a person types it (the field keeps 0.003 deg, not a rounded 0.0).
    # The two metric tolerance fields hold 0.5 (deg, mm); the angle's comes first.
    box = page.locator("input.mantine-TextInput-input[value='0.5']").first
    box.fill("0.003")
    box.press("Enter")
    assert wait_for(
        lambda: session.controller.computed.ident.frames[2].relation.kind == "skew", timeout=20
    ), "0.003 deg did not turn pair 2-3 skew"
    assert session.panels.conventions.inputs["angle_tolerance"].value == "0.003"
    ident = session.controller.computed.ident
    far = np.linalg.norm(ident.frames[2].origin - ident.frames[1].origin)
    assert far > 100.0  # the strict normal: hundreds of metres away
    assert settle(page, session), "the labels are not laid out for the page's camera"
    scale = session.controller.layers.scale
    assert scale.extent < 3.0  # the scene is the robot, not the far frame
    got = measure(page, session, scale.corners)
    left = panel_left(page)
    assert all(0 <= x <= left + 1 and 0 <= y <= VIEWPORT["height"] for x, y, _ in got["points"])
    shot(page, "teach_skew_pair_inspect")
    open_tab(page, "Step")
    page.get_by_role("checkbox", name="Show the construction").check()
    for _ in range(2):
        page.get_by_role("button", name="Next").click()
        time.sleep(0.3)
    assert wait_for(lambda: session.state.view.step == 2)
    assert settle(page, session), "the labels are not laid out for the page's camera"
    focus = session.controller.stepper.focus_points(ident, 2)
    got = measure(page, session, focus)
    shot(page, "teach_skew_pair_step2")
    assert not overlaps(got["labels"])
    for lab in got["labels"]:  # the pointer's label too: inside the canvas, left of the panel
        x0, y0, x1, y1 = lab["rect"]
        assert x0 >= -1 and x1 <= left + 1 and y0 >= -1 and y1 <= VIEWPORT["height"] + 1, lab
    assert any(
        ("away" in lab["text"] and "km" in lab["text"]) or " m away" in lab["text"]
        for lab in got["labels"]
    ), [lab["text"] for lab in got["labels"]]
    assert all(0 <= x <= left + 1 for x, _, _ in got["points"])
    assert math.isfinite(far)
    page.close()
