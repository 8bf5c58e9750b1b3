"""C3D (the biomechanics binary standard), read with ``ezc3d``.

``ezc3d`` (pyomeca, MIT, C++ with Python wheels for 3.8-3.13) is the maintained C3D
reader: it handles the three processor formats (Intel, DEC, MIPS), integer and float
storage and the parameter section, which a hand-written reader would each get wrong
in some exporter's files. Points: ``POINT:LABELS``, ``POINT:UNITS``, ``POINT:RATE``;
a negative residual marks a sample not seen (ezc3d reads it as NaN).
"""

from __future__ import annotations

import os
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats.budget import check_decoded, decoded_budget
from dhscope.identify.io.formats.take import Take, UpAxis, times_from_rate, unit_from_word

BLOCK = 512
"""C3D sections are counted in 512-byte blocks."""

PROCESSORS = {84: "<", 85: "<", 86: ">"}
"""Parameter-section processor byte -> byte order: Intel, DEC (little-endian words),
MIPS (big-endian)."""

HEADER_FRAMES_MAX = 65535
"""The header's 16-bit last-frame word saturates here; longer files give their count in
POINT:FRAMES, which ezc3d reads (the truncation check then trusts the file's size)."""

WORKER_BASE_BYTES = 768 * 2**20
"""Address space of the ezc3d child beyond what its file may decode to (interpreter,
numpy, ezc3d and their mappings: ~150 MiB measured, with room for allocator slack)."""

WORKER_SECONDS = 10.0
"""Time the ezc3d child may take for a small file; a few ms in practice. A damaged
parameter section can make ezc3d loop: it is killed past this."""

WORKER_SECONDS_PER_MIB = 1.0
"""...plus this per MiB of file (ezc3d reads ~50 MiB/s)."""

_WORKER = Path(__file__).with_name("c3d_worker.py")
_READ_FAILED = 3  # c3d_worker.READ_FAILED, not imported: the worker is a script


@dataclass(frozen=True)
class C3DHeader:
    """What a C3D's header and parameter-section prefix declare."""

    points: int
    """3-D points per frame."""
    analog: int
    """Analog samples per frame (all channels)."""
    frames: int
    """Frames (last - first + 1), from the 16-bit header words."""
    float_storage: bool
    """Samples stored as float32 (negative scale factor), else int16."""
    data_start: int
    """Byte offset of the data section."""


def check_c3d(data: bytes, source: str) -> C3DHeader:
    """The pure-Python checks that run before ezc3d sees a file.

    The header's counts against the file's size (a truncated file is refused, not read
    as fewer frames; a lying one is refused before anything is allocated), and a walk
    of the parameter section: every group and parameter record inside the section,
    each pointing forward to the next, its declared dimensions held by the record.
    These are what made ezc3d allocate gigabytes or loop.

    Raises:
        RecordingError: what is wrong, in one line.
    """
    if len(data) < 2 * BLOCK:
        raise RecordingError(f"not a C3D file: {len(data)} bytes, under two blocks", source)
    param_block = data[0]
    param_at = (param_block - 1) * BLOCK
    if param_block < 2 or data[1] != 0x50 or param_at + 4 > len(data):
        raise RecordingError("not a C3D file (bad header key)", source)
    order = PROCESSORS.get(data[param_at + 3])
    if order is None:
        raise RecordingError(
            f"not a readable C3D file (unknown processor type {data[param_at + 3]})", source
        )
    words = struct.unpack_from(order + "10H", data, 2)
    points, analog, first, last = words[0], words[1], words[2], words[3]
    data_block = words[7]
    float_storage = _scale_is_negative(data, data[param_at + 3])
    frames = max(0, last - first + 1)
    data_start = (data_block - 1) * BLOCK
    if data_block < 2 or data_start > len(data):
        raise RecordingError(
            f"not a readable C3D file (data section at block {data_block} of {len(data) // BLOCK})",
            source,
        )
    _walk_parameters(data, param_at, order, source)
    sample = 4 if float_storage else 2
    per_frame = (4 * points + analog) * sample
    if per_frame and last < HEADER_FRAMES_MAX:
        held = (len(data) - data_start) // per_frame
        if held < frames:
            raise RecordingError(
                f"truncated C3D: the header declares {frames} frames of {points} points, "
                f"the file holds {held}",
                source,
            )
    check_decoded(
        frames * (4 * points + analog) * 8, len(data), source, f"{frames} frames of {points} points"
    )
    return C3DHeader(points, analog, frames, float_storage, data_start)


SIGN_BYTE = {84: 15, 85: 13, 86: 12}
"""Byte of the header's scale factor (bytes 12-15) holding its sign bit, per processor:
IEEE little-endian (Intel), VAX F with its first 16-bit word little-endian (DEC),
IEEE big-endian (MIPS). Only the sign is needed: negative means float storage."""


def _scale_is_negative(data: bytes, processor: int) -> bool:
    """Whether the header's scale factor is negative (samples stored as float32)."""
    return bool(data[SIGN_BYTE[processor]] & 0x80)


