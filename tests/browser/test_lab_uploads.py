"""A ROS bag uploaded in a real browser: chosen in the file dialog, identified as the UR3,
split by its joint states; the table the page shows is the CLI's table of the same bag.

Skipped like tests/browser/test_browser.py when chromium or playwright is missing.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from viewer_clients import wait_for

from dhscope.app.cli import main
from dhscope.app.viewer.app import ViewerApp
from dhscope.identify.io.robots import load_robot
from dhscope.identify.simulate.continuous_take import simulate_take
from tests import ros_bags
from tests.browser.pages import choose, dh_rows, open_page, open_tab, upload

if TYPE_CHECKING:
    from playwright.sync_api import Browser

pytest.importorskip("rosbags")

SHOWN_TOL = 6e-4
"""The page shows 4 decimals (mm, deg): half a unit of the last digit, and rounding."""


def test_a_ros_bag_uploaded_in_the_browser_gives_the_clis_table(
    browser: Browser, app: ViewerApp, tmp_path: Path
) -> None:
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=5e-5, rotation_noise=1e-4, seed=5)
    bag = ros_bags.write_bag(
        tmp_path / "calib.bag",
        "ros1",
        take.times,
        take.points,
        take.quaternions,
        take.q,
        robot.joint_names,
    )
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["identify", str(bag), "--robot", "ur3", "--format", "json"]) == 0
    rows = json.loads(out.getvalue())["dh"]
    want = np.array(
        [[r["a"] * 1e3, np.degrees(r["alpha"]), r["d"] * 1e3, np.degrees(r["theta"])] for r in rows]
    )
    page, session = open_page(browser, app)
    open_tab(page, "Load")
    upload(page, session.panels.source.recording_upload, bag.name, bag.read_bytes())
    page.get_by_text("calib.bag received").wait_for()
    choose(page, session.panels.source.identify_as, "ur3")
    page.get_by_role("button", name="Identify 1 file").click()

    def split() -> bool:
        loaded = session.controller.computed.loaded
        return loaded.take is not None and loaded.recording.n_joints == 6

    assert wait_for(split, timeout=60, interval=0.3), [
        n for n in session.controller.computed.loaded.recording.notes
    ]
    shown = dh_rows(page)
    values = np.array([[float(c.split(" ±")[0]) for c in row[2:6]] for row in shown])
    np.testing.assert_allclose(values, want, atol=SHOWN_TOL)
    page.close()
