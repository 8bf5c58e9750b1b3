"""Every reader fuzzed: truncated files, flipped bytes and lying headers end as a
one-line refusal naming the file, or as a recording that identifies or is refused in
one line. Never another exception (the viewer's "Internal error"), never a hang.

Truth: each case is a real export of a recorded arc (the writers of
``tests/tracker_files.py``, ezc3d, pyarrow, numpy) damaged by a seeded generator, so
a failure names its seed and can be replayed. The read goes through the CLI's path
(a file) or the viewer's (the upload's bytes), alternately, then the geometric
identification of whatever was read.
"""

from __future__ import annotations

import random
import re
import struct
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dhscope.identify.errors import InputError
from dhscope.identify.geometry.conventions import RECOMMENDED
from dhscope.identify.io.readers import read_recording, recording_from_uploads
from dhscope.identify.pipeline import identify
from tests import tracker_files as tf
from tests.hang_guard import no_hang

CASES = 200
"""Damaged files per text reader (each takes a few ms)."""

BINARY_CASES = 150
"""Damaged files per binary reader."""

C3D_CASES = 120
"""Damaged C3D files: those the Python checks pass go to ezc3d's child (~0.3 s)."""

GEOMETRIC = replace(RECOMMENDED, refine=False)
"""What is read is identified geometrically (the refinement adds nothing here)."""

FRAMES = 120
"""Samples of the arc written."""


def _arc() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    angle = np.linspace(0.0, 2.2, FRAMES)
    points = np.column_stack(
        [0.9 + 0.25 * np.cos(angle), -0.4 + 0.25 * np.sin(angle), 0.3 + 0 * angle]
    )
    return angle * 0.5, points + rng.normal(0, 5e-5, points.shape)


Writer = Callable[[Path, np.ndarray, np.ndarray], None]
"""Writes a recording's times and points (m) to a file."""


def _written(tmp: Path, suffix: str, write: Writer) -> bytes:
    path = tmp / f"base{suffix}"
    t, points = _arc()
    write(path, t, points)
    return path.read_bytes()


WRITERS: dict[str, tuple[str, Writer]] = {
    "plain": (".csv", lambda p, t, x: np.savetxt(p, np.column_stack([t, x]), delimiter=",")),
    "motive": (".csv", lambda p, t, x: tf.write_motive(p, t, {"Robot:tip": x})),
    "vicon": (".csv", lambda p, t, x: tf.write_vicon(p, {"tip": x})),
    "qtm": (".tsv", lambda p, t, x: tf.write_qtm(p, t, {"tip": x})),
    "trc": (".trc", lambda p, t, x: tf.write_trc(p, t, {"tip": x})),
    "c3d": (".c3d", lambda p, t, x: tf.write_c3d(p, {"tip": x})),
    "parquet": (".parquet", lambda p, t, x: tf.write_parquet(p, t, x, unit="mm")),
    "feather": (".feather", lambda p, t, x: tf.write_parquet(p, t, x, unit="mm", feather=True)),
    "npy": (".npy", lambda p, t, x: tf.write_npy(p, t, x)),
}

_NUMBER = re.compile(rb"\d+")


def _damaged(base: bytes, rng: random.Random) -> bytes:
    """One damage: truncation, flipped bytes, a block of random bytes, a header number
    made huge or negative, or a line repeated."""
    data = bytearray(base)
    kind = rng.randrange(6)
    if kind == 0:
        return bytes(data[: rng.randrange(len(data))])
    if kind == 1:
        for _ in range(rng.randint(1, 8)):
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        return bytes(data)
    if kind == 2:
        at = rng.randrange(len(data))
        data[at : at + 16] = bytes(rng.randrange(256) for _ in range(16))
        return bytes(data)
    if kind == 3:  # a lying header: a number in the first 600 bytes made absurd
        head = [m for m in _NUMBER.finditer(bytes(data[:600]))]
        if head:
            m = rng.choice(head)
            lie = rng.choice([b"999999999999", b"-1", b"0", b"4294967295", b"1e308"])
            return bytes(data[: m.start()]) + lie + bytes(data[m.end() :])
        return bytes(data)
    if kind == 4:  # a binary header word made absurd
        at = rng.randrange(0, min(len(data) - 4, 1024))
        data[at : at + 4] = struct.pack("<I", rng.choice([0, 1, 0x7FFFFFFF, 0xFFFFFFFF]))
        return bytes(data)
    lines = bytes(data).split(b"\n")
    k = rng.randrange(len(lines))
    return b"\n".join(lines[:k] + [lines[k]] * rng.randint(2, 50) + lines[k:])


