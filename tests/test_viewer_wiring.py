"""The viewer's GUI wiring, Python-side: handle values assigned as a browser would set them.

Each test opens its own headless tab (a real viser client over the websocket, no
browser), so every test starts from a fresh per-tab state. Assigning ``handle.value``
fires the callbacks synchronously (viser), and the controller's update runs inside
that call: after the assignment, the tab's state, panels and scene are up to date.
Uploads cannot be assigned; :func:`upload` fires the upload callbacks as viser does.
"""

from __future__ import annotations

import math
import re
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import yaml
from viewer_clients import Tab, click, open_tab, plain, upload, wait_for
from viser import GuiApi

from dhscope.app.sessions import load_session
from dhscope.app.viewer import compute as compute_module
from dhscope.app.viewer import step_schedule as schedule_module
from dhscope.app.viewer.app import ServeConfig, ViewerApp
from dhscope.app.viewer.panels import NO_ROBOT, parse_home, parse_offsets
from dhscope.app.viewer.state import ConventionChoice
from tests.paper_data import TABLE_II, TOL_MM

UR3_TABLE_II = TABLE_II["UR3"]
TABLE_II_TOL = TOL_MM  # mm and deg alike: Table II prints 4 decimals


# ----------------------------------------------------------------------------- startup


def test_demo_is_ur3_recommended_with_one_row_per_joint(tab: Tab) -> None:
    comp = tab.controller.computed
    assert comp.loaded.robot.name == "ur3"
    assert comp.loaded.simulated
    assert comp.choice == ConventionChoice("recommended")
    # Recommended + a nominal: the parallel pair's d follows the nominal (0).
    assert abs(tab.table[1, 2]) < 0.5
    rows = [ln for ln in tab.panels.tables.dh_table.content.splitlines() if ln.startswith("| ")]
    assert len(rows) == 2 + 6  # header, alignment, six joints
    assert "ur3" in tab.panels.status.content
    assert tab.panels.source.robot.value == "ur3"
    assert tab.panels.source.joint_types.value == "RRRRRR"
    assert tab.panels.source.home.value == "0, 0, -90, 0, 90, 0"
    assert "Forward kinematics" in tab.panels.tables.comparison_table.content
    assert "axes 2-3" in tab.panels.diagnostics.text.content
    assert tab.panels.diagnostics.cards[0][0].label.startswith("Axes 2-3")
    assert len(tab.panels.layers.joint_sliders) == 6
    drawn = tab.controller.layers
    assert drawn["points"].has_content and drawn["stick"].has_content
    assert tab.controller.urdf_model.has_content  # the UR3's URDF with its meshes


