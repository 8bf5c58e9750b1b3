"""Orientation from the plain 8-column point files (``t,x,y,z,qx,qy,qz,qw``).

The plain readers (:mod:`identify.readers`) keep x, y, z; a pose file also carries the
end effector's rotation, which gives revolute axis directions independently of the
radius (:mod:`identify.orientation`). This module reads the quaternion columns of such
files a second time (Arrow's CSV reader, or numpy for space-separated files) and
attaches them; a file whose quaternions are not unit rotations, or whose rows do not
match the points, keeps its points alone, with a note.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats._text import header_lines, numeric_columns
from dhscope.identify.io.recording import Recording

POSE_COLUMNS = 8
"""``t,x,y,z,qx,qy,qz,qw``."""

HEAD_BYTES = 65536
"""Bytes of a file's head read to recognise an 8-column pose file (its first lines)."""

UNIT_TOLERANCE = 1e-3
"""Quaternions whose norm is off 1 by more than this are not rotations: not used."""


def _layout(path: Path) -> tuple[str | None, int] | None:
    """(separator, lines to skip) of an 8-column file, or None for any other file."""
    with path.open("rb") as handle:  # the head only (not the whole file, once per joint)
        head = handle.read(HEAD_BYTES)
    lines = [ln for ln in header_lines(head, 4) if ln.strip()]
    if len(lines) < 2:
        return None
    skip = 0
    first = lines[0]
    for sep in (",", ";", "\t", None):
        cells = first.split(sep)
        if len(cells) == POSE_COLUMNS:
            try:
                [float(c) for c in cells]
            except ValueError:
                skip = 1  # a header row
                cells = lines[1].split(sep)
                if len(cells) != POSE_COLUMNS:
                    return None
            return sep, skip
    return None


def with_pose_orientations(recording: Recording) -> Recording:
    """Attach the quaternions of 8-column point files to their joints."""
    joints = list(recording.joints)
    notes = list(recording.notes)
    changed = False
    for i, joint in enumerate(joints):
        path = Path(joint.source)
        try:
            layout = _layout(path)
        except OSError:
            continue
        if layout is None:
            continue
        sep, skip = layout
        try:
            if sep is None:
                quats = np.loadtxt(path, skiprows=skip, usecols=range(4, 8), ndmin=2)
            else:
                data = path.read_bytes()
                quats = numeric_columns(data, skip, [4, 5, 6, 7], sep, str(path))
        except (RecordingError, ValueError, OSError):
            continue
        name = path.name
        norms = np.linalg.norm(quats, axis=1)
        if len(quats) != len(joint.points) or not np.isfinite(quats).all():
            notes.append(f"{name}: orientation columns not used (rows do not match the points)")
            continue
        if np.abs(norms - 1.0).max() > UNIT_TOLERANCE:
            notes.append(f"{name}: orientation columns not used (not unit quaternions)")
            continue
        joints[i] = replace(joint, orientations=quats)
        changed = True
    if not changed and notes == list(recording.notes):
        return recording
    return replace(recording, joints=tuple(joints), notes=tuple(notes))


__all__ = ["with_pose_orientations"]
