"""Tracker formats: each written file gives the same table as the plain CSV of its points.

Truth: a simulated UR3 (the paper's protocol, 0.05 mm noise) written per joint as plain
``t,x,y,z`` CSV and as each tracker format, with a static base marker, gaps (blank /
NaN / QTM zeros) and the system's own units; the tables must agree.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dhscope.app.cli import main
from dhscope.identify.errors import RecordingError
from dhscope.identify.geometry.conventions import RECOMMENDED
from dhscope.identify.io.formats import read_take, sniff
from dhscope.identify.io.readers import read_recording, recording_from_uploads
from dhscope.identify.io.robots import load_robot
from dhscope.identify.pipeline import identify
from dhscope.identify.simulate.recordings import simulate
from tests import tracker_files as tf

GAP_EVERY = 37
"""Every 37th sample is a gap (occluded) in the tracker files."""

BASE = np.array([0.4, -0.3, 0.0])
"""A static marker on the base (m)."""

TEXT_TOL = 1e-9
"""Text exports hold 6 decimals of mm (1 nm): the tables agree to ~1e-9 m / rad."""

C3D_TOL = 2e-5
"""C3D stores float32: 6e-5 mm at 500 mm, moving the table by up to ~1e-5 (m, rad)."""


WORLD_SHIFT = np.array([1.2, -0.9, 0.5])
"""The tracker's origin is this far (m) from the robot's base: every circle is far from
the origin, as in a real cell (a reader error relative to the origin or to the first
sample shows in the axis positions, which the tables alone would not show)."""


@pytest.fixture(scope="module")
def ur3():
    robot = load_robot("ur3")
    rec = simulate(robot, samples=300, noise=5e-5, seed=4)
    moved = tuple(replace(jr, points=jr.points + WORLD_SHIFT) for jr in rec.joints)
    return robot, replace(rec, joints=moved)


def _same_axes(got, want, tol: float) -> None:
    """The axes at the same places (m) and directions, not only the same table."""
    for a, b in zip(got.axes, want.axes, strict=True):
        np.testing.assert_allclose(a.point, b.point, atol=tol)
        np.testing.assert_allclose(a.direction, b.direction, atol=tol)
    assert np.linalg.norm(got.axes[0].point) > 1.0


def _ident(robot, rec):
    return identify(rec, robot.joint_types, RECOMMENDED, home=np.asarray(robot.home))


def _with_gaps(points: np.ndarray) -> np.ndarray:
    out = points.copy()
    out[GAP_EVERY // 2 :: GAP_EVERY] = np.nan
    return out


def _plain(tmp_path, rec):
    """The plain CSV of exactly the points the tracker files keep (gaps dropped)."""
    paths = []
    for j, jr in enumerate(rec.joints, start=1):
        keep = np.isfinite(_with_gaps(jr.points)).all(axis=1)
        t = np.arange(len(jr.points)) * 0.01
        path = tmp_path / f"plain{j}.csv"
        rows = np.column_stack([t, jr.points * 1000.0])[keep]
        np.savetxt(path, rows, delimiter=",", fmt="%.6f", header="t,x,y,z", comments="")
        paths.append(path)
    return read_recording(paths, units="mm")


WRITERS = {
    "motive": lambda p, t, pts: tf.write_motive(p, t, {"Robot:tip": pts, "Base:1": _base(t)}),
    "vicon": lambda p, t, pts: tf.write_vicon(p, {"tip": pts, "base": _base(t)}),
    "qtm": lambda p, t, pts: tf.write_qtm(p, t, {"tip": pts, "base": _base(t)}),
    "trc": lambda p, t, pts: tf.write_trc(p, t, {"tip": pts, "base": _base(t)}),
    "c3d": lambda p, t, pts: tf.write_c3d(p, {"tip": pts, "base": _base(t)}),
}
SUFFIX = {"motive": ".csv", "vicon": ".csv", "qtm": ".tsv", "trc": ".trc", "c3d": ".c3d"}


def _base(t: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(0)
    return BASE + rng.normal(0, 5e-5, (len(t), 3))


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_each_format_gives_the_plain_csv_table(tmp_path, ur3, fmt):
    robot, rec = ur3
    paths = []
    for j, jr in enumerate(rec.joints, start=1):
        t = np.arange(len(jr.points)) * 0.01
        path = tmp_path / f"j{j}{SUFFIX[fmt]}"
        WRITERS[fmt](path, t, _with_gaps(jr.points))
        paths.append(path)
    assert sniff(paths[0]) == fmt
    tracked = read_recording(paths)
    plain = _plain(tmp_path, rec)
    for a, b in zip(tracked.joints, plain.joints, strict=True):
        assert a.points.shape == b.points.shape
    got, want = _ident(robot, tracked), _ident(robot, plain)
    tol = C3D_TOL if fmt == "c3d" else TEXT_TOL
    np.testing.assert_allclose(got.table.as_array(), want.table.as_array(), atol=tol)
    _same_axes(got, want, tol)
    notes = " ".join(tracked.notes)
    gaps = len(range(GAP_EVERY // 2, len(rec.joints[0].points), GAP_EVERY))
    assert f"{gaps} of {len(rec.joints[0].points)} samples with gaps" in notes
    assert "static markers ignored" in notes and "units: mm (from" in notes


@pytest.mark.parametrize("kind", ["parquet", "feather", "npy"])
def test_binary_formats_give_the_plain_csv_table(tmp_path, ur3, kind):
    robot, rec = ur3
    paths = []
    for j, jr in enumerate(rec.joints, start=1):
        t = np.arange(len(jr.points)) * 0.01
        pts = _with_gaps(jr.points)
        if kind == "npy":
            path = tmp_path / f"j{j}.npy"
            tf.write_npy(path, t, pts)
        else:
            path = tmp_path / f"j{j}.{kind}"
            tf.write_parquet(path, t, pts, unit="mm", feather=kind == "feather")
        paths.append(path)
    tracked = read_recording(paths)
    got, want = _ident(robot, tracked), _ident(robot, _plain(tmp_path, rec))
    np.testing.assert_allclose(got.table.as_array(), want.table.as_array(), atol=TEXT_TOL)
    _same_axes(got, want, TEXT_TOL)


def _two_moving(tmp_path, ur3):
    _, rec = ur3
    pts = rec.joints[0].points
    t = np.arange(len(pts)) * 0.01
    path = tmp_path / "two.csv"
    tf.write_motive(path, t, {"Robot:tip": pts, "Robot:elbow": pts * 0.5, "Base:1": _base(t)})
    return path


def test_several_moving_markers_are_refused_with_their_names(tmp_path, ur3):
    path = _two_moving(tmp_path, ur3)
    with pytest.raises(RecordingError, match=r"2 moving markers \(Robot:tip, Robot:elbow\)"):
        read_recording([path])
    rec = read_recording([path], marker="elbow")  # the part after Subject: is enough
    np.testing.assert_allclose(rec.joints[0].points, ur3[1].joints[0].points * 0.5, atol=1e-9)
    with pytest.raises(RecordingError, match="no marker or rigid body 'knee'"):
        read_recording([path], marker="knee")


def test_units_override_the_header(tmp_path, ur3):
    _, rec = ur3
    pts = rec.joints[0].points
    path = tmp_path / "cm.trc"
    tf.write_trc(path, np.arange(len(pts)) * 0.01, {"tip": pts}, unit="cm")
    cm = read_recording([path])
    np.testing.assert_allclose(cm.joints[0].points, pts, atol=1e-7)  # 6 decimals of cm
    assert "units: cm (from the header's Units)" in cm.notes[0]
    forced = read_recording([path], units="mm")  # the header is wrong: values are mm
    np.testing.assert_allclose(forced.joints[0].points, pts / 10.0, atol=1e-8)
    assert "overrides cm" in forced.notes[0]


def test_motive_rigid_body_carries_orientation(tmp_path, ur3):
    _, rec = ur3
    pts = rec.joints[5].points
    t = np.arange(len(pts)) * 0.01
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (len(pts), 1))
    path = tmp_path / "rb.csv"
    tf.write_motive(path, t, {"Robot:m1": pts + 0.01}, rigid={"Tool": np.hstack([pts, quat])})
    take = read_take(path, max_bytes=1 << 26)
    assert take.rigid_bodies == ("Tool",) and "Tool" in take.rotations
    rec1 = read_recording([path])
    assert rec1.joints[0].orientations is not None
    assert any("rigid body Tool used" in n for n in rec1.notes)


def test_mismatched_extension_and_malformed_files_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "take.c3d"
    bad.write_text("1,2,3\n4,5,6\n7,8,9\n")
    assert main(["identify", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "take.c3d: named .c3d but its content is not a c3d file" in err
    assert len(err.strip().splitlines()) == 1
    trunc = tmp_path / "t.csv"
    trunc.write_text("Format Version,1.23,Length Units,Millimeters\n\n,Type,Marker\n")
    assert main(["identify", str(trunc)]) == 2
    assert "Motive CSV without" in capsys.readouterr().err
    npy = tmp_path / "obj.npy"
    np.save(npy, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    assert main(["identify", str(npy)]) == 2
    assert "obj.npy" in capsys.readouterr().err


REAL_MOTIVE = Path(__file__).parent / "data" / "motive" / "V4_yaw45roll90_excerpt.csv"
"""A real Motive 1.24 export (a thrown glider, MIT licence: tests/data/motive/LICENSE)."""


def test_a_real_motive_export_is_read():
    take = read_take(REAL_MOTIVE, max_bytes=1 << 20)
    assert take.format == "Motive 1.24" and take.unit == "m" and take.rate == 120.0
    assert take.rigid_bodies == ("V4Glider",) and len(take.markers) == 6
    assert take.rotations == {}  # Rotation Type XYZ (Euler): not used
    rec = read_recording([REAL_MOTIVE])
    pts = rec.joints[0].points
    assert pts.shape == (21, 3)
    np.testing.assert_allclose(pts[0], [-1.720502, 1.284071, 0.546926])  # the file's row 0
    np.testing.assert_allclose(rec.joints[0].times[-1], 0.166667)
    assert any("rigid body V4Glider used" in n for n in rec.notes)


def test_format_variants(tmp_path):
    pts = np.array([[0.1, 0.2, 0.3], [0.11, 0.2, 0.3], [0.12, 0.21, 0.3], [0.13, 0.22, 0.31]])
    # QTM before 2.x: no Frame/Time column row, rows of x y z only; 0,0,0 is a gap.
    old = tmp_path / "old.tsv"
    rows = "\n".join("\t".join(f"{v * 1000:.3f}" for v in p) for p in pts)
    old.write_text(
        "NO_OF_FRAMES\t5\nNO_OF_CAMERAS\t4\nNO_OF_MARKERS\t1\nFREQUENCY\t50\nNO_OF_ANALOG\t0\n"
        "ANALOG_FREQUENCY\t0\nDESCRIPTION\t--\nTIME_STAMP\t2010-01-01, 10:00:00\n"
        "DATA_INCLUDED\t3D\nMARKER_NAMES\ttip\n" + rows + "\n0.000\t0.000\t0.000\n"
    )
    rec = read_recording([old])
    np.testing.assert_allclose(rec.joints[0].points, pts, atol=1e-9)
    np.testing.assert_allclose(rec.joints[0].times, [0, 0.02, 0.04, 0.06])
    assert any("1 of 5 samples with gaps" in n for n in rec.notes)
    # Vicon: Trajectories followed by another block after a blank line.
    vicon = tmp_path / "v.csv"
    tf.write_vicon(vicon, {"tip": pts})
    with vicon.open("a") as handle:
        handle.write("\r\nModel Outputs\r\n100\r\n,,Robot:Angle,,\r\nFrame,Sub Frame,X,Y,Z\r\n")
    np.testing.assert_allclose(read_recording([vicon]).joints[0].points, pts, atol=1e-9)


def test_uploaded_tracker_files_are_read_like_files(tmp_path, ur3):
    _, rec = ur3
    uploads = []
    for j, jr in reversed(list(enumerate(rec.joints, start=1))):  # any upload order
        path = tmp_path / f"j{j}.trc"
        tf.write_trc(path, np.arange(len(jr.points)) * 0.01, {"tip": jr.points})
        uploads.append((f"C:\\\\takes\\\\j{j}.trc", path.read_bytes()))
    got = recording_from_uploads(uploads)
    for a, b in zip(got.joints, rec.joints, strict=True):
        np.testing.assert_allclose(a.points, b.points, atol=1e-9)
    take = tmp_path / "take.c3d"
    tf.write_c3d(take, {"tip": rec.joints[0].points})
    one = recording_from_uploads([("take.c3d", take.read_bytes())])
    assert one.n_joints == 1 and one.joints[0].times is not None