def _one_line_naming(exc: InputError, name: str) -> None:
    """One line, naming the file (or, for a problem of the whole recording, an option)."""
    text = str(exc)
    assert "\n" not in text, text
    assert name in text or text.startswith(("--", "units", "sources")), text


def _fuzz(tmp_path: Path, fmt: str, cases: int) -> dict[str, int]:
    suffix, write = WRITERS[fmt]
    base = _written(tmp_path, suffix, write)
    outcome = {"read": 0, "refused": 0}
    for seed in range(cases):
        rng = random.Random(f"{fmt}-{seed}")
        data = _damaged(base, rng)
        name = f"j1{suffix}"  # a joint file's name, so that uploads are read as one
        folder = tmp_path / f"seed{seed}"
        folder.mkdir()
        path = folder / name
        path.write_bytes(data)
        with no_hang(f"{fmt} seed {seed}"):
            try:
                upload = seed % 2
                rec = recording_from_uploads([(name, data)]) if upload else read_recording([path])
                identify(rec, "R" * rec.n_joints, GEOMETRIC, home=np.zeros(rec.n_joints))
                outcome["read"] += 1
            except InputError as exc:
                _one_line_naming(exc, name)
                outcome["refused"] += 1
            except Exception as exc:
                pytest.fail(f"{fmt} seed {seed}: {type(exc).__name__}: {exc}")
        path.unlink()
        folder.rmdir()
    return outcome


@pytest.mark.parametrize("fmt", ["plain", "motive", "vicon", "qtm", "trc"])
def test_text_readers_survive_damage(tmp_path, fmt):
    outcome = _fuzz(tmp_path, fmt, CASES)
    assert outcome["refused"] > 0  # the damage is seen, not always read as something
    assert sum(outcome.values()) == CASES


@pytest.mark.parametrize("fmt", ["parquet", "feather", "npy"])
def test_binary_readers_survive_damage(tmp_path, fmt):
    outcome = _fuzz(tmp_path, fmt, BINARY_CASES)
    assert outcome["refused"] > BINARY_CASES // 4
    assert sum(outcome.values()) == BINARY_CASES


@pytest.mark.slow
def test_c3d_reader_survives_damage(tmp_path):
    outcome = _fuzz(tmp_path, "c3d", C3D_CASES)
    assert outcome["refused"] > C3D_CASES // 4
    assert sum(outcome.values()) == C3D_CASES


VIEWER_CASES = 8
"""Damaged uploads per format sent through a viewer tab (each may identify: ~0.2 s)."""


@pytest.mark.slow
def test_damaged_uploads_never_end_as_an_internal_error_in_the_viewer(tmp_path, tab):
    """The same damage, uploaded on the Load tab and identified: a red notification
    in one line naming the file or a table, never "Internal error"; the tab's last
    good identification stays whenever one is refused."""
    from viewer_clients import click, upload

    source = tab.panels.source
    for fmt, (suffix, write) in WRITERS.items():
        base = _written(tmp_path, suffix, write)
        for seed in range(VIEWER_CASES):
            data = _damaged(base, random.Random(f"viewer-{fmt}-{seed}"))
            with no_hang(f"viewer {fmt} seed {seed}"):
                upload(source.recording_upload, f"j1{suffix}", data)
                if not source.apply_uploads.disabled:
                    click(source.apply_uploads)
                if not source.clear_uploads.disabled:
                    click(source.clear_uploads)
            internal = [n for n in tab.notes if n[0] == "Internal error"]
            assert not internal, f"{fmt} seed {seed}: {internal}"
            for _title, body, _ in tab.errors():
                assert "\n" not in body, body
    assert not [n for n in tab.notes if n[0] == "Internal error"]
    assert tab.errors()  # the damage was seen
    assert tab.controller.computed is not None
