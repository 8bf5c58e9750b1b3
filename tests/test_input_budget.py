"""A budget for every input: a small file that declares a huge content is refused in
one line before anything is decoded, and a damaged C3D cannot take the process down.

Truth: each hostile file is built to declare far more than its size may decode to
(``identify.formats.budget``); the CLI runs in a child capped at
:data:`CLI_MEMORY_CAP` bytes of address space, so a decode that slipped through
would end in a MemoryError (exit 1), not in the one-line refusal (exit 2) asserted.
"""

from __future__ import annotations

import io
import random
import resource
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats import parse_take, read_take
from dhscope.identify.io.formats.binary import read_npy
from dhscope.identify.io.formats.c3d import read_c3d
from tests import tracker_files as tf
from tests.hang_guard import no_hang

CLI_MEMORY_CAP = 3 * 2**30
"""Address space of the CLI child (bytes): numpy and pyarrow map ~1 GiB; each bomb
here would decode to 6-9 GiB."""

MAX_BYTES = 2**30
"""Read limit for these files (they are all small)."""

ROWS_PER_CHUNK = 1_000_000
"""Constant rows per Parquet row group / Feather record batch written."""


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    """``dhscope ARGS`` in a child with :data:`CLI_MEMORY_CAP` of address space."""

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (CLI_MEMORY_CAP, CLI_MEMORY_CAP))

    return subprocess.run(
        [sys.executable, "-m", "dhscope", *args],
        capture_output=True,
        text=True,
        timeout=120,
        preexec_fn=cap,
        check=False,
    )


def _constant(rows: int) -> pa.Table:
    ones = np.ones(rows)
    return pa.table({"t": ones, "x": ones, "y": ones, "z": ones}, metadata={"units": "m"})


def _parquet_bomb(path: Path, groups: int) -> None:
    """``groups`` row groups of a million constant rows, all pointing at one stored
    group (its footer repeated): a 150 KB file whose footer says groups x 1e6 rows,
    every one of them really decodable."""
    one = path.with_suffix(".one")
    pq.write_table(_constant(ROWS_PER_CHUNK), one, compression="zstd")
    raw = one.read_bytes()
    (footer_len,) = struct.unpack("<i", raw[-8:-4])
    meta = pq.read_metadata(one)
    single = pq.read_metadata(one)
    for _ in range(groups - 1):
        meta.append_row_groups(single)
    footer = io.BytesIO()
    meta.write_metadata_file(footer)
    path.write_bytes(raw[: -8 - footer_len] + footer.getvalue()[4:])


def _feather_bomb(path: Path, batches: int) -> None:
    """``batches`` zstd record batches of a million constant rows."""
    table = _constant(ROWS_PER_CHUNK)
    options = pa.ipc.IpcWriteOptions(compression="zstd")
    with (
        pa.OSFile(str(path), "wb") as sink,
        pa.ipc.new_file(sink, table.schema, options=options) as w,
    ):
        for _ in range(batches):
            w.write_table(table)


def _arc(n: int = 300) -> np.ndarray:
    angle = np.linspace(0.0, 2.0, n)
    return np.column_stack([0.9 + 0.2 * np.cos(angle), -0.4 + 0.2 * np.sin(angle), 0.3 + 0 * angle])


def test_parquet_of_300m_constant_rows_is_refused_before_decoding(tmp_path):
    path = tmp_path / "bomb.parquet"
    _parquet_bomb(path, 300)
    assert path.stat().st_size < 1_000_000
    assert pq.read_metadata(path).num_rows == 300_000_000
    with no_hang("parquet bomb"), pytest.raises(RecordingError) as error:
        read_take(path, max_bytes=MAX_BYTES)
    assert "bomb.parquet" in str(error.value) and "300000000 rows" in str(error.value)
    with pytest.raises(RecordingError, match="300000000 rows"):  # an upload's bytes too
        parse_take(path.read_bytes(), "bomb.parquet", "parquet")
    done = _cli("identify", str(path), "--joint-types", "R")
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "300000000 rows" in done.stderr


