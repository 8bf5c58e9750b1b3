"""The standard step-by-step construction of the DH frames, as a model: no drawing, no text.

Step 0 is the base frame. Step i (1..n-1) takes axes i and i+1, places frame i on
axis i+1 and moves frame i-1 onto it by the four elementary motions of DH row i;
step n places frame n (no axis follows) and plays row n. The motion is driven by
``phase`` in [0, 4]: phase k..k+1 plays motion k of

    A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)

(rotate theta about z_{i-1}, slide d along z_{i-1}, slide a along x_i, rotate alpha
about x_i), built from :func:`identify.kinematics.dh_matrices` pieces, so that at
phase 4 the moving frame is frame i-1 times the row: frame i itself. The row played
is the one at the recording pose (theta or d includes the joint's value there).

Here: the steps and their rows (:func:`motion_pose`, :func:`motion_sizes`), the
alternatives the conventions did not take (:func:`ghosts_for`, :func:`origin_ghost`)
and what moving the common normal of a parallel pair does (:func:`shift_normal`).
Pure numpy on an :class:`~identify.pipeline.Identification`: tested without viser.
The text is :mod:`app.viewer.step_text`, the drawing :mod:`app.viewer.step_scene`,
the playback timing :mod:`app.viewer.step_schedule`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal, get_args

import numpy as np

from dhscope.identify.forms.dh import DHRow, DHTable, row_between, table_from_frames
from dhscope.identify.forms.kinematics import dh_matrices, fk_deviation
from dhscope.identify.geometry.conventions import ParallelOrigin
from dhscope.identify.geometry.frames import build_frames
from dhscope.identify.pipeline import Identification

PHASE_MAX = 4.0
"""Phase at which all four elementary motions are done."""

Motion = Literal["theta", "d", "a", "alpha"]
"""The elementary motions of a DH row, in the order they are applied."""

MOTIONS: tuple[Motion, ...] = ("theta", "d", "a", "alpha")
"""Motion k is played for phase in [k, k+1]."""

Ghost = Literal["x sign", "origin"]
"""Alternatives shown as ghosts: the other sign of x, the other origin of a parallel pair."""


ZERO_MOTION = 1e-7
"""A motion smaller than this (m or rad) has nothing to show: Play skips it."""

LANDING_TOLERANCE = 1e-9
"""Gap (m, rad) between row-reproduced and identified frame under which the text
says nothing: the frames are exact DH frames up to rounding."""


def step_count(ident: Identification) -> int:
    """Number of steps: the base frame, then one per frame 1..n (n + 1)."""
    return len(ident.axes) + 1


def row_for_step(step: int) -> int | None:
    """The 1-based DH row a step builds (None for step 0, the base frame)."""
    return None if step <= 0 else step


def check_step(ident: Identification, step: int) -> None:
    """Raise ValueError when ``step`` is not one of the construction's steps."""
    if not 0 <= step < step_count(ident):
        raise ValueError(f"step {step} outside 0..{step_count(ident) - 1}")


def recording_row(ident: Identification, i: int) -> DHRow:
    """Row i (1-based) between frames i-1 and i at the recording pose (theta, d include home)."""
    return row_between(ident.frames[i - 1].pose, ident.frames[i].pose)


def motion_fractions(phase: float) -> tuple[float, float, float, float]:
    """How much of each elementary motion is done at ``phase`` (each in [0, 1])."""
    first, second, third, fourth = (min(max(phase - k, 0.0), 1.0) for k in range(4))
    return first, second, third, fourth


def motion_pose(ident: Identification, step: int, phase: float) -> np.ndarray:
    """(4, 4) pose of the animated frame at ``phase`` of ``step``.

    Frame i-1 times Rz(s0 theta) Tz(s1 d) Tx(s2 a) Rx(s3 alpha), s_k the fractions
    of :func:`motion_fractions`; at phase 4 this is frame i-1 times DH row i.
    Step 0 has no motion: the base frame.
    """
    check_step(ident, step)
    if step == 0:
        return ident.frames[0].pose.copy()
    row = recording_row(ident, step)
    s0, s1, s2, s3 = motion_fractions(phase)
    pieces = dh_matrices(
        [0.0, 0.0, s2 * row.a, 0.0],
        [0.0, 0.0, 0.0, s3 * row.alpha],
        [0.0, s1 * row.d, 0.0, 0.0],
        [s0 * row.theta, 0.0, 0.0, 0.0],
    )  # Rz(theta), Tz(d), Tx(a), Rx(alpha)
    out = ident.frames[step - 1].pose.copy()
    for piece in pieces:
        out = out @ piece
    return out


