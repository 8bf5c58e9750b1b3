"""Recordings as labs keep them: folders of tracker files, plain takes with a joint log,
ROS bags (ROS 1, ROS 2 sqlite3, ROS 2 MCAP).

Truth: a simulated UR3 (``simulate/recordings.py`` per joint, ``simulate/continuous_take.py`` for
one continuous take), whose nominal DH is the robot's; the forward-kinematics error of
the identified table against it (``comparison.fk_max``) must match that of the same
points given as plain CSV files, which the other tests check against Table II and the
simulation.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from dhscope.app.cli import main
from dhscope.identify.errors import RecordingError
from dhscope.identify.geometry.conventions import RECOMMENDED
from dhscope.identify.io.readers import file_kind, read_recording, take_and_log
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.segment import split_recording
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.continuous_take import simulate_take
from dhscope.identify.simulate.recordings import simulate
from tests import ros_bags
from tests import tracker_files as tf

pytest.importorskip("rosbags")

WITHIN_RATIO = 1.05
"""A folder (or a bag) identifies within this factor of the plain files' FK error..."""

WITHIN_ABS = 5e-6
"""...plus this (m, 0.005 mm): float rounding of exported text and C3D's float32."""

NOISE = 5e-5
"""Tracker noise per coordinate (m): 0.05 mm."""

ROTATION_NOISE = 1e-4
"""Rigid-body orientation noise (rad)."""

BASE = np.array([0.4, -0.3, 0.0])
"""A static marker on the robot's base (m): ignored by the readers, with a note."""


def _fk(recording, robot, *, split: bool = False) -> float:
    if split:
        recording, _ = split_recording(recording, robot.joint_types, joint_names=robot.joint_names)
    ident = identify(
        recording, robot.joint_types, RECOMMENDED, home=np.asarray(robot.home), nominal=robot.dh
    )
    assert ident.comparison is not None
    return float(ident.comparison.fk_max)


def _within(got: float, want: float) -> None:
    assert got <= WITHIN_RATIO * want + WITHIN_ABS, (got, want)


@pytest.fixture(scope="module")
def ur3():
    robot = load_robot("ur3")
    return robot, simulate(robot, samples=300, noise=NOISE, seed=11)


def _base(n: int) -> np.ndarray:
    return BASE + np.random.default_rng(0).normal(0, NOISE, (n, 3))


WRITERS = {
    "motive": (
        ".csv",
        lambda p, t, x: tf.write_motive(p, t, {"Arm:tip": x, "Base:1": _base(len(t))}),
    ),
    "vicon": (".csv", lambda p, t, x: tf.write_vicon(p, {"tip": x, "base": _base(len(t))})),
    "qtm": (".tsv", lambda p, t, x: tf.write_qtm(p, t, {"tip": x, "base": _base(len(t))})),
    "trc": (".trc", lambda p, t, x: tf.write_trc(p, t, {"tip": x, "base": _base(len(t))})),
    "c3d": (".c3d", lambda p, t, x: tf.write_c3d(p, {"tip": x, "base": _base(len(t))})),
    "parquet": (".parquet", lambda p, t, x: tf.write_parquet(p, t, x, unit="mm")),
    "feather": (".feather", lambda p, t, x: tf.write_parquet(p, t, x, unit="mm", feather=True)),
    "npy": (".npy", lambda p, t, x: tf.write_npy(p, t, x)),
}


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_a_folder_of_each_format_identifies_like_the_plain_csv_folder(tmp_path, ur3, fmt):
    robot, rec = ur3
    plain, folder = tmp_path / "plain", tmp_path / fmt
    plain.mkdir()
    folder.mkdir()
    suffix, write = WRITERS[fmt]
    for j, joint in enumerate(rec.joints, start=1):
        t = np.arange(len(joint.points)) * 0.01
        rows = np.column_stack([t, joint.points * 1000.0])
        np.savetxt(plain / f"j{j}.csv", rows, delimiter=",", fmt="%.6f", header="t,x,y,z")
        write(folder / f"j{j}{suffix}", t, joint.points)
    (folder / "README.txt").write_text("UR3 calibration, 15 Dec\n")
    want = _fk(read_recording([plain], units="mm"), robot)
    got_rec = read_recording([folder])
    assert got_rec.n_joints == 6
    assert [Path(j.source).name for j in got_rec.joints] == [f"j{j}{suffix}" for j in range(1, 7)]
    _within(_fk(got_rec, robot), want)


