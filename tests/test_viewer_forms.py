"""The Standard / Modified switch and the side-by-side view, through the Python handles.

Truth is :mod:`identify.modified` applied to the tab's own identification (the
modified table is written from the standard frames) and the exported file read
back by :mod:`identify.robots` as a nominal.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from viewer_clients import Tab, click, open_tab, upload

from dhscope.app.sessions import load_session
from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.app.viewer.modified_step_model import modified_motion_sizes, modified_step_count
from dhscope.app.viewer.step_model import ZERO_MOTION
from dhscope.app.viewer.step_schedule import ModifiedPlaySchedule
from dhscope.identify.forms.all_forms import describe_convention
from dhscope.identify.forms.export import table_markdown
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.forms.modified import (
    modified_difference,
    modified_frame_poses,
    standard_to_modified,
)
from dhscope.identify.io.robots import read_robot_file
from dhscope.identify.pipeline import compare_with_nominal

ROUND_TRIP_TOL = 1e-9
"""m and rad: the YAML holds SI values to full precision (repr floats), so a reloaded
table differs from the identified one only by float round-off."""

SHOWN_DIGIT_MM_DEG = 1e-4
"""The DH table's last digit (4 decimals of mm and of degrees): a shown cell is the
value rounded to it, so it is off by half of it at most (and a little float slack)."""
SHOWN_TOL_MM_DEG = 0.5 * SHOWN_DIGIT_MM_DEG * (1 + 1e-6)


def _rows(markdown: str) -> list[str]:
    return [ln for ln in markdown.splitlines() if ln.startswith("| ") and "---" not in ln]


def test_modified_switch_shows_the_modified_rows_of_the_same_identification(tab: Tab) -> None:
    ident = tab.controller.computed.ident
    standard_rows = _rows(tab.panels.tables.dh_table.content)
    assert len(standard_rows) == 1 + 6  # header, six joints

    tab.panels.tables.dh_switch.value = "Modified"
    assert tab.session.state.view.dh == "modified"
    shown = tab.panels.tables.dh_table.content
    warned = tab.controller.computed.warnings_by_row or None  # the parallel pair's row
    expected = table_markdown(standard_to_modified(ident.table), warnings_by_row=warned)
    assert _rows(shown) == _rows(expected)  # identify.modified's rows, flange F included
    assert _rows(shown)[-1].startswith("| F ")
    assert describe_convention("modified") in shown  # the formula heads the table
    # Row 2 of the modified table holds a_1, alpha_1 of the standard table (frame on axis 2).
    std = ident.table.as_array()
    mod = standard_to_modified(ident.table).as_array()
    assert mod[1, 0] == pytest.approx(std[0, 0]) and mod[1, 1] == pytest.approx(std[0, 1])
    comparison = tab.panels.tables.comparison_table.content
    assert "modified DH" in comparison and "| F " in comparison

    tab.panels.tables.dh_switch.value = "Standard"
    assert _rows(tab.panels.tables.dh_table.content) == standard_rows
    assert "modified DH" not in tab.panels.tables.comparison_table.content


def test_modified_export_reloads_as_a_nominal_with_zero_difference(
    tab: Tab, tmp_path: Path
) -> None:
    tab.panels.tables.dh_switch.value = "Modified"
    for kind in ("yaml", "csv", "markdown", "rtb", "urdf"):
        click(tab.panels.session.export_buttons[kind])
    files = dict(tab.downloads)
    doc = yaml.safe_load(files["ur3_dh.yaml"])
    assert doc["convention"] == "modified"
    assert len(doc["dh"]) == 7  # six joints and the flange row
    assert b"RevoluteMDH" in files["ur3_dhrobot.py"]
    assert b"| F " in files["ur3_dh.md"]
    assert b"<robot" in files["ur3_identified.urdf"]  # the same robot either way

    path = tmp_path / "modified.yaml"
    path.write_bytes(files["ur3_dh.yaml"])
    nominal = read_robot_file(path)
    assert nominal.dh_convention == "modified"
    ident = tab.controller.computed.ident
    comp = compare_with_nominal(ident.table, nominal.dh)
    assert np.abs(comp.difference).max() < ROUND_TRIP_TOL
    assert comp.fk_max < ROUND_TRIP_TOL
    diff = modified_difference(standard_to_modified(ident.table), standard_to_modified(nominal.dh))
    assert np.abs(diff).max() < ROUND_TRIP_TOL


def test_standard_export_is_unchanged_by_default(tab: Tab) -> None:
    click(tab.panels.session.export_buttons["yaml"])
    doc = yaml.safe_load(dict(tab.downloads)["ur3_dh.yaml"])
    assert doc.get("convention", "standard") == "standard" and len(doc["dh"]) == 6


def _numbers(row: str) -> list[float]:
    """The numeric cells of a markdown table row (its first cell, the row label, dropped;
    a refined cell's ± and what follows it dropped)."""
    cells = [c.strip() for c in row.strip("|").split("|")][1:]
    return [float(c.split("±")[0].replace("−", "-")) for c in cells if c and c[0] in "-−0123456789"]


def test_saved_modified_session_reopens_modified_in_a_new_tab(app: ViewerApp, tab: Tab) -> None:
    tab.panels.tables.dh_switch.value = "Modified"
    tab.panels.session.session_name.value = "modified view"
    click(tab.panels.session.save_session)
    saved = app.config.sessions_dir / "modified view.yaml"
    assert saved.is_file(), tab.notes
    assert yaml.safe_load(saved.read_text(encoding="utf-8"))["dh_convention"] == "modified"
    click(tab.panels.session.export_buttons["session"])  # the download carries it too
    name, data = tab.downloads[-1]
    assert name == "ur3_session.yaml" and load_session(data).dh_convention == "modified"

    fresh = open_tab(app)  # a new browser tab opens in Standard, as always
    try:
        assert fresh.panels.tables.dh_switch.value == "Standard"
        assert "modified view.yaml" in fresh.panels.session.session_choice.options
        fresh.panels.session.session_choice.value = "modified view.yaml"
        click(fresh.panels.session.load_session)
        assert not fresh.errors(), fresh.errors()
        assert fresh.session.state.view.dh == "modified"
        assert fresh.panels.tables.dh_switch.value == "Modified"
        assert fresh.panels.step.dh_switch.value == "Modified"
        # The table shown is identify.modified's rows of the reloaded identification.
        ident = fresh.controller.computed.ident
        expected = standard_to_modified(ident.table).with_flange().copy()  # (n+1, 4) m, rad
        expected[:, [0, 2]] *= 1e3
        expected[:, [1, 3]] = np.degrees(expected[:, [1, 3]])
        rows = _rows(fresh.panels.tables.dh_table.content)[1:]  # header dropped
        assert len(rows) == ident.table.n + 1 and rows[-1].startswith("| F ")
        shown = np.array([_numbers(r)[:4] for r in rows])  # mm, deg, mm, deg
        np.testing.assert_allclose(shown, expected, rtol=0, atol=SHOWN_TOL_MM_DEG)
        # ... and it is the saving tab's robot: the same identification, reloaded.
        before = standard_to_modified(tab.controller.computed.ident.table).with_flange()
        expected = standard_to_modified(ident.table).with_flange()
        np.testing.assert_allclose(expected, before, atol=ROUND_TRIP_TOL)

        # A session saved before the switch was stored (no dh_convention) opens Standard.
        fresh.session.state.view.dh = "modified"
        text = saved.read_text(encoding="utf-8").replace("dh_convention: modified\n", "")
        upload(fresh.panels.session.session_upload, "older.yaml", text.encode())
        assert not fresh.errors(), fresh.errors()
        assert fresh.panels.tables.dh_switch.value == "Standard"
        assert not _rows(fresh.panels.tables.dh_table.content)[-1].startswith("| F ")
    finally:
        fresh.headless.close()


# ----------------------------------------------------------------------------- Step tab

LINE_TOL = 1e-9
"""m: a modified frame's origin lies on its axis up to rounding (exact chain)."""


def _rx(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tx(dist: float) -> np.ndarray:
    out = np.eye(4)
    out[0, 3] = dist
    return out


@dataclass(frozen=True)
class Line:
    point: np.ndarray
    direction: np.ndarray


def _distance_to_axis(point: np.ndarray, axis) -> float:
    rel = point - axis.point
    return float(np.linalg.norm(rel - (rel @ axis.direction) * axis.direction))


def test_step_tab_switch_builds_the_modified_frames_in_craigs_order(tab: Tab) -> None:
    ident = tab.controller.computed.ident
    n = ident.table.n
    step_tab = tab.panels.step
    step_tab.dh_switch.value = "Modified"
    assert tab.panels.tables.dh_switch.value == "Modified"  # one field, both switches
    step_tab.stepping.value = True
    step_tab.step.value = 2
    assert step_tab.step.max == n + 1  # frames 0..n and the flange row
    assert "on axis 2" in step_tab.text.content
    drawn = tab.controller.modified_stepper
    assert drawn.handles and not tab.controller.stepper.handles  # one construction at a time

    # Craig's order: after the first motion frame 1 has only twisted by alpha_1 about x1.
    mod = standard_to_modified(ident.table)
    frames = modified_frame_poses(mod, ident.home)
    a1, alpha1 = ident.table.rows[0].a, ident.table.rows[0].alpha  # row 2's a_1, alpha_1
    step_tab.phase.value = 1.0
    np.testing.assert_allclose(drawn.moving_pose, frames[1] @ _rx(alpha1), atol=1e-12)
    step_tab.phase.value = 2.0
    np.testing.assert_allclose(drawn.moving_pose, frames[1] @ _rx(alpha1) @ _tx(a1), atol=1e-12)
    step_tab.phase.value = 4.0
    np.testing.assert_allclose(drawn.moving_pose, frames[2], atol=1e-12)
    # Modified frame 2 is on axis 2, the z line of the standard frame 1 (the identified,
    # refined, frames: the geometric fits in ident.axes sit um away from them).
    std = frame_poses(ident.table, ident.home)
    axis2 = Line(std[1][:3, 3], std[1][:3, 2])
    assert _distance_to_axis(drawn.moving_pose[:3, 3], axis2) < LINE_TOL
    assert _distance_to_axis(std[2][:3, 3], axis2) > 0.05  # the standard frame 2 is not

    # Labels in the standard format, Craig's symbols and order.
    step_tab.phase.value = 0.5
    label = drawn.label_texts["moving"]  # merged with "frame 1": the origin has not moved
    assert re.fullmatch(r"α2 \(1 of 4\): -?\d+\.\d of -?\d+\.\d deg / frame 1", label), label
    step_tab.phase.value = 2.5
    assert re.match(r"θ2 \(3 of 4\): ", drawn.label_texts["moving"])
    assert "**▶ θ2" in step_tab.text.content or "**▶ turn θ2" in step_tab.text.content
    # The flange step lands on the last frame, the standard frame n.
    step_tab.step.value = n + 1
    step_tab.phase.value = 4.0
    standard_last = frame_poses(ident.table, ident.home)[n]  # the standard table's frame n
    np.testing.assert_allclose(drawn.moving_pose, standard_last, atol=1e-9)
    assert drawn.label_texts["moving"] == "frame F (goal)"  # landed: merged with the goal

    step_tab.dh_switch.value = "Standard"
    assert step_tab.step.max == n
    assert tab.controller.stepper.handles and not drawn.handles
    step_tab.phase.value = 0.5
    assert re.match(r"θ\d \(1 of 4\): ", tab.controller.stepper.label_texts["moving"])


def test_modified_player_plays_every_step_to_the_flange(tab: Tab) -> None:
    ident = tab.controller.computed.ident
    player = ModifiedPlaySchedule()
    player.start(ident, 0)
    step, phase, playing, visited = 0, 0.0, True, set()
    for _ in range(10_000):
        step, phase, playing = player.tick(ident, step, phase, 0.25)
        visited.add(step)
        if not playing:
            break
    assert not playing and (step, phase) == (modified_step_count(ident) - 1, 4.0)
    # Every step with a motion is played; a step is skipped only when nothing moves in it.
    for k in range(1, modified_step_count(ident)):
        moves = max(modified_motion_sizes(ident, k)) > ZERO_MOTION
        assert (k in visited) or not moves


# ----------------------------------------------------------------------------- side by side


def _disjoint(a, b) -> bool:
    return min(a[2], b[2]) <= max(a[0], b[0]) or min(a[3], b[3]) <= max(a[1], b[1])


def test_side_by_side_draws_both_conventions_frames_labelled_without_overlap(tab: Tab) -> None:
    ident = tab.controller.computed.ident
    n = ident.table.n
    tab.panels.tables.side_by_side.value = True
    layer = tab.controller.forms_layer
    assert layer.has_content
    assert not tab.controller.layers["frames"].visible  # its labels would say it twice
    # Standard frame i on axis i+1, modified frame i on axis i: the same arm.
    # Both from the table: its axis i+1 is z of its (standard) frame i.
    table_frames = frame_poses(ident.table, ident.home)
    np.testing.assert_allclose(layer.standard_poses, table_frames, atol=1e-12)
    for i in range(1, n):
        table_axis = Line(table_frames[i - 1][:3, 3], table_frames[i - 1][:3, 2])
        assert _distance_to_axis(layer.modified_poses[i][:3, 3], table_axis) < LINE_TOL
    np.testing.assert_allclose(layer.modified_poses[-1], layer.standard_poses[-1], atol=1e-9)
    texts = {s.text for s in layer.label_specs()}
    assert {"2 (std)", "2 (mod)", "F (mod)", f"{n} (std)"} <= texts

    # One label board for axes and frames: every label placed, none overlapping.
    board = tab.controller.director.labels
    placed = board.placed
    said = " / ".join(p.text for p in placed)
    assert "2 (std)" in said and "2 (mod)" in said and "F (mod)" in said
    rects = [p.rect for p in placed]
    for k, a in enumerate(rects):
        for b in rects[k + 1 :]:
            assert _disjoint(a, b), said

    # It follows the joint sliders, and goes while stepping and when switched off.
    slider = tab.panels.layers.joint_sliders[0]
    slider.value = slider.value + 30.0
    q = np.array(tab.session.state.view.q)
    mod = modified_frame_poses(standard_to_modified(ident.table), q)
    np.testing.assert_allclose(layer.modified_poses, mod, atol=1e-12)
    tab.panels.step.stepping.value = True
    assert not layer.has_content
    tab.panels.step.stepping.value = False
    assert layer.has_content
    tab.panels.tables.side_by_side.value = False
    assert not layer.has_content and not layer.label_specs()
    assert tab.controller.layers["frames"].visible
    assert "2 (mod)" not in " / ".join(p.text for p in board.placed)


# ----------------------------------------------------------------------------- --dh


def test_serve_dh_modified_opens_every_tab_in_modified(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import threading

    from dhscope.app import cmd_serve
    from dhscope.app.cli import build_parser
    from dhscope.app.viewer import app as app_module

    with pytest.raises(SystemExit) as bad:
        build_parser().parse_args(["serve", "--dh", "craig"])
    assert bad.value.code == 2
    args = build_parser().parse_args(
        ["serve", "--dh", "modified", "--port", "0", "--sessions-dir", str(tmp_path)]
    )
    apps: list[ViewerApp] = []

    class Recorder(app_module.ViewerApp):
        def __init__(self, config: ServeConfig) -> None:
            super().__init__(config)
            apps.append(self)

    monkeypatch.setattr(app_module, "ViewerApp", Recorder)
    ready, stop = threading.Event(), threading.Event()
    thread = threading.Thread(
        target=cmd_serve.run, args=(args,), kwargs={"ready": ready, "stop": stop}, daemon=True
    )
    thread.start()
    try:
        assert ready.wait(60), "the server did not start"
        t = open_tab(apps[0])
        try:
            assert t.session.state.view.dh == "modified"
            assert t.panels.tables.dh_switch.value == "Modified"
            assert t.panels.step.dh_switch.value == "Modified"
            assert _rows(t.panels.tables.dh_table.content)[-1].startswith("| F ")
            t.panels.tables.dh_switch.value = "Standard"  # still a switch
            assert not _rows(t.panels.tables.dh_table.content)[-1].startswith("| F ")
        finally:
            t.headless.close()
    finally:
        stop.set()
        thread.join(10)


@pytest.mark.parametrize(
    ("flag", "opens"), [(None, "modified"), ("standard", "standard"), ("modified", "modified")]
)
def test_serving_a_saved_modified_session_opens_it_modified_unless_dh_says_otherwise(
    app: ViewerApp, tab: Tab, tmp_path: Path, flag: str | None, opens: str
) -> None:
    """``dhscope serve saved.yaml``: a session saved in Modified opens every tab in
    Modified, as loading it in a tab does; an explicit ``--dh`` wins."""
    from dhscope.app.cli import build_parser

    tab.panels.tables.dh_switch.value = "Modified"
    click(tab.panels.session.export_buttons["session"])
    _, data = tab.downloads[-1]
    path = tmp_path / "saved.yaml"
    path.write_bytes(data)
    argv = ["serve", str(path), "--port", "0"] + (["--dh", flag] if flag else [])
    args = build_parser().parse_args(argv)
    viewer = ViewerApp(ServeConfig(source=str(path), port=0, sessions_dir=tmp_path, dh=args.dh))
    viewer.start()
    try:
        t = open_tab(viewer)
        try:
            assert t.session.state.view.dh == opens
            assert t.panels.tables.dh_switch.value == opens.capitalize()
            assert _rows(t.panels.tables.dh_table.content)[-1].startswith("| F ") == (
                opens == "modified"
            )
        finally:
            t.headless.close()
    finally:
        viewer.stop()