def landing_error(ident: Identification, step: int) -> tuple[float, float]:
    """(m, rad) between the frame the row reproduces at phase 4 and the identified frame.

    Zero up to rounding for exact DH frames; the paper's rules can leave a frame
    whose x is a hair off normal to z_{i-1}, which no DH row reaches exactly.
    """
    if step == 0:
        return 0.0, 0.0
    got, want = motion_pose(ident, step, PHASE_MAX), ident.frames[step].pose
    dist = float(np.linalg.norm(got[:3, 3] - want[:3, 3]))
    rel = got[:3, :3].T @ want[:3, :3]
    angle = math.acos(min(1.0, max(-1.0, (float(np.trace(rel)) - 1.0) / 2.0)))
    return dist, angle


def ghosts_for(ident: Identification, step: int) -> tuple[Ghost, ...]:
    """The alternatives a step shows as ghosts: the other x sign when the sign was
    free; for a parallel pair, the origin of the placement rule that differs most
    (:func:`origin_ghost`), when one differs at all."""
    check_step(ident, step)
    if step == 0 or step == len(ident.axes):
        return ()
    fs = ident.frames[step]
    out: list[Ghost] = []
    if "x sign" in fs.free and fs.x_alternative is not None:
        out.append("x sign")
    if origin_ghost(ident, step) is not None:
        out.append("origin")
    return tuple(out)


GHOST_MIN_DISTANCE = 1e-4
"""An alternative origin nearer than this (m; 0.1 mm) to the chosen one is not
drawn: a ghost on top of the real origin shows nothing (the 0.000 mm ghost)."""


@dataclass(frozen=True)
class OriginGhost:
    """Where another parallel-origin rule would put frame i's origin."""

    rule: str
    """The rule (a ``parallel_origin`` value)."""
    origin: np.ndarray
    """(3,) its origin of frame i (m)."""
    d: float
    """Row i's d under it (m)."""
    d_next: float
    """Row i+1's d under it (m)."""


_GHOST_CACHE: dict[tuple[int, int], tuple[Identification, OriginGhost | None]] = {}
_GHOST_CACHE_SIZE = 64


def origin_ghost(ident: Identification, step: int) -> OriginGhost | None:
    """For a parallel pair, the other rule whose row-i d differs most from the chosen
    one (for the UR3 the 112 mm ``paper`` rule), None when every rule coincides
    within :data:`GHOST_MIN_DISTANCE` or the pair is not parallel. The ghost origin is
    frame i's origin moved by that difference along the axes (the frames before it
    kept), and d_i+1 takes the difference back, as for :func:`shift_normal`.

    Every rule's frames come from :func:`identify.frames.build_frames`, everything
    else in the conventions unchanged (as the diagnostics compare them).
    """
    if not 0 < step < len(ident.axes):
        return None
    rel = ident.frames[step].relation
    if rel is None or rel.kind != "parallel":
        return None
    key = (id(ident), step)
    hit = _GHOST_CACHE.get(key)
    if hit is not None and hit[0] is ident:
        return hit[1]
    nominal = ident.comparison.nominal if ident.comparison is not None else None
    fs, prev = ident.frames[step], ident.frames[step - 1]
    d_here, d_next_here = ident.table.rows[step - 1].d, ident.table.rows[step].d
    jt = "".join(ax.joint_type for ax in ident.axes)
    best: OriginGhost | None = None
    best_gap = GHOST_MIN_DISTANCE
    rules: tuple[ParallelOrigin, ...] = get_args(ParallelOrigin)
    for rule in rules:
        if rule == ident.conventions.parallel_origin or (rule == "nominal" and nominal is None):
            continue
        conv = replace(ident.conventions, parallel_origin=rule)
        frames = build_frames(ident.axes, conv, home=ident.home, nominal=nominal)
        table = table_from_frames([f.pose for f in frames], jt, ident.home)
        # Row i's d under the rule, the frames before it as they are: what this pair's
        # rule decides (a rule that moved an earlier frame moves this origin too, but
        # that is the earlier pair's lesson).
        gap = abs(table.rows[step - 1].d - d_here)
        if gap > best_gap:
            best_gap = gap
            delta = table.rows[step - 1].d - d_here
            best = OriginGhost(
                rule,
                fs.origin + delta * prev.z,
                table.rows[step - 1].d,
                d_next_here - delta * float(fs.z @ prev.z),
            )
    if len(_GHOST_CACHE) > _GHOST_CACHE_SIZE:
        _GHOST_CACHE.clear()
    _GHOST_CACHE[key] = (ident, best)
    return best