def test_feather_of_200m_constant_rows_is_refused_before_decoding(tmp_path):
    path = tmp_path / "bomb.feather"
    _feather_bomb(path, 200)
    assert path.stat().st_size < 2_000_000
    with no_hang("feather bomb"), pytest.raises(RecordingError) as error:
        read_take(path, max_bytes=MAX_BYTES)
    assert "bomb.feather" in str(error.value) and "200000000 rows" in str(error.value)
    done = _cli("identify", str(path), "--joint-types", "R")
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and "200000000 rows" in done.stderr


def test_honest_binary_files_still_read(tmp_path):
    """The budget refuses lies, not recordings: a 100,000-row Parquet of noisy floats
    (zstd), a Feather and an .npy read whole."""
    rng = np.random.default_rng(5)
    angle = np.linspace(0.0, 2.0, 100_000)
    points = np.column_stack([np.cos(angle), np.sin(angle), 0 * angle]) * 0.3
    points += rng.normal(0, 5e-5, points.shape)
    t = np.arange(len(points)) * 0.004
    for name, write in (
        ("a.parquet", lambda p: tf.write_parquet(p, t, points)),
        ("a.feather", lambda p: tf.write_parquet(p, t, points, feather=True)),
        ("a.npy", lambda p: tf.write_npy(p, t, points)),
    ):
        path = tmp_path / name
        write(path)
        take = read_take(path, max_bytes=MAX_BYTES)
        np.testing.assert_allclose(next(iter(take.markers.values())), points, atol=1e-12)


def _npy_with_shape(shape: bytes) -> bytes:
    raw = io.BytesIO()
    np.save(raw, _arc(50))
    return raw.getvalue().replace(b"(50, 3)", shape)


@pytest.mark.parametrize(
    ("shape", "said"),
    [
        (b"(1000000000000, 3)", "declares 1000000000000 rows, the file holds 50"),
        (b"(-5, 3)", "negative shape"),
        (b"(-1, -1)", "2-D numeric array of 3, 4 or 8 columns"),
        (b"(51, 3)", "declares 51 rows, the file holds 50"),
    ],
)
def test_npy_header_that_lies_is_refused_before_allocating(tmp_path, shape, said):
    data = _npy_with_shape(shape)
    with pytest.raises(RecordingError, match=said):
        read_npy(data, "lie.npy")
    path = tmp_path / "lie.npy"
    path.write_bytes(data)
    with pytest.raises(RecordingError, match=said):
        read_take(path, max_bytes=MAX_BYTES)


def _c3d(tmp_path: Path, frames: int = 300) -> bytes:
    path = tmp_path / "ok.c3d"
    angle = np.linspace(0.0, 2.0, frames)
    tf.write_c3d(path, {"tip": np.column_stack([np.cos(angle), np.sin(angle), 0 * angle]) * 0.3})
    return path.read_bytes()


C3D_SEEDS = (1, 3, 7, 10, 17, 29)
"""16 random bytes at a random place of the parameter section, per seed (the probe's
case): seed 7 made ezc3d loop for ever, 17 allocate until ``std::bad_alloc``, 10 and
29 ended as "Internal error: OSError"; the others are found by the section walk.
(``test_fuzz_readers.py`` runs many more.)"""


