"""Uploads that cannot go wrong: the joint count comes from the files, a
robot's protocol goes with them only when its joint count fits and the user picks it,
"(none)" is a valid empty state, missing initial positions are warned, and zips are
checked before any member is read.

Truth: the paper's Table II (KUKA rows under the paper preset, tests/paper_data.py).
"""

from __future__ import annotations

import io
import stat
import zipfile
from pathlib import Path

import numpy as np
import pytest
from viewer_clients import Tab, click, upload

from dhscope.app.viewer.panels import NO_ROBOT
from dhscope.app.viewer.sources import HOME_MISSING
from dhscope.app.viewer.staging import (
    UNKNOWN,
    robots_with_joints,
    staged_joints,
    staged_joints_markdown,
    staged_question,
)
from dhscope.app.viewer.state import StagedRecordings, UploadedBytes
from dhscope.app.viewer.zip_uploads import MAX_ZIP_MEMBERS
from dhscope.identify.io.robots import load_robot
from tests.paper_data import TABLE_II, TOL_MM

KUKA_TABLE_II = np.array(TABLE_II["KUKA"])


def kuka_files(data: Path) -> list[tuple[str, bytes]]:
    return [(f"j{k}.csv", (data / "KUKA" / f"j{k}.csv").read_bytes()) for k in range(1, 8)]


def table_mm_deg(tab: Tab) -> np.ndarray:
    arr = tab.controller.computed.ident.table.as_array().copy()
    arr[:, [0, 2]] *= 1e3
    arr[:, [1, 3]] = np.degrees(arr[:, [1, 3]])
    return arr


def make_zip(members: list[tuple[str, bytes]], *, symlink: str | None = None) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, content in members:
            zf.writestr(name, content)
        if symlink is not None:
            info = zipfile.ZipInfo(symlink)
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            zf.writestr(info, "/etc/passwd")
    return buf.getvalue()


def test_seven_kuka_files_in_the_demo_tab_are_never_a_ur3(tab: Tab, faria_data: Path) -> None:
    tab.panels.conventions.preset.value = "paper"
    for name, content in kuka_files(faria_data):
        upload(tab.panels.source.recording_upload, name, content)
        # The demo's UR3 has 6 joints: the 6th file must not be identified as one.
        assert tab.controller.computed.loaded.simulated
    assert not tab.errors(), tab.errors()
    text = tab.panels.source.staged_info.content
    assert "**7 files**" in text
    # Every bundled 7-joint robot is offered (main added the panda), and only those.
    sevens = robots_with_joints(7)
    assert {"iiwa7", "sawyer"} <= set(sevens) and "ur3" not in sevens
    assert f"Identify as {', '.join(sevens)} or none (RRRRRRR)?" in text
    assert tab.panels.source.identify_as.options == (*sevens, NO_ROBOT)
    assert tab.panels.source.identify_as.value == NO_ROBOT  # the UR3 does not fit
    tab.panels.source.identify_as.value = "iiwa7"
    click(tab.panels.source.apply_uploads)
    assert not tab.errors(), tab.errors()
    comp = tab.controller.computed
    assert comp.loaded.n == 7 and not comp.loaded.simulated
    np.testing.assert_allclose(table_mm_deg(tab), KUKA_TABLE_II, atol=TOL_MM)
    rows = [ln for ln in tab.panels.tables.dh_table.content.splitlines() if ln[:3] == "| 7"]
    assert rows, "the DH table has no 7th row"
    assert "Identified** as iiwa7" in tab.panels.source.staged_info.content


def test_seven_files_as_none_warn_that_initial_positions_are_missing(
    tab: Tab, faria_data: Path
) -> None:
    for name, content in kuka_files(faria_data):
        upload(tab.panels.source.recording_upload, name, content)
    click(tab.panels.source.apply_uploads)  # as "(none)": nothing gives the protocol
    comp = tab.controller.computed
    assert comp.loaded.n == 7 and comp.loaded.joint_types == "RRRRRRR"
    assert comp.loaded.robot is None
    assert HOME_MISSING in comp.loaded.warnings
    assert "initial positions not given" in tab.panels.status.content
    assert "initial positions not given" in tab.panels.source.source_info.content
    # Typed initial positions: the warning goes, and the paper's rows come back.
    tab.panels.conventions.preset.value = "paper"
    tab.panels.source.home.value = "90, -90, 0, -90, 0, 90, 0"
    assert not tab.errors(), tab.errors()
    assert not tab.controller.computed.loaded.warnings
    np.testing.assert_allclose(table_mm_deg(tab), KUKA_TABLE_II, atol=TOL_MM)


