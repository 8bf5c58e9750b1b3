"""Tracker files in: OptiTrack Motive, Vicon Nexus, Qualisys QTM, TRC, C3D, Parquet,
Feather and .npy, read by content (:mod:`.sniff`) into a :class:`Take`, then one
marker or rigid body chosen, in metres, gaps dropped (:mod:`.take`).

:func:`read_tracker_recording` is the one entry point the readers call: one
recording per file (a single file may be a whole continuous take, which
:mod:`identify.segment` splits into joints). ROS bags are read by :mod:`.rosbag` (a
take with its joint log); it imports ``rosbags`` only when a bag is read.
"""

from __future__ import annotations

import re
import stat
from collections.abc import Sequence
from functools import partial
from pathlib import Path

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats.binary import read_arrow_table, read_npy
from dhscope.identify.io.formats.c3d import read_c3d
from dhscope.identify.io.formats.motive import read_motive
from dhscope.identify.io.formats.poses import with_pose_orientations
from dhscope.identify.io.formats.qtm import read_qtm
from dhscope.identify.io.formats.sniff import (
    SNIFF_BYTES,
    TRACKER_EXTENSIONS,
    Format,
    check_extension,
    sniff,
    sniff_bytes,
)
from dhscope.identify.io.formats.take import Selected, Take, UnitDecision, select
from dhscope.identify.io.formats.trc import read_trc
from dhscope.identify.io.formats.vicon import read_vicon
from dhscope.identify.io.parallel_read import read_side_by_side
from dhscope.identify.io.recording import JointRecording, LengthUnit, Recording, UnitsOption

_JOINT_NUMBER = re.compile(r"(?:dh_j|joint|j)([0-9]+)\.[A-Za-z0-9]+$", re.IGNORECASE)


def parse_take(data: bytes, source: str, fmt: Format) -> Take:
    """Parse a tracker file's bytes in the given format."""
    if fmt == "motive":
        return read_motive(data, source)
    if fmt == "vicon":
        return read_vicon(data, source)
    if fmt == "qtm":
        return read_qtm(data, source)
    if fmt == "trc":
        return read_trc(data, source)
    if fmt == "c3d":
        return read_c3d(data, source)
    if fmt == "npy":
        return read_npy(data, source)
    return read_arrow_table(data, source, fmt)


def read_take(path: str | Path, *, max_bytes: int) -> Take:
    """Read a tracker file (any format :func:`sniff` knows).

    Raises:
        RecordingError: not a tracker file, too large, or malformed.
    """
    source = str(path)
    path = Path(path)
    try:
        info = path.stat()
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", source) from None
    if not stat.S_ISREG(info.st_mode):
        raise RecordingError("not a regular file", source)
    if info.st_size > max_bytes:
        raise RecordingError(
            f"{info.st_size} bytes: larger than the {max_bytes} byte limit", source
        )
    fmt = sniff(path)
    if fmt is None:
        raise RecordingError("not a tracker file this program reads", source)
    if fmt == "npy":
        return read_npy(path, source)  # straight from the file: no copy through bytes
    if fmt in ("parquet", "feather"):
        return read_arrow_table(path, source, fmt)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", source) from None
    return parse_take(data, source, fmt)


def is_tracker_file(path: str | Path) -> bool:
    """Whether a path is a tracker file (by content, or a tracker-only extension)."""
    p = Path(path)
    if p.suffix.lower() in TRACKER_EXTENSIONS:
        return True
    return p.is_file() and sniff(p) is not None


def read_tracker_recording(
    sources: Sequence[str | Path],
    *,
    units: UnitsOption = "auto",
    marker: str | None = None,
    max_bytes: int,
    decide: UnitDecision | None = None,
) -> Recording:
    """One recording per tracker file (joint order = file order), in metres.

    Args:
        sources: Tracker files.
        units: ``auto`` (each file's declared unit, else the magnitudes) or ``m`` /
            ``mm`` overriding them.
        marker: ``--marker``: the marker or rigid body tracked.
        max_bytes: Largest file accepted.
        decide: The readers' unit decision, for files that declare none.
    """
    takes = _read_takes(sources, max_bytes)
    return recording_from_takes(takes, units=units, marker=marker, decide=decide)


def _read_takes(sources: Sequence[str | Path], max_bytes: int) -> list[Take]:
    """Read the files side by side when they are large, as the point-file readers do."""
    return read_side_by_side(partial(read_take, max_bytes=max_bytes), sources)


def tracker_uploads(files: Sequence[tuple[str, bytes]]) -> list[tuple[str, Format]]:
    """The uploads that are tracker files, with their format (content first).

    Raises:
        RecordingError: an upload under a tracker-only extension whose content is
            no tracker file (as for files: :func:`.sniff.check_extension`).
    """
    out = []
    for name, content in files:
        fmt = sniff_bytes(content[:SNIFF_BYTES], name)
        check_extension(fmt, name, name)
        if fmt is not None:
            out.append((name, fmt))
    return out


def recording_from_tracker_uploads(
    files: Sequence[tuple[str, bytes]],
    *,
    units: UnitsOption = "auto",
    marker: str | None = None,
    max_bytes: int,
    decide: UnitDecision | None = None,
) -> Recording:
    """One recording per uploaded tracker file (see :func:`read_tracker_recording`),
    in joint order when every name numbers its joint (``j1.c3d``, ``joint0.trc``...),
    else in upload order."""
    found = [_JOINT_NUMBER.search(name) for name, _ in files]
    if all(found):
        number = {id(f): int(m[1]) for f, m in zip(files, found, strict=True) if m}
        files = sorted(files, key=lambda f: number[id(f)])
    takes = []
    for name, content in files:
        if len(content) > max_bytes:
            raise RecordingError(
                f"{len(content)} bytes: larger than the {max_bytes} byte limit", name
            )
        fmt = sniff_bytes(content[:SNIFF_BYTES], name)
        if fmt is None:
            raise RecordingError("not a tracker file this program reads", name)
        takes.append(parse_take(bytes(content), name, fmt))
    return recording_from_takes(takes, units=units, marker=marker, decide=decide)


def recording_from_takes(
    takes: Sequence[Take],
    *,
    units: UnitsOption = "auto",
    marker: str | None = None,
    decide: UnitDecision | None = None,
) -> Recording:
    """One recording per take: the tracked marker of each, in metres, gaps dropped."""
    joints: list[JointRecording] = []
    notes: list[str] = []
    units_seen: list[str] = []
    for i, take in enumerate(takes, start=1):
        source = take.source
        chosen: Selected = select(take, marker=marker, units=units, decide=decide)
        units_seen.append(chosen.unit)
        notes.extend(chosen.notes)
        joints.append(
            JointRecording(
                points=chosen.points,
                source=str(source),
                name=f"j{i}",
                times=chosen.times,
                orientations=chosen.orientations,
            )
        )
    unit: LengthUnit = "mm" if units_seen and all(u == "mm" for u in units_seen) else "m"
    return Recording(
        joints=tuple(joints),
        unit=unit,
        unit_note="",  # said per file in the notes
        notes=tuple(notes),
    )


__all__ = [
    "Format",
    "Selected",
    "Take",
    "is_tracker_file",
    "parse_take",
    "read_take",
    "read_tracker_recording",
    "recording_from_takes",
    "recording_from_tracker_uploads",
    "select",
    "sniff",
    "sniff_bytes",
    "tracker_uploads",
    "with_pose_orientations",
]