def test_localhost_by_default_and_no_share_button(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert (ServeConfig().host, ServeConfig().port) == ("127.0.0.1", 8080)
    themes: list[dict] = []
    real = GuiApi.configure_theme
    monkeypatch.setattr(
        GuiApi, "configure_theme", lambda self, **kw: themes.append(kw) or real(self, **kw)
    )
    viewer = ViewerApp(ServeConfig(port=0, sessions_dir=tmp_path))
    viewer.start()
    try:
        assert viewer.url.startswith("http://127.0.0.1:")
        t = open_tab(viewer)
        t.headless.close()
    finally:
        viewer.stop()
    assert len(themes) == 2  # the server's, then the tab's
    assert all(kw["show_share_button"] is False for kw in themes)


# ----------------------------------------------------------------------------- conventions


def test_parallel_origin_changes_d2_not_the_kinematics_and_does_not_refit(
    tab: Tab, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = []
    real_fit = compute_module.fit_axes
    monkeypatch.setattr(
        compute_module, "fit_axes", lambda *a, **k: calls.append(1) or real_fit(*a, **k)
    )
    widget = tab.panels.conventions.inputs["parallel_origin"]
    widget.value = "paper"
    assert tab.table[1, 2] == pytest.approx(112.36, abs=0.2)
    # One line in the header, in the panel's words; the details in the Conventions tab.
    change = tab.controller.last_change
    assert change.startswith("Parallel origin: nominal -> paper · FK moved ")
    assert "\n" not in change and "parallel_origin" not in change
    details = tab.panels.conventions.change_info.content
    assert "- Parallel origin: nominal -> paper" in details and "112.3" in details
    fk_mm = float(details.split("max FK difference ")[1].split(" mm")[0])
    assert fk_mm < 0.02  # same robot (within the noise of near-parallel fitted axes)
    # The moved cells are marked in the DH table, for a moment.
    d2 = [ln for ln in tab.panels.tables.dh_table.content.splitlines() if ln.startswith("| 2 ")]
    assert "<mark>112.3" in d2[0]
    widget.value = "previous-origin"
    assert abs(tab.table[1, 2]) < 0.05
    details = tab.panels.conventions.change_info.content
    assert "d2 112.3" in details
    assert "-> -0.00 mm" in details or "-> 0.00 mm" in details
    assert calls == []  # a convention change reuses the fits
    assert tab.panels.status.content.count("Last change") == 1
    assert tab.panels.status.content.count("Parallel origin") == 1
    # The second change's cells stay marked until the next change, and the Tables tab's
    # label counts them (the table is on another tab: a mark that fades is never seen).
    time.sleep(2.0)
    d2 = [ln for ln in tab.panels.tables.dh_table.content.splitlines() if ln.startswith("| 2 ")]
    assert "<mark>" in d2[0]
    assert tab.panels.tables_tab._label.startswith("Tables (")


def test_a_change_beyond_the_fit_residuals_says_which_table_fits_better(
    tab: Tab, faria_data: Path
) -> None:
    for name, content in _ur3_files(faria_data):
        upload(tab.panels.source.recording_upload, name, content)
    click(tab.panels.source.apply_uploads)
    tab.panels.conventions.preset.value = "paper"  # moves the FK by ~0.08 mm (UR3)
    details = tab.panels.conventions.change_info.content
    assert "Preset" not in tab.controller.last_change  # fields, not the preset's name
    assert "Copy previous x: off -> on" in details
    assert "Recorded points from each model (RMS): previous" in details
    old, new = (float(x) for x in re.findall(r"(\d+\.\d+) mm", details.split("(RMS)")[1])[:2])
    # The paper's approximating rules (frames not orthonormal, x copied) fit the
    # paper's own UR3 recording worse than the recommended ones: ~0.10 against 0.04 mm.
    assert old < new - 0.01
    assert "the previous table fits them better" in details


def test_circle_fit_change_refits_once(tab: Tab) -> None:
    cache = tab.controller.computed.loaded.fits_cache
    before = len(cache)
    tab.panels.conventions.inputs["circle_fit"].value = "geometric"
    assert len(cache) == before + 1
    assert tab.controller.computed.conventions.circle_fit == "geometric"
    assert tab.controller.computed.ident.fits[0].method == "geometric"


def test_preset_resets_overrides_and_shows_the_presets_values(tab: Tab) -> None:
    tab.panels.conventions.inputs["sign_rule"].value = "continuity"
    assert tab.session.state.conventions.overrides == (("sign_rule", "continuity"),)
    tab.panels.conventions.preset.value = "paper"
    assert tab.session.state.conventions == ConventionChoice("paper")
    conv = tab.controller.computed.conventions
    assert conv.preset == "paper" and conv.parallel_origin == "paper"
    assert tab.panels.conventions.inputs["parallel_origin"].value == "paper"
    assert tab.panels.conventions.inputs["tolerance_mode"].value == "raw"
    # UR3 under the paper's rules: the paper's d2 ~ 112 mm, flagged in the table.
    assert tab.table[1, 2] == pytest.approx(112.36, abs=0.2)
    assert "⚠" in tab.panels.tables.dh_table.content


def test_tolerances_are_typed_in_degrees_and_mm(tab: Tab) -> None:
    angle = tab.panels.conventions.inputs["angle_tolerance"]
    assert angle.value == "0.5"  # degrees shown
    angle.value = "0.003"  # below the fitted ~0.004 deg of pair 2-3: it becomes skew
    conv = tab.controller.computed.conventions
    assert conv.angle_tolerance == pytest.approx(math.radians(0.003), rel=1e-12)
    assert angle.value == "0.003"  # kept as typed, not rounded to a step
    kinds = [r.kind for r in tab.controller.computed.ident.relations]
    assert kinds[1] == "skew"
    assert "classified skew" in tab.panels.tables.dh_table.content  # warned in the table
    tab.panels.conventions.inputs["distance_tolerance"].value = "0.0005"
    assert tab.controller.computed.conventions.distance_tolerance == pytest.approx(5e-7)
    assert tab.panels.conventions.inputs["distance_tolerance"].value == "0.0005"


def test_fields_of_the_other_tolerance_mode_are_disabled(tab: Tab) -> None:
    inputs = tab.panels.conventions.inputs
    assert inputs["raw_tolerance"].disabled  # metric by default (recommended)
    assert not inputs["angle_tolerance"].disabled
    inputs["tolerance_mode"].value = "raw"
    assert not inputs["raw_tolerance"].disabled
    assert inputs["angle_tolerance"].disabled and inputs["distance_tolerance"].disabled


def test_simulated_noise_keeps_what_was_typed(tab: Tab) -> None:
    tab.panels.source.sim_noise.value = "0.0005"
    assert tab.controller.computed.loaded.inputs.simulation.noise == pytest.approx(5e-7)
    assert tab.panels.source.sim_noise.value == "0.0005"
    tab.panels.source.sim_noise.value = "-1"
    assert "'-1'" in plain(tab.panels.source.refused_note.content)
    assert tab.controller.computed.loaded.inputs.simulation.noise == pytest.approx(5e-7)


def test_zero_tolerance_is_refused_and_the_panel_set_back(tab: Tab) -> None:
    before = tab.controller.computed
    widget = tab.panels.conventions.inputs["angle_tolerance"]
    widget.value = "0.0"
    note = plain(tab.panels.conventions.refused_note.content)
    assert "positive" in note and "'0.0'" in note  # the value as typed
    assert tab.controller.computed is before
    assert widget.value == "0.0"  # kept while the user types on
    widget.value = "0,003"
    assert "'0,003'" in plain(tab.panels.conventions.refused_note.content)
    tab.panels.conventions.preset.value = "paper"  # the preset's values replace it
    assert tab.panels.conventions.refused_note.content == ""
    assert widget.value == "0.5"


def test_switching_back_reuses_the_identification(tab: Tab) -> None:
    widget = tab.panels.conventions.inputs["parallel_origin"]
    first = tab.controller.computed.ident
    widget.value = "paper"
    widget.value = "nominal"
    assert tab.controller.computed.ident is first


# ----------------------------------------------------------------------------- loading


def _ur3_files(data: Path) -> list[tuple[str, bytes]]:
    return [(f"j{k}.csv", (data / "UR3" / f"j{k}.csv").read_bytes()) for k in range(1, 7)]


def test_uploading_the_ur3_recordings_gives_table_ii_under_the_paper_preset(
    tab: Tab, faria_data: Path
) -> None:
    tab.panels.conventions.preset.value = "paper"
    files = _ur3_files(faria_data)
    for name, content in files[:5]:
        upload(tab.panels.source.recording_upload, name, content)
        assert tab.controller.computed.loaded.simulated  # staged, not identified
    assert r"j5\.csv" in tab.panels.source.staged_info.content  # escaped markdown
    upload(tab.panels.source.recording_upload, *files[5])
    # Six files: the panel asks which 6-joint robot's protocol goes with them.
    assert "Identify as irb140, mico, ur3 or none (RRRRRR)?" in (
        tab.panels.source.staged_info.content
    )
    assert tab.controller.computed.loaded.simulated  # not before the user says so
    assert tab.panels.source.identify_as.value == "ur3"  # the loaded robot fits: offered
    click(tab.panels.source.apply_uploads)
    comp = tab.controller.computed
    assert not comp.loaded.simulated
    assert comp.loaded.sources == tuple(f"j{k}.csv" for k in range(1, 7))
    np.testing.assert_allclose(tab.table, np.array(UR3_TABLE_II), atol=TABLE_II_TOL)
    assert comp.ident.comparison is not None  # the UR3's nominal, from the robot
    assert "**Identified** as ur3" in tab.panels.source.staged_info.content
    assert not tab.errors()


def test_joint_order_comes_from_the_names_and_is_editable(tab: Tab, faria_data: Path) -> None:
    tab.panels.conventions.preset.value = "paper"
    files = _ur3_files(faria_data)
    for name, content in reversed(files):
        upload(tab.panels.source.recording_upload, name, content)
    click(tab.panels.source.apply_uploads)
    # Identified in name order whatever the upload order.
    assert tab.panels.source.order.value == "j1.csv, j2.csv, j3.csv, j4.csv, j5.csv, j6.csv"
    np.testing.assert_allclose(tab.table, np.array(UR3_TABLE_II), atol=TABLE_II_TOL)
    tab.panels.source.order.value = "j1.csv, j2.csv, j3.csv"  # not every file: refused
    assert "missing j4.csv, j5.csv, j6.csv" in tab.errors()[-1][1]
    # The refused order is not left in the field: it shows the order in use again.
    assert tab.panels.source.order.value == "j1.csv, j2.csv, j3.csv, j4.csv, j5.csv, j6.csv"
    np.testing.assert_allclose(tab.table, np.array(UR3_TABLE_II), atol=TABLE_II_TOL)
    tab.panels.source.order.value = "j2.csv, j1.csv, j3.csv, j4.csv, j5.csv, j6.csv"
    assert tab.controller.computed.loaded.sources[:2] == ("j2.csv", "j1.csv")
    assert not np.allclose(tab.table, np.array(UR3_TABLE_II), atol=1.0)  # other axes, other rows


def test_bad_upload_notifies_and_keeps_the_previous_table(tab: Tab) -> None:
    before = tab.controller.computed
    shown = tab.panels.tables.dh_table.content
    upload(tab.panels.source.recording_upload, "j1.csv", b"1,2,3\nnot,a,number\n")
    assert tab.errors()
    _, body, _ = tab.errors()[-1]
    assert "j1.csv" in body and "line 2" in body
    assert tab.controller.computed is before
    assert tab.panels.tables.dh_table.content == shown
    assert tab.session.state.staged.files == []


def test_oversize_upload_is_refused(app: ViewerApp, tab: Tab) -> None:
    tab.controller.stager.max_bytes = 1000  # the cap's check, without a 50 MB test file
    upload(tab.panels.source.recording_upload, "j1.csv", b"0.1,0.2,0.3\n" * 200)
    assert "over the upload limit" in tab.errors()[-1][1]


def test_upload_names_are_escaped(tab: Tab, faria_data: Path) -> None:
    content = (faria_data / "UR3" / "j1.csv").read_bytes()
    upload(tab.panels.source.recording_upload, "<img src=x onerror=alert(1)>j1.csv", content)
    assert "<img" not in tab.panels.source.staged_info.content
    assert "&lt;img" in tab.panels.source.staged_info.content


def test_bad_home_is_refused_beside_the_field_while_typing(tab: Tab) -> None:
    """Text fields arrive at every keystroke: a text on its way ("0, 0, -9") is said
    not applied next to the field, kept there, and never notified."""
    before = tab.controller.computed
    tab.panels.source.home.value = "0, 0, nope"
    note = plain(tab.panels.source.refused_note.content)
    assert "initial positions" in note and "nope" in note
    assert tab.panels.source.home.value == "0, 0, nope"  # the user's text stays
    tab.panels.source.home.value = "1, 2, 3"
    assert "3 values for 6 joints" in plain(tab.panels.source.refused_note.content)
    assert tab.controller.computed is before
    assert not tab.errors()
    tab.panels.source.home.value = "0, 0, -90, 0, 90, 10"  # corrected: applied
    assert tab.panels.source.refused_note.content == ""
    assert tab.controller.computed.loaded.home[5] == pytest.approx(math.radians(10))
    tab.panels.source.home.value = "0, 0, "
    tab.panels.source.robot.value = "irb140"  # another source: its values shown
    assert tab.panels.source.home.value == "0, 0, 0, 0, 0, 0"
    assert tab.panels.source.refused_note.content == ""


def test_typed_values_are_converted_to_si() -> None:
    assert parse_home("90, 10", "RP") == pytest.approx((math.pi / 2, 0.01))
    assert parse_offsets("3: 100, 0, 0") == ((3, (0.1, 0.0, 0.0)),)


def test_robot_menu_loads_another_robot_and_a_bad_urdf_keeps_it(tab: Tab) -> None:
    before = np.array(tab.session.client.camera.look_at)
    tab.panels.source.robot.value = "irb140"
    comp = tab.controller.computed
    # The camera is re-aimed at the new robot (the IRB 140 is larger than the UR3).
    assert not np.allclose(tab.session.client.camera.look_at, before)
    assert comp.loaded.robot.name == "irb140"
    assert len(tab.panels.layers.joint_sliders) == 6
    upload(tab.panels.source.urdf_upload, "evil.urdf", b"<!DOCTYPE x [<!ENTITY a 'b'>]><robot/>")
    assert tab.errors() and "evil.urdf" in tab.errors()[-1][1]
    assert tab.controller.computed is comp
    assert tab.panels.source.robot.value == "irb140"


def test_urdf_upload_gives_model_dh_and_a_simulated_recording(tab: Tab, shared_urdfs: Path) -> None:
    upload(tab.panels.source.urdf_upload, "iiwa7.urdf", (shared_urdfs / "iiwa7.urdf").read_bytes())
    comp = tab.controller.computed
    assert not tab.errors(), tab.errors()
    assert comp.loaded.chain is not None and comp.loaded.simulated
    assert comp.model is not None and comp.ident.table.n == 7
    assert "URDF model DH" in tab.panels.tables.comparison_table.content
    assert comp.ident.comparison.fk_max < 1e-3  # identified vs exact model: noise only
    assert tab.panels.source.robot.value == NO_ROBOT
    tab.panels.conventions.inputs["sign_rule"].value = "paper"  # model DH recomputed too
    assert tab.controller.computed.model is not comp.model


# ----------------------------------------------------------------------------- view


def test_joint_slider_moves_the_chains(tab: Tab) -> None:
    stick = tab.controller.layers["stick"]
    before = stick.end_pose.copy()
    tab.panels.layers.joint_sliders[0].value = 30.0  # degrees
    assert tab.session.state.view.q[0] == pytest.approx(math.radians(30.0))
    assert not np.allclose(stick.end_pose, before)
    click(tab.panels.layers.recording_pose)
    assert tab.session.state.view.q is None
    assert tab.panels.layers.joint_sliders[0].value == pytest.approx(0.0)
    np.testing.assert_allclose(stick.end_pose, before, atol=1e-12)


def test_layer_checkboxes_hide_layers(tab: Tab) -> None:
    tab.panels.layers.checkboxes["points"].value = False
    assert not tab.controller.layers["points"].visible
    tab.panels.layers.checkboxes["urdf"].value = False
    assert tab.session.state.view.layers["urdf"] is False
    tab.panels.layers.checkboxes["points"].value = True
    assert tab.controller.layers["points"].visible


def test_strict_normal_of_a_parallel_pair_is_pointed_at(tab: Tab) -> None:
    scene = tab.session.client.scene
    label = scene.get_handle_by_name("/dhscope/diagnosis/pair2/label")
    assert label is not None
    assert "away this way" in label.text and "d2 = " in label.text  # metres away: an arrow
    assert scene.get_handle_by_name("/dhscope/diagnosis/pair2/pointer") is not None
    tab.panels.layers.checkboxes["diagnosis"].value = False
    assert scene.get_handle_by_name("/dhscope/diagnosis").visible is False


def test_nominal_beside_shifts_the_nominal_and_the_model(tab: Tab) -> None:
    nominal = tab.controller.layers["nominal"]
    assert np.allclose(nominal.offset, 0.0)
    tab.panels.layers.beside.value = True
    assert nominal.offset[1] > 0.1
    root = tab.session.client.scene.get_handle_by_name("/dhscope/urdf")
    np.testing.assert_allclose(root.position, nominal.offset)
    tab.panels.layers.beside.value = False
    assert np.allclose(nominal.offset, 0.0)


def test_stepper_steps_and_highlights_the_row(tab: Tab) -> None:
    tab.panels.step.controls.value = "Next"
    view = tab.session.state.view
    assert view.stepping and view.step == 1
    assert "Step 1" in tab.panels.step.text.content
    assert "| **1** |" in tab.panels.tables.dh_table.content
    assert tab.controller.stepper.handles  # drawn
    tab.panels.step.step.value = 2
    assert "axes 2 and 3" in tab.panels.step.text.content
    assert "**parallel**" in tab.panels.step.text.content
    tab.panels.step.phase.value = 2.5
    assert tab.controller.stepper.moving_pose is not None
    tab.panels.step.controls.value = "Previous"
    assert tab.session.state.view.step == 1
    tab.panels.step.stepping.value = False
    assert not tab.controller.stepper.handles
    assert "**1**" not in tab.panels.tables.dh_table.content


def test_play_advances_and_stops_at_the_end(tab: Tab, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(schedule_module, "MOTION_SECONDS", 0.02)
    monkeypatch.setattr(schedule_module, "STEP_HOLD_SECONDS", 0.0)
    tab.panels.step.step.value = 5
    tab.panels.step.controls.value = "Play"
    assert tab.session.state.view.playing
    # Generous: under load (8 helpers on 2 cores) each tick's redraw takes longer.
    assert wait_for(lambda: not tab.session.state.view.playing, timeout=40)
    assert tab.session.state.view.step == 6
    # The player's last tick ends playing, then its update redraws the button.
    assert wait_for(lambda: tab.panels.step.controls.options[1] == "Play", timeout=5)


# ----------------------------------------------------------------------------- export, sessions


def test_exports_send_every_format(tab: Tab) -> None:
    for kind in ("yaml", "csv", "markdown", "latex", "urdf", "rtb", "session"):
        click(tab.panels.session.export_buttons[kind])
    names = [n for n, _ in tab.downloads]
    assert names == [
        "ur3_dh.yaml",
        "ur3_dh.csv",
        "ur3_dh.md",
        "ur3_dh.tex",
        "ur3_identified.urdf",
        "ur3_dhrobot.py",
        "ur3_session.yaml",
    ]
    files = dict(tab.downloads)
    assert len(yaml.safe_load(files["ur3_dh.yaml"])["dh"]) == 6
    assert len(files["ur3_dh.csv"].decode().splitlines()) == 7
    assert ET.fromstring(files["ur3_identified.urdf"]).tag == "robot"
    assert b"DHRobot" in files["ur3_dhrobot.py"]
    assert b"tabular" in files["ur3_dh.tex"]
    assert load_session(files["ur3_session.yaml"]).robot == "ur3"


def test_session_save_and_load_round_trip(app: ViewerApp, tab: Tab) -> None:
    tab.panels.conventions.inputs["parallel_origin"].value = "paper"
    tab.panels.session.session_name.value = "demo paper origin"
    click(tab.panels.session.save_session)
    saved = app.config.sessions_dir / "demo paper origin.yaml"
    assert saved.is_file(), tab.notes
    assert "demo paper origin.yaml" in tab.panels.session.session_choice.options
    tab.panels.conventions.inputs["parallel_origin"].value = "previous-origin"
    tab.panels.session.session_choice.value = "demo paper origin.yaml"
    click(tab.panels.session.load_session)
    assert tab.session.state.conventions.overrides == (("parallel_origin", "paper"),)
    assert tab.table[1, 2] == pytest.approx(112.36, abs=0.2)


def test_session_names_cannot_escape(app: ViewerApp, tab: Tab) -> None:
    for name in ("../escape", "/tmp/escape", "a/b"):
        tab.panels.session.session_name.value = name
        click(tab.panels.session.save_session)
        assert tab.errors()[-1][0] == "Session not saved"
    assert not (app.config.sessions_dir.parent / "escape.yaml").exists()
    tab.panels.session.session_choice.value = "../../etc/passwd"
    click(tab.panels.session.load_session)
    assert tab.errors()[-1][0] == "Session not loaded"


def test_broken_session_upload_is_a_message(tab: Tab) -> None:
    before = tab.controller.computed
    upload(
        tab.panels.session.session_upload, "broken.yaml", b"dhscope_session: 1\nsource: [unclosed\n"
    )
    assert tab.errors()[-1][0] == "Session not loaded"
    assert "broken.yaml" in tab.errors()[-1][1]
    assert tab.controller.computed is before


def test_session_with_embedded_recordings_reloads_the_same_table(
    tab: Tab, faria_data: Path
) -> None:
    tab.panels.conventions.preset.value = "paper"
    for name, content in _ur3_files(faria_data):
        upload(tab.panels.source.recording_upload, name, content)
    click(tab.panels.source.apply_uploads)
    click(tab.panels.session.export_buttons["session"])
    name, data = tab.downloads[-1]
    tab.panels.source.robot.value = "irb140"
    upload(tab.panels.session.session_upload, name, data)
    assert not tab.errors(), tab.errors()
    np.testing.assert_allclose(tab.table, np.array(UR3_TABLE_II), atol=TABLE_II_TOL)


# ----------------------------------------------------------------------------- robustness


def test_internal_error_is_a_notification_and_the_tab_lives_on(
    tab: Tab, monkeypatch: pytest.MonkeyPatch
) -> None:
    before = tab.controller.computed

    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(tab.controller, "compute", broken)
    tab.panels.conventions.inputs["sign_rule"].value = "paper"
    assert tab.errors()[-1][0] == "Internal error"
    assert tab.controller.computed is before
    monkeypatch.undo()
    tab.panels.conventions.inputs["sign_rule"].value = "paper"
    assert tab.controller.computed.conventions.sign_rule == "paper"


def test_concurrent_requests_coalesce(tab: Tab) -> None:
    ctl, state = tab.controller, tab.session.state
    start = ctl.updates

    def move(k: int) -> None:
        with state.lock:
            state.view.q = tuple(math.radians(k) for _ in range(6))
        ctl.request_update()

    threads = [threading.Thread(target=move, args=(k,)) for k in range(16)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert wait_for(lambda: not ctl._run_lock.locked())
    assert ctl.updates - start <= 16
    final = state.view.q
    np.testing.assert_allclose(ctl.layers["stick"]._drawn[1], final)


def test_two_tabs_are_independent(app: ViewerApp, tab: Tab, faria_data: Path) -> None:
    other = open_tab(app)
    try:
        assert other.session is not tab.session
        tab.panels.conventions.inputs["parallel_origin"].value = "paper"
        tab.panels.layers.joint_sliders[1].value = 20.0
        for name, content in _ur3_files(faria_data):
            upload(tab.panels.source.recording_upload, name, content)
        click(tab.panels.source.apply_uploads)
        assert not tab.controller.computed.loaded.simulated
        assert other.controller.computed.loaded.simulated
        assert abs(other.table[1, 2]) < 0.5
        assert other.panels.conventions.inputs["parallel_origin"].value == "nominal"
        assert other.session.state.view.q is None
        assert other.panels.layers.joint_sliders[1].value == pytest.approx(0.0)
        assert tab.session.client.scene is not other.session.client.scene
        other.panels.source.robot.value = "mico"
        assert tab.controller.computed.loaded.robot.name == "ur3"
        assert not other.errors() and not tab.errors()
    finally:
        other.headless.close()


def test_closing_a_tab_drops_its_session(app: ViewerApp) -> None:
    t = open_tab(app)
    cid = t.headless.client_id
    t.headless.close()
    assert wait_for(lambda: app.session(cid) is None)


def test_bad_startup_source_fails_before_listening(tmp_path: Path) -> None:
    from dhscope.identify.errors import InputError

    viewer = ViewerApp(ServeConfig(source=str(tmp_path / "missing"), port=0))
    with pytest.raises(InputError, match="no such file"):
        viewer.start()
    assert viewer.server is None


def test_serve_subcommand_options() -> None:
    import argparse

    from dhscope.app import cmd_serve

    parser = argparse.ArgumentParser()
    cmd_serve.add_parser(parser.add_subparsers())
    args = parser.parse_args(["serve"])
    assert (args.source, args.host, args.port, args.max_upload_mb) == (None, "127.0.0.1", 8080, 50)
    assert args.run is cmd_serve.run
    args = parser.parse_args(["serve", "ur3", "--port", "0", "--host", "0.0.0.0"])
    assert (args.source, args.port, args.host) == ("ur3", 0, "0.0.0.0")


def test_serve_runs_and_prints_the_url(capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    from dhscope.app import cmd_serve

    parser = argparse.ArgumentParser()
    cmd_serve.add_parser(parser.add_subparsers())
    args = parser.parse_args(["serve", "irb140", "--port", "0"])
    ready, stop = threading.Event(), threading.Event()
    result: list[int] = []
    thread = threading.Thread(
        target=lambda: result.append(cmd_serve.run(args, ready=ready, stop=stop)), daemon=True
    )
    thread.start()
    assert ready.wait(30)
    stop.set()
    thread.join(10)
    assert result == [0]
    assert "dhscope viewer: http://127.0.0.1:" in capsys.readouterr().out


SHIPPED_SESSIONS = sorted((Path(__file__).resolve().parents[1] / "sessions").glob("*.yaml"))


@pytest.mark.parametrize("path", SHIPPED_SESSIONS, ids=[p.stem for p in SHIPPED_SESSIONS])
def test_shipped_sessions_open_in_the_viewer_and_identify_their_robot(path):
    """Each example session loads as the viewer loads it; its robot comes back (FK)."""
    from dhscope.app.viewer.sources import load_source, resolve_source
    from dhscope.identify.pipeline import identify

    startup = resolve_source(str(path))
    loaded = load_source(startup.inputs)
    conv = startup.conventions.resolve(has_nominal=loaded.nominal is not None)
    ident = identify(
        loaded.recording,
        loaded.joint_types,
        conv,
        home=loaded.home,
        nominal=loaded.nominal,
        tracked_offsets=loaded.tracked_offsets,
    )
    assert ident.comparison is not None
    # Simulated with 0.05 mm noise: the identified robot is the nominal within a few mm.
    assert ident.comparison.fk_max < 5e-3