def test_a_zip_of_the_kuka_files_gives_table_ii(tab: Tab, faria_data: Path) -> None:
    tab.panels.conventions.preset.value = "paper"
    members = [(f"KUKA/{n}", c) for n, c in kuka_files(faria_data)]
    members += [("KUKA/README.md", b"# notes"), ("__MACOSX/KUKA/._j1.csv", b"junk")]
    upload(tab.panels.source.recording_upload, "kuka.zip", make_zip(members))
    assert not tab.errors(), tab.errors()
    staged = tab.session.state.staged
    assert [f.name for f in staged.files] == [f"j{k}.csv" for k in range(1, 8)]
    assert "README.md" in tab.panels.source.staged_info.content  # listed as skipped
    tab.panels.source.identify_as.value = "iiwa7"
    click(tab.panels.source.apply_uploads)
    np.testing.assert_allclose(table_mm_deg(tab), KUKA_TABLE_II, atol=TOL_MM)


@pytest.mark.parametrize(
    ("members", "symlink", "message"),
    [
        ([("../evil.csv", b"0,0,0\n")], None, "points out of the zip"),
        ([("/abs/j1.csv", b"0,0,0\n")], None, "points out of the zip"),
        ([("j1.csv", b"0,0,0\n")], "j2.csv", "symbolic link"),
        ([(f"j{k}.csv", b"0,0,0\n") for k in range(MAX_ZIP_MEMBERS + 1)], None, "entries"),
        ([("a/j1.csv", b"0,0,0\n"), ("b/j1.csv", b"0,0,0\n")], None, "two members"),
        ([("j1.csv", b"0,0,0\nnot,a,number\n")], None, "line 2"),
        ([("notes.md", b"x")], None, "no recordings"),
    ],
)
def test_hostile_zips_are_refused_and_nothing_is_staged(
    tab: Tab, members: list[tuple[str, bytes]], symlink: str | None, message: str
) -> None:
    before = tab.controller.computed
    upload(tab.panels.source.recording_upload, "evil.zip", make_zip(members, symlink=symlink))
    errors = tab.errors()
    assert errors and errors[-1][0] == "Upload refused"
    assert message in errors[-1][1] and "evil.zip" in errors[-1][1]
    assert not tab.session.state.staged.files
    assert tab.controller.computed is before


def test_a_zip_bomb_is_refused_by_its_uncompressed_size(tab: Tab) -> None:
    tab.controller.stager.max_bytes = 100_000
    bomb = make_zip([("j1.csv", b"0.1,0.2,0.3\n" * 50_000)])  # 600 kB, compresses to ~1 kB
    assert len(bomb) < 10_000
    upload(tab.panels.source.recording_upload, "bomb.zip", bomb)
    assert "over the upload limit" in tab.errors()[-1][1]
    assert not tab.session.state.staged.files


def test_none_is_an_empty_state_not_an_error(tab: Tab) -> None:
    tab.panels.source.robot.value = NO_ROBOT
    assert not tab.errors(), tab.errors()
    assert tab.controller.computed is None
    assert "Nothing loaded" in tab.panels.status.content
    assert not tab.panels.layers.joint_sliders
    assert "/dhscope/dh/frames/frame0" not in tab.session.client.scene._handle_from_node_name
    tab.panels.conventions.inputs["parallel_origin"].value = "paper"  # still recorded
    assert not tab.errors()
    tab.panels.source.robot.value = "irb140"
    assert tab.controller.computed is not None and tab.controller.computed.loaded.n == 6
    assert tab.controller.computed.conventions.parallel_origin == "paper"


def test_a_robot_of_another_joint_count_is_refused_for_the_files(
    tab: Tab, faria_data: Path
) -> None:
    for name, content in kuka_files(faria_data):
        upload(tab.panels.source.recording_upload, name, content)
    tab.panels.source.identify_as.value = "iiwa7"
    click(tab.panels.source.apply_uploads)
    table = tab.controller.computed
    tab.panels.source.robot.value = "ur3"
    _, body, _ = tab.errors()[-1]
    assert "7 recordings, but ur3 has 6 joints" in body
    assert "iiwa7" in body and "sawyer" in body
    assert tab.controller.computed is table  # the KUKA identification stays
    assert tab.panels.source.robot.value == "iiwa7"


# ----------------------------------------------------------------------------- staged joints


FIELD_RTOL = 5e-6
"""Typed fields show 6 significant digits (``%g``): half a unit of the 6th digit."""