def test_c3d_with_16_random_bytes_in_its_parameters_is_read_or_refused(tmp_path):
    base = _c3d(tmp_path)
    section = (base[0] - 1) * 512
    refused = read = 0
    for seed in C3D_SEEDS:
        rng = random.Random(seed)
        data = bytearray(base)
        at = rng.randrange(section + 4, section + 512 * data[section + 2] - 16)
        data[at : at + 16] = bytes(rng.randrange(256) for _ in range(16))
        with no_hang(f"C3D seed {seed}"):
            try:
                take = read_c3d(bytes(data), f"seed{seed}.c3d")
            except RecordingError as exc:
                assert f"seed{seed}.c3d: " in str(exc) and "\n" not in str(exc)
                refused += 1
            else:
                assert all(m.shape[1] == 3 for m in take.markers.values())
                read += 1
    assert refused == len(C3D_SEEDS)  # each of these seeds damages a record
    assert refused + read == len(C3D_SEEDS)


def test_truncated_c3d_is_refused_not_read_as_fewer_frames(tmp_path):
    base = _c3d(tmp_path)
    data_start = (struct.unpack_from("<H", base, 16)[0] - 1) * 512
    frame_bytes = 4 * 4  # one point, float32 x, y, z, residual
    for frames_left in (299, 150, 8):
        with pytest.raises(RecordingError, match=r"truncated C3D: the header declares 300 frames"):
            read_c3d(base[: data_start + frames_left * frame_bytes], "cut.c3d")
    take = read_c3d(base, "whole.c3d")
    assert len(take.markers["tip"]) == 300


def test_c3d_header_declaring_a_huge_take_is_refused(tmp_path):
    base = bytearray(_c3d(tmp_path))
    base[2:4] = struct.pack("<H", 60000)  # header word 2: 60,000 points per frame
    with pytest.raises(
        RecordingError,
        match=r"cut\.c3d: truncated C3D: .* 300 frames of 60000 points",
    ):
        read_c3d(bytes(base), "cut.c3d")


MINIMAL_URDF = """<robot name="r">
  <link name="base"><visual><geometry><mesh filename="meshes/{mesh}"/></geometry></visual></link>
  <link name="tip"/>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="tip"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
"""


def test_a_2gib_sparse_mesh_is_left_out_with_a_note(tmp_path):
    """The probe's sparse 2 GiB STL beside a URDF: not loaded (it took the server to
    5.9 GB), said in the notes; a small mesh beside it still loads."""
    from dhscope.identify.io.urdf import MAX_MESH_BYTES, load_urdf

    (tmp_path / "meshes").mkdir()
    big = tmp_path / "meshes" / "big.stl"
    with big.open("wb") as handle:
        handle.truncate(2 * 2**30)  # sparse: no disk used
    assert big.stat().st_size > MAX_MESH_BYTES
    path = tmp_path / "robot.urdf"
    path.write_text(MINIMAL_URDF.format(mesh="big.stl"))
    with no_hang("2 GiB mesh"):
        model = load_urdf(path, load_meshes=True)
    notes = " ".join(model.notes)
    assert "1 mesh file over the 64 MiB limit left out (first: big.stl)" in notes
    assert "not found" not in notes  # said once, as what it is
    import trimesh

    small = tmp_path / "meshes" / "small.stl"
    trimesh.creation.box().export(small)
    path.write_text(MINIMAL_URDF.format(mesh="small.stl"))
    model = load_urdf(path, load_meshes=True)
    assert not model.notes


def test_a_text_coordinate_column_is_refused_before_it_is_decoded(tmp_path):
    """A dictionary-encoded 1 MB string repeated a million times: a ~1 MB Parquet whose
    'x' column decodes to a terabyte. Refused by its type, from the schema."""
    rows = 1_000_000
    words = pa.DictionaryArray.from_arrays(
        pa.array(np.zeros(rows, dtype=np.int32)), pa.array(["x" * 2**20])
    )
    ones = np.ones(rows)
    path = tmp_path / "words.parquet"
    pq.write_table(pa.table({"x": words, "y": ones, "z": ones}), path)
    assert path.stat().st_size < 8 * 2**20
    with no_hang("text column"), pytest.raises(RecordingError) as error:
        read_take(path, max_bytes=MAX_BYTES)
    assert "words.parquet: column 'x' is not numeric (string)" in str(error.value)
