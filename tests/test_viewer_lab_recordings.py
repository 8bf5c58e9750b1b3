"""Recordings as labs keep them, in the viewer: a take of a robot that is not bundled
(joint types typed under "(none)"), a joint log uploaded beside a take, a zip with a
README and notes in it, a ROS bag and a zip of a ROS 2 bag folder.

Truth: a simulated UR3 take (``simulate/continuous_take.py``) and the CLI's table of the same
files (``dhscope identify``), which tests/test_lab_recordings.py checks against the
simulation; viewer and CLI run the same reading, split and identification.
"""

from __future__ import annotations

import contextlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from viewer_clients import Tab, click, upload

from dhscope.app.cli import main
from dhscope.app.viewer.tabs.source_tab import NO_ROBOT
from dhscope.identify.io.robots import load_robot
from dhscope.identify.simulate.continuous_take import simulate_take
from dhscope.identify.simulate.recordings import simulate
from tests import ros_bags
from tests import tracker_files as tf

pytest.importorskip("rosbags")

NOISE = 5e-5
"""Tracker noise per coordinate (m): 0.05 mm."""

SAME_TABLE = 1e-9
"""Viewer and CLI identify the same bytes the same way: tables agree to rounding."""


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A UR3 take as Motive CSV, as take.csv (t,x,y,z) with joints.csv, and as bags."""
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, rotation_noise=1e-4, seed=5)
    folder = tmp_path_factory.mktemp("lab")
    out = {"motive": folder / "Take 2026-12-15 01.00.00 AM.csv"}
    tf.write_motive(out["motive"], take.times, {"Arm:tip": take.points})
    out["take"], out["log"] = folder / "take.csv", folder / "joints.csv"
    np.savetxt(
        out["take"],
        np.column_stack([take.times, take.points]),
        delimiter=",",
        fmt="%.9f",
        header="t,x,y,z",
        comments="",
    )
    header = "time," + ",".join(f"q{j}" for j in range(1, 7))
    np.savetxt(
        out["log"],
        np.column_stack([take.times + 1234.5, take.q]),
        delimiter=",",
        fmt="%.9f",
        header=header,
        comments="",
    )
    out["bag"] = ros_bags.write_bag(
        folder / "calib.bag",
        "ros1",
        take.times,
        take.points,
        take.quaternions,
        take.q,
        robot.joint_names,
    )
    out["ros2"] = ros_bags.write_bag(
        folder / "calib_ros2",
        "sqlite3",
        take.times,
        take.points,
        take.quaternions,
        take.q,
        robot.joint_names,
    )
    return out


def _cli_table(argv: list[str]) -> np.ndarray:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["identify", *argv, "--format", "json"]) == 0
    doc = json.loads(out.getvalue())
    return np.array([[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]])


def _table(tab: Tab) -> np.ndarray:
    return tab.controller.computed.ident.table.as_array()


def _send(tab: Tab, *paths: Path) -> None:
    for path in paths:
        upload(tab.panels.source.recording_upload, path.name, path.read_bytes())


def test_a_take_of_a_robot_not_bundled_identifies_with_typed_joint_types(tab: Tab, files) -> None:
    source = tab.panels.source
    before = tab.controller.computed
    _send(tab, files["motive"])
    source.identify_as.value = NO_ROBOT
    # Nothing says how many joints the take holds: the joint types are typed.
    assert not source.joint_types.disabled
    assert "type its joint types" in source.staged_info.content
    click(source.apply_uploads)
    assert "one continuous take: give its joint types" in tab.errors()[-1][1]
    assert tab.controller.computed is before  # what was loaded stays
    source.joint_types.value = "RRRRRR"
    assert "typed: the take is split into them" in source.staged_info.content
    # Out-and-back sweeps and no nominal: two axes' signs are the user's to accept, as
    # on the command line (--accept-unsigned-axes).
    tab.panels.take.accept_unsigned.value = True
    click(source.apply_uploads)
    loaded = tab.controller.computed.loaded
    assert loaded.robot is None and loaded.take is not None and loaded.recording.n_joints == 6
    want = _cli_table([str(files["motive"]), "--joint-types", "RRRRRR", "--accept-unsigned-axes"])
    np.testing.assert_allclose(_table(tab), want, atol=SAME_TABLE)


def test_a_joint_log_uploaded_beside_a_take_splits_it(tab: Tab, files) -> None:
    _send(tab, files["take"], files["log"])
    source = tab.panels.source
    assert "ur3" in source.identify_as.options  # a take: every robot is offered
    source.identify_as.value = "ur3"
    click(source.apply_uploads)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.take is not None and loaded.take.source.startswith("joint log")
    want = _cli_table([str(files["take"]), "--joint-log", str(files["log"]), "--robot", "ur3"])
    np.testing.assert_allclose(_table(tab), want, atol=SAME_TABLE)


def test_a_zip_with_a_readme_notes_and_images_skips_them(tab: Tab, tmp_path: Path) -> None:
    robot = load_robot("ur3")
    rec = simulate(robot, samples=200, noise=NOISE, seed=3)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for j, joint in enumerate(rec.joints, start=1):
            text = "\n".join(",".join(f"{v:.9f}" for v in p) for p in joint.points)
            archive.writestr(f"ur3 session/j{j}.csv", text + "\n")
            np.savetxt(tmp_path / f"j{j}.csv", joint.points, delimiter=",", fmt="%.9f")
        archive.writestr("ur3 session/README.txt", "UR3 calibration, 15 Dec 2026\n")
        archive.writestr("ur3 session/notes.txt", "j3 jogged twice\n")
        archive.writestr("ur3 session/photo.jpg", b"\xff\xd8\xff\xe0 not really a jpeg")
        archive.writestr("__MACOSX/ur3 session/._j1.csv", b"\x00\x05\x16\x07")
    upload(tab.panels.source.recording_upload, "session.zip", buffer.getvalue())
    assert not tab.errors(), tab.errors()
    info = tab.panels.source.staged_info.content
    for name in ("README.txt", "notes.txt", "photo.jpg", "__MACOSX/"):
        assert name in info, info
    tab.panels.source.identify_as.value = "ur3"
    click(tab.panels.source.apply_uploads)
    assert not tab.errors(), tab.errors()
    assert tab.controller.computed.loaded.recording.n_joints == 6
    want = _cli_table([str(tmp_path), "--robot", "ur3"])
    np.testing.assert_allclose(_table(tab), want, atol=SAME_TABLE)


def _zip_folder(folder: Path) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for path in sorted(folder.iterdir()):
            archive.write(path, f"{folder.name}/{path.name}")
    return buffer.getvalue()


@pytest.mark.parametrize("kind", ["bag", "ros2"])
def test_a_bag_or_a_zip_of_a_ros2_bag_folder_identifies_as_the_cli_does(
    tab: Tab, files, kind: str
) -> None:
    path = files[kind]
    if kind == "bag":
        _send(tab, path)
    else:
        upload(tab.panels.source.recording_upload, f"{path.name}.zip", _zip_folder(path))
    assert not tab.errors(), tab.errors()
    source = tab.panels.source
    source.identify_as.value = "ur3"
    click(source.apply_uploads)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.take is not None and loaded.recording.n_joints == 6
    assert loaded.take.source.startswith("joint log")
    np.testing.assert_allclose(
        _table(tab), _cli_table([str(path), "--robot", "ur3"]), atol=SAME_TABLE
    )


def test_a_bag_of_several_pose_topics_takes_the_topic_typed(tab: Tab, tmp_path: Path) -> None:
    robot = load_robot("ur3")
    take = simulate_take(robot, noise=NOISE, seed=5)
    bag = ros_bags.write_bag(
        tmp_path / "two.bag",
        "ros1",
        take.times,
        take.points,
        take.quaternions,
        take.q,
        robot.joint_names,
        extra_pose_topics=("/vrpn_client_node/base/pose",),
    )
    source = tab.panels.source
    before = tab.controller.computed
    _send(tab, bag)
    source.identify_as.value = "ur3"
    click(source.apply_uploads)
    assert "2 pose topics: choose one with --topic" in tab.errors()[-1][1]
    assert tab.controller.computed is before
    source.topic.value = ros_bags.POSE_TOPIC  # typed for the staged bag
    assert tab.controller.computed is before  # nothing reloads until it is identified
    click(source.apply_uploads)
    loaded = tab.controller.computed.loaded
    assert loaded.take is not None and loaded.inputs.topic == ros_bags.POSE_TOPIC
    want = _cli_table([str(bag), "--robot", "ur3", "--topic", ros_bags.POSE_TOPIC])
    np.testing.assert_allclose(_table(tab), want, atol=SAME_TABLE)