# ------------------------------------------------------------------ where the normal sits

FK_CHECK_SAMPLES = 200
"""Random configurations over which a moved normal's forward kinematics is compared."""

FK_CHECK_SEED = 7
"""Seed of those configurations (the same every time: the figure does not flicker)."""


FK_SAME = 1e-6
"""An FK change under this (m; 1 µm) is rounding: the normal of exactly parallel axes
moves freely (0.000 mm on exact axes), and the demo's axes 0.004 deg apart move it by
a few µm per 100 mm, well under any tracker's scatter but not rounding."""

EXACTLY_PARALLEL = 1e-9
"""A pair whose angle is under this (rad) is exactly parallel: every line normal to
both is a common normal, and moving the normal changes nothing (to rounding)."""

NORMAL_PROBE = 0.1
"""How far (m) the normal is moved to say what moving it costs (100 mm, as the strip's
label says)."""

NormalVerdict = Literal["same robot", "within the scatter", "another robot"]
"""What moving the normal of a parallel pair does to the forward kinematics: nothing
(exactly parallel axes), less than the recorded points' scatter (no recording tells
the two tables apart), or more (the table describes another robot)."""


@dataclass(frozen=True)
class NormalCost:
    """What moving a parallel pair's normal costs in forward kinematics, measured."""

    fk_change: float
    """Largest end-point distance (m) between the moved and the identified table."""
    probe_change: float
    """The same for the normal moved :data:`NORMAL_PROBE` (what moving it costs, said
    before it is moved)."""
    scatter: float
    """The recorded points' scatter about the two joints' fitted circles (m): the
    largest RMS (radial or out of plane) of the pair's fits; 0 without fits."""
    angle: float
    """The pair's angle (rad): 0 for exactly parallel axes."""
    verdict: NormalVerdict
    """:data:`NormalVerdict`."""


def pair_scatter(ident: Identification, i: int) -> float:
    """The recorded points' scatter (m) about the fits of joints i and i+1: the largest
    RMS, radial or out of plane; 0 without fits (exact axes)."""
    fits = ident.fits or ()
    pair = [f for f in fits[i - 1 : i + 1] if f is not None]
    figures = [v for f in pair for v in (f.rms_radial, f.rms_plane) if math.isfinite(v)]
    return max(figures, default=0.0)


def normal_cost(
    ident: Identification, step: int, fk_change: float, probe_change: float
) -> NormalCost:
    """Judge an FK change of the moved normal (m) against the points' scatter."""
    rel = ident.frames[step].relation
    angle = rel.angle if rel is not None else 0.0
    scatter = pair_scatter(ident, step)
    verdict: NormalVerdict
    if fk_change <= FK_SAME or angle <= EXACTLY_PARALLEL:
        verdict = "same robot"
    elif fk_change <= scatter:
        verdict = "within the scatter"
    else:
        verdict = "another robot"
    return NormalCost(fk_change, probe_change, scatter, angle, verdict)


@dataclass(frozen=True)
class NormalShift:
    """What moving a parallel pair's common normal along the axes does."""

    offset: float
    """How far frame i's origin moved along axis i+1 (m)."""
    table: DHTable
    """The DH table with frame i there."""
    d: float
    """Row i's d (m)."""
    d_next: float
    """Row i+1's d (m)."""
    fk_change: float
    """Largest end-point distance (m) between this table's and the identification's
    forward kinematics over :data:`FK_CHECK_SAMPLES` random configurations: 0 up to
    rounding for exactly parallel axes, the DH approximation for nearly parallel ones."""
    cost: NormalCost
    """What that change means, against the recorded points' scatter."""