def _walk_parameters(data: bytes, start: int, order: str, source: str) -> None:
    """Walk every group and parameter record of the parameter section (see
    :func:`check_c3d`); refuse the first that does not fit."""
    blocks = data[start + 2]
    end = min(len(data), start + max(blocks, 1) * BLOCK)
    at = start + 4
    while at + 2 <= end:
        name_len = abs(struct.unpack_from("b", data, at)[0])
        ident = struct.unpack_from("b", data, at + 1)[0]
        if name_len == 0:
            return  # the end marker
        next_at = at + 2 + name_len
        if next_at + 2 > end:
            raise _damaged(at, "a record runs past the parameter section", source)
        (offset,) = struct.unpack_from(order + "h", data, next_at)
        body = next_at + 2
        if ident > 0:  # a parameter: type, dimensions, data, description
            if body + 2 > end:
                raise _damaged(at, "a parameter runs past the section", source)
            kind, dims_n = struct.unpack_from("bB", data, body)
            if kind not in (-1, 1, 2, 4) or dims_n > 7:
                raise _damaged(at, f"parameter type {kind} with {dims_n} dimensions", source)
            dims = data[body + 2 : body + 2 + dims_n]
            count = abs(kind)
            for d in dims:
                count *= d
            if body + 2 + dims_n + count > end:
                raise _damaged(
                    at, f"a parameter declares {count} bytes past the section's end", source
                )
        if offset == 0:
            return  # the last record
        if offset < 0 or next_at + offset <= at:
            raise _damaged(at, f"a record points back ({offset})", source)
        at = next_at + offset


def _damaged(at: int, why: str, source: str) -> RecordingError:
    return RecordingError(f"damaged C3D parameter section at byte {at}: {why}", source)


def read_c3d(data: bytes, source: str) -> Take:
    """Parse a C3D file: :func:`check_c3d`, then ezc3d in a memory-capped child
    process (see :mod:`.c3d_worker`), on a temporary copy of the bytes."""
    header = check_c3d(data, source)
    with tempfile.TemporaryDirectory(prefix="dhscope-c3d-") as folder:
        path = Path(folder) / "in.c3d"
        path.write_bytes(data)
        out = Path(folder) / "out.npz"
        _run_worker(path, out, len(data), source)
        # What ezc3d read (its parameters may declare more than the header did) is
        # held to the same budget before this process loads it.
        check_decoded(out.stat().st_size, len(data), source, "points (as ezc3d read them)")
        with np.load(out, allow_pickle=False) as got:
            points = np.array(got["points"], dtype=float)  # (4, markers, frames)
            residuals = np.array(got["residuals"]) if "residuals" in got else None
            labels = [str(s) for s in got["labels"]]
            unit = str(got["units"][0]).strip() if len(got["units"]) else ""
            rate_text = str(got["rate"][0]) if len(got["rate"]) else ""
            y_screen = str(got["y_screen"][0]) if len(got["y_screen"]) else ""
    if points.ndim != 3 or points.shape[1] == 0:
        raise RecordingError("C3D file holds no points", source)
    if points.shape[2] < header.frames:
        raise RecordingError(
            f"truncated C3D: the header declares {header.frames} frames, "
            f"{points.shape[2]} were read",
            source,
        )
    markers = {}
    for i, name in enumerate(labels[: points.shape[1]]):
        xyz = points[:3, i, :].T.copy()
        if residuals is not None and residuals.ndim == 3 and residuals.shape[1] > i:
            xyz[residuals[0, i, : xyz.shape[0]] < 0] = np.nan
        markers[name or f"point{i + 1}"] = xyz
    try:
        rate: float | None = float(rate_text) if rate_text else None
    except ValueError:
        rate = None
    up, up_where = _up_axis({"Y_SCREEN": {"value": [y_screen] if y_screen else []}})
    return Take(
        source=source,
        format="C3D",
        markers=markers,
        times=times_from_rate(points.shape[2], rate),
        unit=unit_from_word(unit, source, "POINT:UNITS") if unit else None,
        unit_where="POINT:UNITS",
        up_axis=up,
        up_where=up_where,
        rate=rate,
    )


def _run_worker(path: Path, out: Path, size: int, source: str) -> None:
    """Run ezc3d on ``path`` in the child; refuse the file in one line if it fails."""
    limit = WORKER_BASE_BYTES + 2 * decoded_budget(size)
    seconds = WORKER_SECONDS + WORKER_SECONDS_PER_MIB * size / 2**20
    # One BLAS thread: every extra thread reserves address space the cap would count.
    env = {
        **os.environ,
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        # The parent's import path: ezc3d is found wherever this process found it.
        "PYTHONPATH": os.pathsep.join(p for p in sys.path if p),
    }
    try:
        done = subprocess.run(
            # -P: the script's folder (this package's modules) is not put on the path.
            [sys.executable, "-P", str(_WORKER), str(path), str(out), str(limit)],
            capture_output=True,
            timeout=seconds,
            env=env,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise RecordingError(
            f"not a readable C3D file (ezc3d did not finish in {seconds:.0f} s)", source
        ) from None
    if done.returncode == _READ_FAILED:
        message = done.stderr.decode("utf-8", errors="replace").strip().splitlines()
        raise RecordingError(
            f"not a readable C3D file ({message[-1] if message else 'ezc3d refused it'})",
            source,
        )
    if done.returncode != 0 or not out.exists():
        raise RecordingError(
            f"not a readable C3D file (ezc3d stopped with status {done.returncode})", source
        )


def _up_axis(params: dict[str, Any]) -> tuple[UpAxis | None, str]:
    """POINT:Y_SCREEN names the axis drawn up on screen (``+Z`` in most labs)."""
    value = params.get("Y_SCREEN", {}).get("value", [])
    if len(value):
        axis = str(value[0]).strip().lstrip("+-").upper()
        if axis in ("X", "Y", "Z"):
            return cast(UpAxis, axis), "POINT:Y_SCREEN"
    return None, ""


__all__ = ["C3DHeader", "check_c3d", "read_c3d"]