def _numbers_in(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def test_staged_files_show_their_joints_not_the_loaded_robots(tab: Tab, faria_data: Path) -> None:
    source = tab.panels.source
    demo = load_robot("ur3")
    assert source.joint_types.value == demo.joint_types and not source.joint_types.disabled
    assert source.units.disabled  # a simulation has no file unit
    for k, (name, content) in enumerate(kuka_files(faria_data), start=1):
        upload(source.recording_upload, name, content)
        text = source.staged_info.content
        assert f"Not identified yet: **{k} joint" in text, text
        # The Joints fields describe the staged files, and are not editable meanwhile.
        assert source.joint_types.disabled and source.home.disabled and source.offsets.disabled
        assert not source.units.disabled  # the files' unit, though the demo is simulated
        if k == demo.n:  # six files: the loaded UR3 fits and is proposed, its protocol shown
            assert source.identify_as.value == "ur3"
            assert "initial positions from ur3's protocol" in text
            assert source.joint_types.value == demo.joint_types
            np.testing.assert_allclose(
                _numbers_in(source.home.value), np.degrees(demo.home), rtol=FIELD_RTOL, atol=1e-9
            )
        else:  # nothing declares their types or initial positions
            assert source.identify_as.value == NO_ROBOT
            assert source.joint_types.value == "R" * k
            assert source.home.value == UNKNOWN and source.offsets.value == ""
            assert "one revolute joint per file" in text
        assert tab.controller.computed.loaded.robot.name == "ur3"  # still the demo, drawn
    assert tab.controller.computed.loaded.n == demo.n

    # Picking a robot: its protocol is what the files will be identified with.
    sawyer = load_robot("sawyer")
    source.identify_as.value = "sawyer"
    assert "initial positions from sawyer's protocol" in source.staged_info.content
    assert source.joint_types.value == sawyer.joint_types
    np.testing.assert_allclose(
        _numbers_in(source.home.value), np.degrees(sawyer.home), rtol=FIELD_RTOL, atol=1e-9
    )
    source.identify_as.value = NO_ROBOT
    assert source.home.value == UNKNOWN

    # Identified: the fields are the loaded recording's again, and editable.
    source.identify_as.value = "iiwa7"
    click(source.apply_uploads)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.n == 7 and loaded.robot.name == "iiwa7"
    assert "Not identified yet" not in source.staged_info.content
    assert not source.joint_types.disabled and not source.home.disabled
    assert source.joint_types.value == loaded.joint_types
    np.testing.assert_allclose(
        _numbers_in(source.home.value),
        np.degrees(load_robot("iiwa7").home),
        rtol=FIELD_RTOL,
        atol=1e-9,
    )
    click(source.clear_uploads)  # nothing staged: still the identified files' fields
    assert source.joint_types.value == loaded.joint_types and not source.joint_types.disabled


def test_a_staged_recording_yaml_declares_its_joints(tab: Tab) -> None:
    points = b"0 0 0\n0.1 0 0\n0 0.1 0\n0.1 0.1 0\n"
    yaml_text = (
        "joints:\n"
        "  - {type: R, home: 0.5, file: a.csv}\n"
        "  - {type: P, home: 0.02, file: b.csv}\n"
        "  - {type: R, file: c.csv}\n"
        "tracked_offsets: {2: [0.1, 0, 0]}\n"
    )
    source = tab.panels.source
    for name in ("a.csv", "b.csv", "c.csv"):
        upload(source.recording_upload, name, points)
    upload(source.recording_upload, "recording.yaml", yaml_text.encode())
    assert not tab.errors(), tab.errors()
    text = source.staged_info.content
    assert "**4 files**" in text and "**3 joints**" in text
    assert "initial positions from the recording.yaml" in text
    assert "or none (RPR)?" in text  # what "none" gives: the yaml's types, not R per file
    assert source.joint_types.value == "RPR"
    # Degrees for R, mm for P; the joint without a home is read as 0 (and noted then).
    np.testing.assert_allclose(
        _numbers_in(source.home.value), [np.degrees(0.5), 20.0, 0.0], rtol=FIELD_RTOL
    )
    assert source.offsets.value == "2: 100, 0, 0"


def test_staged_joints_of_a_take_are_unknown_until_a_robot_or_the_split_says(
    tmp_path: Path,
) -> None:
    from tests import tracker_files as tf

    path = tmp_path / "take.npy"
    times = np.arange(50) / 100.0
    tf.write_npy(path, times, np.random.default_rng(0).normal(0, 0.1, (50, 3)))
    take = UploadedBytes(path.name, path.read_bytes())
    staged = StagedRecordings(files=[take], order=(take.name,))
    alone = staged_joints(staged)
    assert alone is not None and alone.count is None and alone.joint_types is None
    assert UNKNOWN in staged_joints_markdown(alone) and "take" in staged_joints_markdown(alone)
    assert "or none (—)?" in staged_question(staged)
    staged.identify_as = "cobra650"  # split into the robot's joints, with its protocol
    robot = load_robot("cobra650")
    joints = staged_joints(staged)
    assert joints is not None and joints.count == robot.n == 4
    assert joints.joint_types == robot.joint_types == "RRPR"
    np.testing.assert_allclose(joints.home, robot.home)
    assert staged_joints(StagedRecordings()) is None


def test_none_picked_for_six_files_in_the_ur3_demo_stays_none(tab: Tab, faria_data: Path) -> None:
    """Six files in the UR3 demo are proposed as a UR3; a user who picks "(none)" (they
    are another robot's) gets none, not the loaded UR3 back on Identify."""
    source = tab.panels.source
    for name, content in kuka_files(faria_data)[:6]:
        upload(source.recording_upload, name, content)
    assert source.identify_as.value == "ur3"  # the loaded robot fits six files
    source.identify_as.value = NO_ROBOT
    assert source.identify_as.value == NO_ROBOT
    click(source.apply_uploads)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.robot is None and loaded.n == 6
    assert loaded.joint_types == "RRRRRR"  # from the files, not the UR3's protocol
    assert source.identify_as.value == NO_ROBOT