def normal_range(ident: Identification, step: int, extent: float) -> tuple[float, float]:
    """Offsets (m) along axis i+1 the "where the normal sits" slider spans: half the
    robot's ``extent`` (m) either way, and the ghost rule's origin."""
    lo, hi = -0.5 * extent, 0.5 * extent
    ghost = origin_ghost(ident, step)
    if ghost is not None:
        fs = ident.frames[step]
        t = float((ghost.origin - fs.origin) @ fs.z)
        lo, hi = min(lo, t), max(hi, t)
    return lo, hi


def shift_normal(ident: Identification, step: int, offset: float) -> NormalShift:
    """Frame i moved by ``offset`` (m) along its z (axis i+1): the table and its FK change.

    Raises:
        ValueError: ``step`` is not a parallel pair.
    """
    check_step(ident, step)
    rel = ident.frames[step].relation
    if rel is None or rel.kind != "parallel":
        raise ValueError(f"step {step} is not a parallel pair: its normal is fixed")
    table, change = _moved_table(ident, step, float(offset))
    _, probe = _moved_table(ident, step, NORMAL_PROBE)
    cost = normal_cost(ident, step, change, probe)
    return NormalShift(
        float(offset), table, table.rows[step - 1].d, table.rows[step].d, change, cost
    )


def _moved_table(ident: Identification, step: int, offset: float) -> tuple[DHTable, float]:
    """The table with frame ``step`` moved ``offset`` (m) along its z, and its FK change."""
    poses = [f.pose.copy() for f in ident.frames]
    poses[step][:3, 3] += offset * poses[step][:3, 2]
    jt = "".join(ax.joint_type for ax in ident.axes)
    table = table_from_frames(poses, jt, ident.home)
    rng = np.random.default_rng(FK_CHECK_SEED)
    lo = np.array([-math.pi if t == "R" else -0.1 for t in jt])
    q = rng.uniform(lo, -lo, size=(FK_CHECK_SAMPLES, len(jt)))
    return table, float(fk_deviation(table, ident.table, q).max())


def motion_sizes(ident: Identification, step: int) -> tuple[float, float, float, float]:
    """|theta|, |d|, |a|, |alpha| of the step's recording-pose row (zeros for step 0)."""
    if step == 0:
        return (0.0, 0.0, 0.0, 0.0)
    row = recording_row(ident, step)
    return (abs(row.theta), abs(row.d), abs(row.a), abs(row.alpha))


def next_motion(sizes: Sequence[float], phase: float) -> float | None:
    """The phase where the first motion of size > :data:`ZERO_MOTION` at or after
    ``phase`` starts (``sizes``: the step's four motions in playing order)."""
    for k in range(math.floor(phase + 1e-12), 4):
        if sizes[k] > ZERO_MOTION:
            return max(float(k), phase)
    return None


def current_motion(phase: float) -> int | None:
    """The motion (0..3) playing at ``phase``; None at 4 (done)."""
    if phase >= PHASE_MAX:
        return None
    return min(int(max(phase, 0.0)), 3)


__all__ = [
    "EXACTLY_PARALLEL",
    "FK_CHECK_SAMPLES",
    "FK_CHECK_SEED",
    "FK_SAME",
    "GHOST_MIN_DISTANCE",
    "LANDING_TOLERANCE",
    "MOTIONS",
    "NORMAL_PROBE",
    "PHASE_MAX",
    "ZERO_MOTION",
    "Ghost",
    "Motion",
    "NormalCost",
    "NormalShift",
    "NormalVerdict",
    "OriginGhost",
    "check_step",
    "current_motion",
    "ghosts_for",
    "landing_error",
    "motion_fractions",
    "motion_pose",
    "motion_sizes",
    "next_motion",
    "normal_cost",
    "normal_range",
    "origin_ghost",
    "pair_scatter",
    "recording_row",
    "row_for_step",
    "shift_normal",
    "step_count",
]
