"""Parquet, Feather and .npy as exporters really write them: several row groups or
record batches, Arrow nulls for gaps, unused columns, Feather v1, uploads as bytes,
and large recordings read side by side. The truth is the array written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.parquet as pq
import pytest

from dhscope.identify.errors import RecordingError
from dhscope.identify.io import parallel_read
from dhscope.identify.io.formats import read_take
from dhscope.identify.io.formats.binary import read_arrow_table, read_npy
from dhscope.identify.io.readers import read_recording, recording_from_uploads

ROWS = 5000
"""Samples per file: enough for several 1000-row groups and NPY blocks to matter."""

GAP_EVERY = 41
"""Every 41st sample is missing (an Arrow null, as Arrow-native exporters write)."""

OFF_ORIGIN = np.array([0.9, -0.6, 0.2])
"""The arcs' centre is moved this far (m) from the tracker's origin, as in a real cell."""

MAX_BYTES = 2**30
"""Read limit for these small files."""


def _points(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    angle = np.linspace(-1.2, 1.4, ROWS)
    arc = np.column_stack([0.4 * np.cos(angle), 0.4 * np.sin(angle), 0.3 + 0 * angle])
    return arc + OFF_ORIGIN + rng.normal(0.0, 5e-5, arc.shape)


def _exported(points: np.ndarray) -> pa.Table:
    """Tip x/y/z with nulls at the gaps, a static base marker, a status text column."""
    times = np.arange(ROWS) * 0.004
    gaps = np.zeros(ROWS, dtype=bool)
    gaps[GAP_EVERY // 2 :: GAP_EVERY] = True
    columns = {"Time": pa.array(times)}
    for axis, k in zip("XYZ", range(3), strict=True):
        columns[f"tip:{axis}"] = pa.array(points[:, k], mask=gaps)
    for axis, value in zip("xyz", (0.4, -0.3, 0.0), strict=True):
        columns[f"base_{axis}"] = pa.array(np.full(ROWS, value))
    columns["status"] = pa.array(["ok"] * ROWS)
    return pa.table(columns, metadata={"units": "mm"})


def _write(path: Path, table: pa.Table, kind: str) -> None:
    if kind == "parquet":
        pq.write_table(table, path, row_group_size=1000)
    elif kind == "feather":
        feather.write_feather(table, path, chunksize=1000)
    else:
        feather.write_feather(table, path, version=1)


@pytest.mark.filterwarnings("ignore:Feather V1:DeprecationWarning")
@pytest.mark.parametrize("kind", ["parquet", "feather", "feather-v1"])
def test_row_groups_nulls_and_unused_columns(tmp_path, kind):
    points = _points(1) * 1e3  # the file says mm
    path = tmp_path / f"tip.{kind.split('-')[0]}"
    _write(path, _exported(points), kind)
    take = read_take(path, max_bytes=MAX_BYTES)
    assert set(take.markers) == {"tip", "base"}
    tip = take.markers["tip"]
    gaps = np.zeros(ROWS, dtype=bool)
    gaps[GAP_EVERY // 2 :: GAP_EVERY] = True
    assert np.isnan(tip[gaps]).all()  # nulls became NaN, in every row group
    np.testing.assert_array_equal(tip[~gaps], points[~gaps])
    np.testing.assert_array_equal(take.times, np.arange(ROWS) * 0.004)
    rec = read_recording([path])
    joint = rec.joints[0]
    np.testing.assert_allclose(joint.points, points[~gaps] / 1e3, rtol=0, atol=1e-15)
    notes = " ".join(rec.notes)
    assert f"{gaps.sum()} of {ROWS} samples with gaps" in notes
    # Feather v1 keeps no schema metadata: the unit comes from the magnitudes there.
    declared = "(the file declares none)" if kind == "feather-v1" else "(from the schema"
    assert "units: " in notes and "mm " in notes and declared in notes
    assert "static markers ignored" in notes and "base" in notes


@pytest.mark.parametrize("kind", ["parquet", "feather"])
def test_uploaded_bytes_read_as_the_file(tmp_path, kind):
    path = tmp_path / f"j1.{kind}"
    _write(path, _exported(_points(2) * 1e3), kind)
    from_file = read_recording([path])
    uploaded = recording_from_uploads([(path.name, path.read_bytes())])
    np.testing.assert_array_equal(uploaded.joints[0].points, from_file.joints[0].points)
    np.testing.assert_array_equal(uploaded.joints[0].times, from_file.joints[0].times)


def test_npy_transposed_blocks_keep_every_value(tmp_path):
    """More rows than one transposing block, float32 and Fortran order: every value
    lands in its place (t, then x, y, z, then the quaternion)."""
    rng = np.random.default_rng(3)
    array = np.asfortranarray(rng.normal(size=(40_000, 8)).astype(np.float32))
    path = tmp_path / "pose.npy"
    np.save(path, array)
    take = read_npy(path, str(path))
    np.testing.assert_array_equal(take.times, array[:, 0])
    np.testing.assert_array_equal(take.markers["points"], array[:, 1:4])
    np.testing.assert_array_equal(take.rotations["points"], array[:, 4:8])
    assert take.markers["points"].T.flags.c_contiguous  # (3, N) rows underneath
    again = read_npy(path.read_bytes(), "upload")
    np.testing.assert_array_equal(again.markers["points"], take.markers["points"])


def test_large_recordings_read_side_by_side_in_joint_order(tmp_path, monkeypatch):
    """The pooled read gives the sequential answer, and the first bad file's error."""
    paths = []
    for j in range(1, 4):
        path = tmp_path / f"j{j}.parquet"
        _write(path, _exported(_points(10 + j) * 1e3), "parquet")
        paths.append(path)
    sequential = read_recording(paths)
    monkeypatch.setattr(parallel_read, "PARALLEL_READ_BYTES", 0)
    pooled = read_recording(paths)
    for a, b in zip(pooled.joints, sequential.joints, strict=True):
        np.testing.assert_array_equal(a.points, b.points)
    paths[1].write_bytes(b"PAR1 not really")
    paths[2].write_bytes(b"PAR1 nor this")
    with pytest.raises(RecordingError) as error:
        read_recording(paths)
    assert "j2.parquet" in str(error.value) and "not a readable parquet file" in str(error.value)