def test_marker_applies_to_every_file_of_a_folder(tmp_path, ur3):
    _robot, rec = ur3
    for j, joint in enumerate(rec.joints, start=1):
        t = np.arange(len(joint.points)) * 0.01
        moving = {"tip": joint.points, "elbow": joint.points * 0.5 + 0.1}
        tf.write_trc(tmp_path / f"j{j}.trc", t, moving)
    with pytest.raises(RecordingError, match=r"2 moving markers \(tip, elbow\)"):
        read_recording([tmp_path])
    got = read_recording([tmp_path], marker="tip")
    np.testing.assert_allclose(got.joints[2].points, rec.joints[2].points, atol=1e-8)


def test_a_folder_mixing_tracker_and_plain_files_is_one_line(tmp_path, ur3):
    _, rec = ur3
    t = np.arange(len(rec.joints[0].points)) * 0.01
    tf.write_trc(tmp_path / "j1.trc", t, {"tip": rec.joints[0].points})
    np.savetxt(tmp_path / "j2.csv", rec.joints[1].points, delimiter=",")
    with pytest.raises(RecordingError, match=r"j1\.trc is a tracker export, j2\.csv a plain"):
        read_recording([tmp_path])


@pytest.fixture(scope="module")
def take():
    robot = load_robot("ur3")
    sim = simulate_take(robot, noise=NOISE, rotation_noise=ROTATION_NOISE, seed=5)
    return robot, sim


def _write_plain_take(folder: Path, sim, *, pose: bool) -> tuple[Path, Path]:
    """take.csv (t,x,y,z[,q]) on the tracker's clock, joints.csv on the robot's."""
    take_csv, joints_csv = folder / "take.csv", folder / "joints.csv"
    columns = [sim.times, sim.points] + ([sim.quaternions] if pose else [])
    header = "t,x,y,z" + (",qx,qy,qz,qw" if pose else "")
    np.savetxt(
        take_csv, np.column_stack(columns), delimiter=",", fmt="%.9f", header=header, comments=""
    )
    log_header = "time," + ",".join(f"q{j}" for j in range(1, sim.q.shape[1] + 1))
    rows = np.column_stack([sim.times + 1234.5, sim.q])  # the controller's own clock
    np.savetxt(joints_csv, rows, delimiter=",", fmt="%.9f", header=log_header, comments="")
    return take_csv, joints_csv


