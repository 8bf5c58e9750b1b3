"""Craig's modified DH construction, as a model: the steps, their rows and poses.

The same identification as :mod:`app.viewer.step_model`, written the other way:
step 0 is frame 0 (the same base frame), step i (1..n) moves frame i-1 onto frame
i, which sits **on axis i** (the standard frame i sits on axis i+1), and step n+1
is the fixed flange row onto the last frame (the standard frame n). Each step plays
the four elementary motions of modified row i in Craig's order,

    A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i),

by :func:`identify.modified.modified_motion_pose` (phase k..k+1 plays motion k of
:data:`~identify.modified.CRAIG_MOTIONS`): the frames and rows come from
:func:`identify.modified.standard_to_modified` of the identified table, never from
a second identification. No viser: the text is :mod:`app.viewer.modified_step_text`,
the drawing :mod:`app.viewer.modified_step_scene`.
"""

from __future__ import annotations

import numpy as np

from dhscope.app.viewer.step_model import PHASE_MAX
from dhscope.identify.forms.modified import (
    CRAIG_MOTIONS,
    ModifiedTable,
    modified_frame_poses,
    modified_motion_pose,
    standard_to_modified,
)
from dhscope.identify.pipeline import Identification

_TABLES: dict[int, tuple[Identification, ModifiedTable, np.ndarray]] = {}
_TABLES_SIZE = 16


def modified_of(ident: Identification) -> tuple[ModifiedTable, np.ndarray]:
    """The modified table of ``ident`` and its frames 0..n and the last frame at the
    recording pose, (n+2, 4, 4) world poses (cached per identification)."""
    hit = _TABLES.get(id(ident))
    if hit is not None and hit[0] is ident:
        return hit[1], hit[2]
    table = standard_to_modified(ident.table)
    frames = modified_frame_poses(table, ident.home)
    if len(_TABLES) > _TABLES_SIZE:
        _TABLES.clear()
    _TABLES[id(ident)] = (ident, table, frames)
    return table, frames


def modified_step_count(ident: Identification) -> int:
    """Steps: frame 0, frames 1..n (one per axis), the flange row (n + 2)."""
    return len(ident.axes) + 2


def check_modified_step(ident: Identification, step: int) -> None:
    """Raise ValueError when ``step`` is not one of the modified construction's steps."""
    if not 0 <= step < modified_step_count(ident):
        raise ValueError(f"step {step} outside 0..{modified_step_count(ident) - 1}")


def is_flange_step(ident: Identification, step: int) -> bool:
    """Step n+1: the fixed flange row onto the last frame."""
    return step == len(ident.axes) + 1


def frame_name(ident: Identification, k: int) -> str:
    """How modified frame ``k`` is called (0..n, and ``F`` the last frame)."""
    return "F" if k == len(ident.axes) + 1 else str(k)


def modified_motion_values(ident: Identification, step: int) -> tuple[float, float, float, float]:
    """(alpha_{i-1}, a_{i-1}, theta_i, d_i) played by ``step`` at the recording pose
    (theta or d include the joint's value there, as :func:`modified_motion_pose`)."""
    check_modified_step(ident, step)
    if step == 0:
        return (0.0, 0.0, 0.0, 0.0)
    table, _ = modified_of(ident)
    a, alpha, d, theta = (float(v) for v in table.with_flange()[step - 1])
    if step <= table.n:
        if table.joint_types[step - 1] == "R":
            theta += float(ident.home[step - 1])
        else:
            d += float(ident.home[step - 1])
    return (alpha, a, theta, d)


def modified_motion_sizes(ident: Identification, step: int) -> tuple[float, float, float, float]:
    """|alpha|, |a|, |theta|, |d| of the step (Craig's order; zeros for step 0)."""
    alpha, a, theta, d = modified_motion_values(ident, step)
    return abs(alpha), abs(a), abs(theta), abs(d)


def modified_pose(ident: Identification, step: int, phase: float) -> np.ndarray:
    """(4, 4) pose of the animated frame: frame step-1 carried part way to frame step."""
    check_modified_step(ident, step)
    table, frames = modified_of(ident)
    if step == 0:
        return frames[0].copy()
    return modified_motion_pose(table, ident.home, step, min(max(phase, 0.0), PHASE_MAX))


__all__ = [
    "CRAIG_MOTIONS",
    "check_modified_step",
    "frame_name",
    "is_flange_step",
    "modified_motion_sizes",
    "modified_motion_values",
    "modified_of",
    "modified_pose",
    "modified_step_count",
]