def test_text_in_a_coordinate_column_is_one_line_error(tmp_path):
    table = pa.table({"t": [0.0, 1.0, 2.0], "x": ["a", "b", "c"], "y": [1.0] * 3, "z": [2.0] * 3})
    path = tmp_path / "bad.parquet"
    pq.write_table(table, path)
    with pytest.raises(RecordingError, match=r"bad\.parquet.*column 'x' is not numeric"):
        read_arrow_table(path, str(path), "parquet")


SAME_TOL = 1e-9
"""The same float64 points in another container: the tables and axes agree to rounding
(m, rad); a layout-dependent in-place edit moved them by whole samples (~0.1-1 m)."""

WORLD_TURN = 0.7
"""The tracker's world frame is turned by this (rad) about an oblique axis..."""

WORLD_SHIFT = np.array([1.5, -0.8, 0.6])
"""...and shifted by this (m): every circle is far from the origin."""


def _world(points: np.ndarray) -> np.ndarray:
    """Robot base coordinates -> the tracker's world frame (a rigid motion)."""
    from scipy.spatial.transform import Rotation

    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    return Rotation.from_rotvec(WORLD_TURN * axis).apply(points) + WORLD_SHIFT


@pytest.mark.parametrize("gaps", [False, True])
def test_same_points_same_table_in_every_container_off_the_origin(tmp_path, gaps):
    """CSV, Parquet, Feather and .npy of one recording, circles ~1.8 m off the origin:
    the same table and the same axis positions; and those axes are the base-frame
    recording's axes moved by the same rigid motion (the geometry's own truth)."""
    from dhscope.identify.geometry.conventions import RECOMMENDED
    from dhscope.identify.io.robots import load_robot
    from dhscope.identify.pipeline import identify
    from dhscope.identify.simulate.recordings import simulate
    from tests import tracker_files as tf

    robot = load_robot("ur3")
    base = simulate(robot, samples=300, noise=5e-5, seed=7)
    home = np.asarray(robot.home)
    paths: dict[str, list[Path]] = {k: [] for k in ("csv", "parquet", "feather", "npy")}
    for j, jr in enumerate(base.joints, start=1):
        points = _world(jr.points)
        if gaps:
            points[GAP_EVERY // 2 :: GAP_EVERY] = np.nan
        t = np.arange(len(points)) * 0.01
        for kind, where in paths.items():
            path = tmp_path / f"j{j}.{kind}"
            if kind == "csv":
                keep = np.isfinite(points).all(axis=1)
                rows = np.column_stack([t, points])[keep]
                np.savetxt(path, rows, delimiter=",", fmt="%.17g", header="t,x,y,z", comments="")
            elif kind == "npy":
                tf.write_npy(path, t, points)
            else:
                tf.write_parquet(path, t, points, unit="m", feather=kind == "feather")
            where.append(path)
    found = {
        kind: identify(read_recording(where, units="m"), robot.joint_types, RECOMMENDED, home=home)
        for kind, where in paths.items()
    }
    truth = identify(base, robot.joint_types, RECOMMENDED, home=home)
    csv = found["csv"]
    # The CSV's axes are the base-frame axes, moved: the fits are equivariant.
    if not gaps:
        for got, want in zip(csv.axes, truth.axes, strict=True):
            np.testing.assert_allclose(got.point, _world(want.point[None])[0], atol=SAME_TOL)
            np.testing.assert_allclose(
                got.direction, _world(want.direction[None])[0] - WORLD_SHIFT, atol=SAME_TOL
            )
    assert np.linalg.norm(csv.axes[0].point) > 1.0  # really off the origin
    for kind in ("parquet", "feather", "npy"):
        got = found[kind]
        np.testing.assert_allclose(got.table.as_array(), csv.table.as_array(), atol=SAME_TOL)
        for a, b in zip(got.axes, csv.axes, strict=True):
            np.testing.assert_allclose(a.point, b.point, atol=SAME_TOL, err_msg=kind)
            np.testing.assert_allclose(a.direction, b.direction, atol=SAME_TOL, err_msg=kind)


def test_reading_never_edits_the_readers_arrays(tmp_path):
    """What a reader returned is unchanged after the identification: the recording owns
    fresh C-contiguous points, whatever the reader's layout."""
    from dhscope.identify.geometry.conventions import RECOMMENDED
    from dhscope.identify.io.formats.take import select
    from dhscope.identify.io.recording import JointRecording, Recording
    from dhscope.identify.pipeline import identify

    path = tmp_path / "j1.npy"
    angle = np.linspace(0.0, 2.5, 400)
    arc = np.column_stack([0.3 + 0.2 * np.cos(angle), 0.2 + 0.2 * np.sin(angle), 0.1 + 0 * angle])
    np.save(path, arc)
    take = read_npy(path, str(path))
    before = np.array(take.markers["points"])
    chosen = select(take, units="m")
    assert chosen.points.flags.c_contiguous and chosen.points.flags.owndata
    rec = Recording(joints=(JointRecording(points=chosen.points, source=str(path)),))
    result = identify(rec, "R", RECOMMENDED, home=np.zeros(1))
    np.testing.assert_array_equal(take.markers["points"], before)
    np.testing.assert_allclose(result.axes[0].point, [0.3, 0.2, 0.1], atol=1e-12)


def test_the_papers_ur3_recording_in_every_container_gives_the_csv_table(tmp_path, faria_data):
    """The probe's case: the real UR3 recording as Parquet, Feather and .npy was 1206 mm
    off its CSV table. The same float64 points now give the same refined table."""
    from dhscope.identify.api import identify_recording

    rec = read_recording([faria_data / "UR3"])
    tables = {}
    for kind in ("csv", "parquet", "feather", "npy"):
        paths = []
        for j, jr in enumerate(rec.joints, start=1):
            path = tmp_path / f"j{j}.{kind}"
            p = jr.points
            if kind == "csv":
                np.savetxt(path, p, delimiter=",", fmt="%.17g")
            elif kind == "npy":
                np.save(path, p)
            else:
                table = pa.table(
                    {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}, metadata={"units": "m"}
                )
                if kind == "parquet":
                    pq.write_table(table, path)
                else:
                    feather.write_feather(table, path)
            paths.append(path)
        ident = identify_recording(read_recording(paths, units="m"), robot="ur3")
        tables[kind] = ident.table.as_array()
    for kind in ("parquet", "feather", "npy"):
        np.testing.assert_allclose(tables[kind], tables["csv"], atol=SAME_TOL, err_msg=kind)