def _cli_fk(capsys, argv: list[str]) -> tuple[float, list[str]]:
    assert main(["identify", *argv, "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    return float(doc["nominal"]["fk_max"]), doc["notes"]


def test_a_plain_take_with_a_joint_log_identifies(tmp_path, capsys, take):
    _robot, sim = take
    take_csv, joints_csv = _write_plain_take(tmp_path, sim, pose=False)
    fk, notes = _cli_fk(capsys, [str(take_csv), "--joint-log", str(joints_csv), "--robot", "ur3"])
    assert any(
        n.startswith("take joint log") and "6 sweeps" in n for n in " | ".join(notes).split(" | ")
    )
    # The split by the log is the true one: the identification is within the noise.
    assert fk < 3e-4
    # Without a header, 4 columns are t,x,y,z too.
    bare = tmp_path / "bare.csv"
    np.savetxt(bare, np.column_stack([sim.times, sim.points]), delimiter=" ", fmt="%.9f")
    got, _ = _cli_fk(capsys, [str(bare), "--joint-log", str(joints_csv), "--robot", "ur3"])
    assert got == pytest.approx(fk, abs=1e-9)


def test_a_first_column_named_other_than_time_is_not_a_clock(tmp_path):
    rows = np.column_stack([np.arange(5.0), np.random.default_rng(1).normal(size=(5, 3))])
    path = tmp_path / "frames.csv"
    np.savetxt(path, rows, delimiter=",", header="frame,x,y,z", comments="")
    assert read_recording([path]).joints[0].times is None
    named = tmp_path / "timed.csv"
    np.savetxt(named, rows, delimiter=",", header="time,x,y,z", comments="")
    np.testing.assert_array_equal(read_recording([named]).joints[0].times, np.arange(5.0))


def test_a_folder_holding_a_take_and_its_joint_log_is_recognised(tmp_path, capsys, take):
    _, sim = take
    folder = tmp_path / "session"
    folder.mkdir()
    take_csv, joints_csv = _write_plain_take(folder, sim, pose=False)
    (folder / "notes.txt").write_text("jogged j1..j6 in turn\n")
    want, _ = _cli_fk(capsys, [str(take_csv), "--joint-log", str(joints_csv), "--robot", "ur3"])
    got, notes = _cli_fk(capsys, [str(folder), "--robot", "ur3"])
    assert got == pytest.approx(want, abs=1e-12)
    text = " | ".join(notes)
    assert "one take, take.csv" in text and "joint log joints.csv" in text
    assert "skipped: notes.txt" in text


BAG_FORMATS: list[ros_bags.BagFormat] = ["ros1", "sqlite3", "mcap"]


def _bag_path(tmp_path: Path, fmt: str, name: str) -> Path:
    return tmp_path / (f"{name}.bag" if fmt == "ros1" else name)


@pytest.fixture(scope="module")
def plain_take_fk(tmp_path_factory, take):
    """FK error of the take given as take.csv (with orientation) --joint-log joints.csv."""
    robot, sim = take
    folder = tmp_path_factory.mktemp("plain_take")
    take_csv, joints_csv = _write_plain_take(folder, sim, pose=True)
    rec = read_recording([take_csv])
    assert rec.joints[0].orientations is not None
    cut, _ = split_recording(rec, robot.joint_types, joints_csv)
    return _fk(cut, robot)


@pytest.mark.parametrize("pose", ["pose", "tf"])
@pytest.mark.parametrize("fmt", BAG_FORMATS)
def test_a_bag_identifies_like_the_plain_take_with_its_joint_log(
    tmp_path, take, plain_take_fk, fmt, pose
):
    robot, sim = take
    path = _bag_path(tmp_path, fmt, "calib")
    ros_bags.write_bag(
        path,
        fmt,
        sim.times,
        sim.points,
        sim.quaternions,
        sim.q,
        robot.joint_names,
        pose=pose,
        extra_tf_children=("base_link", "camera") if pose == "tf" else (),
    )
    marker = "tool" if pose == "tf" else None
    rec = read_recording([path], marker=marker)
    assert rec.joint_log is not None and rec.joint_log.names == robot.joint_names
    notes = " | ".join(rec.notes)
    assert "times from the header stamps" in notes
    assert "the bag's only one" in notes
    assert rec.joints[0].orientations is not None
    _within(_fk(rec, robot, split=True), plain_take_fk)


def test_a_folder_holding_one_bag_and_notes_is_the_bag(tmp_path, take):
    robot, sim = take
    bag = ros_bags.write_bag(
        tmp_path / "calib.bag",
        "ros1",
        sim.times,
        sim.points,
        sim.quaternions,
        sim.q,
        robot.joint_names,
    )
    (tmp_path / "notes.txt").write_text("calibration of the UR3, 15 Dec\n")
    got = read_recording([tmp_path])
    assert got.joint_log is not None and "skipped: notes.txt" in " ".join(got.notes)
    np.testing.assert_array_equal(got.joints[0].points, read_recording([bag]).joints[0].points)


def test_bag_on_the_command_line_and_its_refusals(tmp_path, capsys, take):
    robot, sim = take
    path = ros_bags.write_bag(
        tmp_path / "two.bag",
        "ros1",
        sim.times,
        sim.points,
        sim.quaternions,
        sim.q,
        robot.joint_names,
        extra_pose_topics=("/vrpn_client_node/base/pose",),
    )
    assert main(["identify", str(path), "--robot", "ur3"]) == 2
    err = capsys.readouterr().err
    assert "2 pose topics: choose one with --topic" in err
    assert "/vrpn_client_node/base/pose (geometry_msgs/PoseStamped)" in err
    fk, notes = _cli_fk(capsys, [str(path), "--robot", "ur3", "--topic", ros_bags.POSE_TOPIC])
    assert fk < 3e-4 and not any("the bag's only one" in n for n in notes)
    assert main(["identify", str(path), "--topic", "/joint_states"]) == 2
    assert "is sensor_msgs/JointState, not a pose" in capsys.readouterr().err
    assert main(["identify", str(path), "--topic", "/nope"]) == 2
    assert "no topic /nope; the bag has:" in capsys.readouterr().err
    # Without a robot, the joint states say how many joints (all revolute).
    assert main(["identify", str(path), "--topic", ros_bags.POSE_TOPIC, "--format", "json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["joints"]) == 6


def test_tf_with_several_children_names_them(tmp_path, take):
    robot, sim = take
    path = ros_bags.write_bag(
        tmp_path / "tf",
        "mcap",
        sim.times,
        sim.points,
        sim.quaternions,
        sim.q,
        robot.joint_names,
        pose="tf",
        extra_tf_children=("base_link",),
    )
    with pytest.raises(
        RecordingError,
        match=r"2 child frames: choose one with --marker \(the viewer.s Marker\): base_link, tool",
    ):
        read_recording([path])
    with pytest.raises(RecordingError, match="no child frame 'flange'; it has: base_link, tool"):
        read_recording([path], marker="flange")


def test_receive_times_are_used_when_stamps_are_unset(tmp_path, take):
    robot, sim = take
    path = ros_bags.write_bag(
        tmp_path / "nostamps",
        "sqlite3",
        sim.times,
        sim.points,
        sim.quaternions,
        sim.q,
        robot.joint_names,
        stamps=False,
    )
    rec = read_recording([path])
    assert "times from the bag's receive times (header stamps unset)" in " ".join(rec.notes)
    assert _fk(rec, robot, split=True) < 3e-4


def test_damaged_bags_and_bags_without_poses_are_one_line(tmp_path, take):
    robot, sim = take
    good = ros_bags.write_bag(
        tmp_path / "good.bag",
        "ros1",
        sim.times,
        sim.points,
        sim.quaternions,
        sim.q,
        robot.joint_names,
    )
    data = good.read_bytes()
    cut = tmp_path / "cut.bag"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match=r"cut.bag: cannot read this ROS bag") as info:
        read_recording([cut])
    assert "\n" not in str(info.value)
    for fmt in ("sqlite3", "mcap"):
        folder = ros_bags.write_bag(
            tmp_path / fmt, fmt, sim.times, sim.points, sim.quaternions, sim.q, robot.joint_names
        )
        store = next(p for p in folder.iterdir() if p.suffix in (".db3", ".mcap"))
        store.write_bytes(store.read_bytes()[: store.stat().st_size // 3])
        with pytest.raises(RecordingError, match="cannot read this ROS bag") as info:
            read_recording([folder])
        assert "\n" not in str(info.value)
    # Only joint states: no pose topic, and the topics it has are named.
    only_joints = tmp_path / "joints_only.bag"
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    with Writer(only_joints) as writer:
        conn = writer.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=ts)
        del conn
    with pytest.raises(
        RecordingError, match=r"no pose topic .*the bag has: /imu \(sensor_msgs/Imu\)"
    ):
        read_recording([only_joints])
    renamed = tmp_path / "bag.mcap"
    shutil.copy(good, renamed)
    with pytest.raises(RecordingError, match=r"its content is a \.bag bag: name it bag\.bag"):
        read_recording([renamed])


def test_what_a_file_is_comes_from_its_content():
    rows = np.column_stack([np.arange(5.0) * 0.01, np.random.default_rng(2).normal(size=(5, 3))])

    def text(header: str) -> bytes:
        lines = [header] if header else []
        lines += [",".join(f"{v:.6f}" for v in row) for row in rows]
        return ("\n".join(lines) + "\n").encode()

    assert file_kind("take.csv", text("t,x,y,z")) == "timed"
    assert file_kind("take.csv", text("")) == "timed"
    assert file_kind("take.csv", text("time,pos_x,pos_y,pos_z")) == "timed"
    assert file_kind("log.csv", text("time,q1,q2,q3")) == "log"  # 4 columns, no x,y,z
    assert file_kind("rtde.csv", b"timestamp,actual_q_0,actual_q_1\n0,1,2\n0.1,1,2\n") == "log"
    assert file_kind("data.dat", rows.tobytes()) == "other"  # binary, no known format
    assert file_kind("README.txt", b"UR3 calibration, 15 Dec\n") == "other"
    assert file_kind("photo.jpg", b"\xff\xd8\xff\xe0\x00\x10JFIF") == "other"
    xyz = b"\n".join(b"%f,%f,%f" % tuple(r) for r in rows[:, 1:]) + b"\n"
    assert file_kind("j1.csv", xyz) == "points"
    # A timed file alone among uploads is one joint's recording; beside a log, a take.
    assert take_and_log({"take.csv": "timed"}, "upload", alone=False) is None
    assert take_and_log({"take.csv": "timed"}, "folder", alone=True) == ("take.csv", None)
    pair = {"take.csv": "timed", "joints.csv": "log", "notes.txt": "other"}
    assert take_and_log(pair, "upload", alone=False) == ("take.csv", "joints.csv")
    with pytest.raises(RecordingError, match=r"2 takes \(a.trc, b.csv\) beside the joint log"):
        take_and_log({"a.trc": "take", "b.csv": "timed", "j.csv": "log"}, "folder", alone=True)


def test_a_fit_leaves_column_major_points_as_they_were(ur3):
    # Arrow gives column-major arrays; a fit used to shift them by their centroid in place.
    from dhscope.identify.geometry.joint_fit import fit_joint

    _, rec = ur3
    points = np.asfortranarray(rec.joints[2].points)
    before = points.copy()
    fitted = fit_joint(points, "R")
    np.testing.assert_array_equal(points, before)
    again = fit_joint(np.ascontiguousarray(before), "R")
    np.testing.assert_allclose(fitted.axis.point, again.axis.point, atol=1e-12)


def test_the_python_api_identifies_a_bag_as_the_command_line_does(tmp_path, capsys, take):
    """One settle behind both doors: the bag's joint states split the take for the API
    too (joint names matched to the robot's), and the table is the CLI's."""
    from dhscope import identify_recording

    robot, sim = take
    path = _bag_path(tmp_path, "mcap", "calib")
    ros_bags.write_bag(
        path, "mcap", sim.times, sim.points, sim.quaternions, sim.q, robot.joint_names
    )
    ident = identify_recording(path, robot="ur3")
    assert main(["identify", str(path), "--robot", "ur3", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cli_rows = np.array([[r["a"], r["alpha"], r["d"], r["theta"]] for r in doc["dh"]])
    api_rows = np.array([[r.a, r.alpha, r.d, r.theta] for r in ident.table.rows])
    np.testing.assert_allclose(api_rows, cli_rows, atol=1e-12)
    assert ident.comparison is not None
    assert ident.comparison.fk_max < 1e-3  # the simulated UR3 at 0.05 mm noise: sub-mm
