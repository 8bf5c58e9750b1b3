"""Step-by-step construction of the DH frames, for teaching.

Step 0 shows the base frame. Step i (1..n-1) takes axes i and i+1: it says how
they lie and why (the dual numbers, the tolerances and margins), draws their
common normal, places frame i's origin and x, shows as ghosts the choices the
conventions did not take, and animates frame i-1 onto frame i by the four
elementary motions of DH row i. Step n places frame n and animates row n.

The animation is driven by ``phase`` in [0, 4]: phase k..k+1 plays motion k of

    A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)

(rotate theta about z_{i-1}, slide d along z_{i-1}, slide a along x_i, rotate
alpha about x_i), built from :func:`identify.kinematics.dh_matrices` pieces, so
that at phase 4 the moving frame is frame i-1 times the row: frame i itself.
The row animated is the one at the recording pose (theta or d includes the
joint's value there); the text gives the table's row too.

Teach mode (:class:`FrameStepper`) draws only what the step is about: the two
axes (spanning the step, not the robot), the points and fits of their joints,
the common normal, the frame being built (large, magenta origin), the frames
already built faded, the ghost of the alternative rule that differs most, and
for a parallel pair a translucent strip of the equally valid common normals with
a movable "where the normal sits" origin. Its labels go through a
:class:`~app.viewer.labels.LabelBoard` (one per object, never two at one place);
:meth:`FrameStepper.focus_points` is what the camera frames. For the panel:
:func:`step_blocks` (what happens / why / careful, and the one-row DH table),
:func:`motion_label`, :class:`Player` (Play: skips motions of zero size, has a
speed) and :func:`shift_normal` (d_i, d_i+1 and the forward-kinematics change
when the normal of a parallel pair is moved along the axes).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import viser

from dhscope.app.viewer.camera import CameraView
from dhscope.app.viewer.construction import (
    FOCUS_MARGIN,
    STEP_SHAFT,
    ZERO_MOTION,
    ConstructionScene,
    add_faded_frames,
    add_step_axes,
    axis_span,
    next_motion,
)
from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layers import (
    CENTRE_RADIUS,
    FRAME_AXES_LENGTH,
    FRAME_AXES_RADIUS,
    LINE_THICKNESS,
    NORMAL_COLOR,
    POINT_SIZE,
    RGB,
    SceneScale,
    circle_points,
    joint_color,
)
from dhscope.identify.conventions import PARALLEL_ORIGINS
from dhscope.identify.dh import DHRow, DHTable, row_between, table_from_frames
from dhscope.identify.diagnostics import NEAR_PARALLEL_DIAGNOSE, diagnose, fmt_deg, fmt_mm
from dhscope.identify.frames import build_frames
from dhscope.identify.identification import Identification
from dhscope.identify.kinematics import dh_matrices, fk_deviation
from dhscope.identify.numbers import fmt_angle, fmt_length

PHASE_MAX = 4.0
"""Phase at which all four elementary motions are done."""

Motion = Literal["theta", "d", "a", "alpha"]
"""The elementary motions of a DH row, in the order they are applied."""

MOTIONS: tuple[Motion, ...] = ("theta", "d", "a", "alpha")
"""Motion k is played for phase in [k, k+1]."""

Ghost = Literal["x sign", "origin"]
"""Alternatives shown as ghosts: the other sign of x, the other origin of a parallel pair."""

DIM_COLOR: RGB = (200, 200, 200)
"""Axes not involved in the step."""

GHOST_COLOR: RGB = (255, 175, 175)
"""The alternative the convention did not take: a pale red (x is red)."""

GHOST_ORIGIN_COLOR: RGB = (190, 190, 255)
"""The other placement of a parallel pair's origin: pale blue."""

PREVIOUS_ORIGIN_COLOR: RGB = (120, 120, 120)
"""Origin sphere of frame i-1 (where the motion starts)."""

HIGHLIGHT_SCALE = 1.8
"""Highlighted axes are drawn this much thicker than the layers' arrows."""

MOVING_SCALE = 1.3
"""The animated frame is drawn this much larger than the static ones, to stay visible."""

LANDING_TOLERANCE = 1e-9
"""Gap (m, rad) between row-reproduced and identified frame under which the text
says nothing: the frames are exact DH frames up to rounding."""


def step_count(ident: Identification) -> int:
    """Number of steps: the base frame, then one per frame 1..n (n + 1)."""
    return len(ident.axes) + 1


def row_for_step(step: int) -> int | None:
    """The 1-based DH row a step builds (None for step 0, the base frame)."""
    return None if step <= 0 else step


def _check_step(ident: Identification, step: int) -> None:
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
    _check_step(ident, step)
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
    _check_step(ident, step)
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
    for rule in PARALLEL_ORIGINS:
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


def normal_range(ident: Identification, step: int) -> tuple[float, float]:
    """Offsets (m) along axis i+1 the "where the normal sits" slider spans: the
    robot's extent either way, and the ghost rule's origin."""
    extent = SceneScale.of(ident).extent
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
    _check_step(ident, step)
    rel = ident.frames[step].relation
    if rel is None or rel.kind != "parallel":
        raise ValueError(f"step {step} is not a parallel pair: its normal is fixed")
    poses = [f.pose.copy() for f in ident.frames]
    poses[step][:3, 3] += float(offset) * poses[step][:3, 2]
    jt = "".join(ax.joint_type for ax in ident.axes)
    table = table_from_frames(poses, jt, ident.home)
    rng = np.random.default_rng(FK_CHECK_SEED)
    lo = np.array([-math.pi if t == "R" else -0.1 for t in jt])
    q = rng.uniform(lo, -lo, size=(FK_CHECK_SAMPLES, len(jt)))
    change = float(fk_deviation(table, ident.table, q).max())
    return NormalShift(float(offset), table, table.rows[step - 1].d, table.rows[step].d, change)


# ----------------------------------------------------------------------------- play

MOTION_SECONDS = 1.2
"""Seconds each elementary motion takes at speed 1: slow enough for a newcomer to
follow which parameter is moving."""

STEP_HOLD_SECONDS = 1.5
"""Seconds at speed 1 a step's pair and normal are shown before its motions play
(steps without motion are not held: nothing moves on step 0)."""


def motion_sizes(ident: Identification, step: int) -> tuple[float, float, float, float]:
    """|theta|, |d|, |a|, |alpha| of the step's recording-pose row (zeros for step 0)."""
    if step == 0:
        return (0.0, 0.0, 0.0, 0.0)
    row = recording_row(ident, step)
    return (abs(row.theta), abs(row.d), abs(row.a), abs(row.alpha))


def _next_motion(ident: Identification, step: int, phase: float) -> float | None:
    """The phase where the first motion of size > 0 at or after ``phase`` starts."""
    return next_motion(motion_sizes(ident, step), phase)


class Player:
    """Play: advances (step, phase) in time, skipping motions of zero size.

    Args:
        speed: Playback speed (1: a motion takes :data:`MOTION_SECONDS`).
    """

    def __init__(self, speed: float = 1.0) -> None:
        self.speed = float(speed)
        """Playback speed factor (> 0)."""
        self._hold = 0.0

    def start(self, ident: Identification, step: int) -> None:
        """Begin playing at ``step`` (held a moment when it has motions)."""
        self._hold = STEP_HOLD_SECONDS if self._next(ident, step, 0.0) is not None else 0.0

    def _count(self, ident: Identification) -> int:
        """Steps to play (a subclass plays another construction)."""
        return step_count(ident)

    def _next(self, ident: Identification, step: int, phase: float) -> float | None:
        """Where the next motion of size > 0 starts (a subclass: other motions)."""
        return _next_motion(ident, step, phase)

    def tick(
        self, ident: Identification, step: int, phase: float, dt: float
    ) -> tuple[int, float, bool]:
        """(step, phase, still playing) after ``dt`` seconds."""
        count = self._count(ident)
        speed = max(self.speed, 1e-3)
        budget = dt * speed
        while True:
            if self._hold > 0:
                used = min(self._hold, budget)
                self._hold -= used
                budget -= used
                if self._hold > 0:
                    return step, phase, True
            start = self._next(ident, step, phase)
            if start is None:  # nothing (more) moves here: on to the next step
                if step + 1 >= count:
                    return step, PHASE_MAX, False
                step, phase = step + 1, 0.0
                self.start(ident, step)
                if budget <= 0:
                    return step, phase, True
                continue
            phase = start
            k = math.floor(phase + 1e-12)
            room = (k + 1 - phase) * MOTION_SECONDS
            if budget < room:
                return step, phase + budget / MOTION_SECONDS, True
            budget -= room
            phase = float(k + 1)


# ----------------------------------------------------------------------------- text


def _row_line(row: DHRow) -> str:
    return (
        f"θ = {fmt_deg(row.theta)}, d = {fmt_mm(row.d)}, a = {fmt_mm(row.a)}, "
        f"α = {fmt_deg(row.alpha)}"
    )


def _motion_lines(ident: Identification, i: int) -> list[str]:
    row = recording_row(ident, i)
    table = ident.table.rows[i - 1]
    jtype = ident.axes[i - 1].joint_type
    lines = [
        f"**Row {i}** (frame {i - 1} → frame {i}), played by the Motion slider:",
        "",
        f"1. rotate θ = {fmt_deg(row.theta)} about z{i - 1} (axis {i})",
        f"2. slide d = {fmt_mm(row.d)} along z{i - 1}",
        f"3. slide a = {fmt_mm(row.a)} along x{i}",
        f"4. rotate α = {fmt_deg(row.alpha)} about x{i}",
        "",
    ]
    home = float(ident.home[i - 1])
    if home != 0.0:
        var, value = ("θ", fmt_deg(home)) if jtype == "R" else ("d", fmt_mm(home))
        lines.append(
            f"These are the values at the recording pose, where joint {i} stood at {value}; "
            f"the table takes that off {var}: {_row_line(table)}."
        )
    else:
        lines.append(f"The table's row {i}: {_row_line(table)}.")
    dist, angle = landing_error(ident, i)
    if dist > LANDING_TOLERANCE or angle > LANDING_TOLERANCE:
        lines.append(
            f"At the end of the motion the frame misses frame {i} by {fmt_mm(dist)} and "
            f"{fmt_deg(angle)}: frame {i}'s x is not exactly normal to both z{i - 1} and "
            f"z{i} (on a pair taken as parallel but not exactly so, no line near the robot "
            "is), and a DH row can only reach frames whose x is."
        )
    var = "θ" if jtype == "R" else "d"
    lines += [
        "",
        f"*What DH means here:* frame {i} sits on frame {i - 1} by turning about joint "
        f"{i}'s axis by θ and sliding along it by d to the common normal, then going a "
        + (
            f"along that normal to axis {i + 1} and twisting by α to line z up with it. "
            if i < ident.table.n
            else "along x and twisting by α: with no axis after the last, frame n is where "
            "the tracked point is, parallel to the frame before. "
        )
        + f"Moving joint {i} only adds to {var}.",
    ]
    return lines


def _test_rows(ident: Identification, i: int) -> list[str]:
    rel = ident.frames[i].relation
    assert rel is not None
    conv = ident.conventions
    if conv.tolerance_mode == "raw":
        tol = conv.raw_tolerance
        par_val, par_tol = f"{tol - rel.parallel_margin:.3g}", f"{tol:g}"
        par_margin = f"{rel.parallel_margin:.3g}"
        meet_val, meet_tol = fmt_mm(tol - rel.meet_margin), fmt_mm(tol)
        par_name = "parallel: 1 − |n·n'|"
        meet_name = "meet: parallel distance" if rel.parallel_margin > 0 else "meet: |dual part|"
    else:
        par_val = fmt_deg(conv.angle_tolerance - rel.parallel_margin)
        par_tol, par_margin = fmt_deg(conv.angle_tolerance), fmt_deg(rel.parallel_margin)
        meet_val = fmt_mm(conv.distance_tolerance - rel.meet_margin)
        meet_tol = fmt_mm(conv.distance_tolerance)
        par_name, meet_name = "parallel: angle", "meet: distance"
    meet_margin = fmt_mm(rel.meet_margin)
    yes = {True: "yes", False: "no"}
    return [
        "| test | value | tolerance | margin | passes |",
        "|---|---|---|---|---|",
        f"| {par_name} | {par_val} | {par_tol} | {par_margin} | {yes[rel.parallel_margin > 0]} |",
        f"| {meet_name} | {meet_val} | {meet_tol} | {meet_margin} | {yes[rel.meet_margin > 0]} |",
    ]


_KIND_MEANING = {
    "intersecting": "they meet in a point: the origin goes there and x is normal to both",
    "skew": "they neither meet nor are parallel: the origin goes to the foot of their unique "
    "common normal on axis {j}, and x along that normal",
    "parallel": "every line normal to both is a common normal: where the origin goes along "
    "the axes is a convention, not a measurement",
    "identical": "they are the same line: the origin and x stay where frame {p} had them",
}


def _rule(rule: str) -> str:
    """A frame's rule sentence without its leading "frame k:" (the heading says it)."""
    head, sep, rest = rule.partition(": ")
    return rest if sep and head.startswith("frame") else rule


def step_text(ident: Identification, step: int) -> str:
    """Markdown explaining ``step`` for a newcomer (lengths in mm, angles in deg)."""
    _check_step(ident, step)
    n = len(ident.axes)
    fs = ident.frames[step]
    head = f"### Step {step} (of 0..{n}): "
    if step == 0:
        return "\n".join(
            [
                head + "the base frame",
                "",
                f"Frame 0 is where the chain starts ({_rule(fs.rule)}). Its z axis is the axis of "
                "joint 1. Every next step builds one frame from a pair of neighbouring "
                "axes, and reads one DH row off the move from the previous frame.",
            ]
        )
    if step == n:
        return "\n".join(
            [
                head + f"frame {n}, the last",
                "",
                f"There is no axis {n + 1} to pair axis {n} with, so frame {n} follows a "
                f"convention: {_rule(fs.rule)}.",
                "",
                *_motion_lines(ident, step),
            ]
        )
    i, j = step, step + 1
    rel = fs.relation
    assert rel is not None
    meaning = _KIND_MEANING[rel.kind].format(j=j, p=i - 1)
    lines = [
        head + f"frame {i}, from axes {i} and {j}",
        "",
        f"Axes {i} and {j} are **{rel.kind}**: {meaning}.",
        "",
        f"Why: the dual dot product of the two axis lines, n·n' + ε (n·k' + k·n'), is "
        f"{rel.real:.6f} + ε {rel.dual * 1e3:.4f} mm. Its real part is cos(angle), angle "
        f"{fmt_deg(rel.angle)}; the size of its dual part is distance·sin(angle) (its sign "
        "follows the lines' directions)"
        + (
            ", too small to measure a distance by: for parallel lines the distance is taken "
            f"at axis {i}'s circle centre, {fmt_mm(rel.distance)}"
            if rel.kind in ("parallel", "identical")
            else f", distance {fmt_mm(rel.distance)}"
        )
        + f". Against the `{ident.conventions.tolerance_mode}` tolerances:",
        "",
        *_test_rows(ident, i),
        "",
        f"({rel.reason}.)",
        "",
        f"**Origin and x:** {fs.rule}.",
    ]
    ghosts = ghosts_for(ident, step)
    if ghosts:
        said = []
        if "x sign" in ghosts:
            said.append("the other sign of x (pale red arrow: just as valid, it flips θ and α)")
        if "origin" in ghosts:
            other = (
                "paper"
                if ident.conventions.parallel_origin == "previous-origin"
                else "previous-origin"
            )
            said.append(
                f"the origin `{other}` would choose (pale blue: it changes d{i} and "
                f"d{j}, not the robot)"
            )
        lines += ["", "**Left free by the geometry**, shown as ghosts: " + "; ".join(said) + "."]
    if rel.angle < NEAR_PARALLEL_DIAGNOSE:
        lines += ["", "**Diagnosis:** " + diagnose(ident)[i - 1].explanation]
    lines += ["", *_motion_lines(ident, step)]
    return "\n".join(lines)


# ----------------------------------------------------------------------------- step blocks

MOTION_SYMBOLS: tuple[str, ...] = ("θ", "d", "a", "α")
"""How the four motions are written."""


def _short(value: float, full: float, k: int) -> str:
    """``12.3 of 45.0 deg``: a motion's progress, one decimal, the unit once (deg for
    angles; mm for lengths, m or km when the full motion is that long)."""
    if k in (0, 3):
        a, b, unit = math.degrees(value), math.degrees(full), "deg"
    elif abs(full) < 10.0:
        a, b, unit = value * 1e3, full * 1e3, "mm"
    elif abs(full) < 1000.0:
        a, b, unit = value, full, "m"
    else:
        a, b, unit = value / 1e3, full / 1e3, "km"
    return f"{round(a, 1) + 0.0:.1f} of {round(b, 1) + 0.0:.1f} {unit}"


def current_motion(phase: float) -> int | None:
    """The motion (0..3) playing at ``phase``; None at 4 (done)."""
    if phase >= PHASE_MAX:
        return None
    return min(int(max(phase, 0.0)), 3)


def motion_label(ident: Identification, step: int, phase: float) -> str:
    """The moving frame's label: ``θ2 (1 of 4): 12.3 of 45.0 deg``; ``frame 2`` when done;
    ``frame 0 (base)`` on step 0."""
    _check_step(ident, step)
    if step == 0:
        return "frame 0 (base)"
    k = current_motion(phase)
    if k is None:
        return f"frame {step}"
    row = recording_row(ident, step)
    full = (row.theta, row.d, row.a, row.alpha)[k]
    done = motion_fractions(phase)[k] * full
    return motion_text(MOTION_SYMBOLS[k], step, k, _short(done, full, k))


def motion_text(symbol: str, step: int, k: int, amount: str) -> str:
    """A moving frame's label during motion ``k`` (0-3) of ``step``: ``θ2 (1 of 4): 12.3
    of 45.0 deg`` (``amount``: what :func:`_short` wrote). Both constructions' labels."""
    return f"{symbol}{step} ({k + 1} of 4): {amount}"


def widest_motion_text(
    symbols: Sequence[str], step: int, full: Sequence[float], kinds: Sequence[int]
) -> str:
    """The widest :func:`motion_text` of a step whose motions are ``full`` long (``kinds``:
    each motion's standard index, for :func:`_short`): the label's box is sized for it."""
    texts = [
        motion_text(symbols[k], step, k, "-" + _short(full[k], -full[k], kinds[k]))
        for k in range(4)
    ]
    return max(texts, key=len)


def motion_label_reserve(ident: Identification, step: int) -> str:
    """The widest :func:`motion_label` of a step (its box is sized for it)."""
    if step == 0:
        return "frame 0 (base)"
    row = recording_row(ident, step)
    return widest_motion_text(MOTION_SYMBOLS, step, (row.theta, row.d, row.a, row.alpha), range(4))


@dataclass(frozen=True)
class StepBlocks:
    """The Step tab's text in three short blocks, and the row being built."""

    title: str
    """One line: ``Step 2 of 6: frame 2, from axes 2 and 3 (parallel)``."""
    what: str
    """Markdown: what happens, the four motions, the current one in bold."""
    why: str
    """Markdown (collapsible): the relation, the dual numbers, the tolerance test."""
    careful: str
    """Markdown (collapsible): the diagnosis of a near-parallel pair; empty if none."""
    row: str
    """Markdown: the one-row DH table of the step, the animated cell highlighted."""


def _cell(text: str, on: bool) -> str:
    return f"**▶ {text}**" if on else text


def step_row_markdown(ident: Identification, step: int, phase: float) -> str:
    """The step's DH row (table values, mm and deg) as a one-row table, the cell of the
    motion playing in bold with a marker."""
    if step == 0:
        return "_Step 0 builds no row: frame 0 is where the chain starts._"
    row = ident.table.rows[step - 1]
    k = current_motion(phase)
    cells = [
        _cell(fmt_angle(row.theta), k == 0),
        _cell(fmt_length(row.d), k == 1),
        _cell(fmt_length(row.a), k == 2),
        _cell(fmt_angle(row.alpha), k == 3),
    ]
    lines = [
        f"| row | θ{step} | d{step} | a{step} | α{step} |",
        "|---|---|---|---|---|",
        f"| {step} | " + " | ".join(cells) + " |",
    ]
    home = float(ident.home[step - 1])
    if home != 0.0:
        jtype = ident.axes[step - 1].joint_type
        value = fmt_angle(home) if jtype == "R" else fmt_length(home)
        lines += [
            "",
            f"_The motions play this row at the recording pose, where joint {step} stood at "
            f"{value}: the table takes that off {'θ' if jtype == 'R' else 'd'}._",
        ]
    return "\n".join(lines)


def _what_lines(ident: Identification, step: int, phase: float) -> list[str]:
    i = step
    row = recording_row(ident, i)
    k_now = current_motion(phase)
    sizes = motion_sizes(ident, i)
    steps = [
        f"rotate θ = {fmt_angle(row.theta)} about z{i - 1}",
        f"slide d = {fmt_length(row.d)} along z{i - 1}",
        f"slide a = {fmt_length(row.a)} along x{i}",
        f"rotate α = {fmt_angle(row.alpha)} about x{i}",
    ]
    out = []
    for k, text in enumerate(steps):
        zero = " (nothing to do)" if sizes[k] <= ZERO_MOTION else ""
        line = f"{k + 1}. {text}{zero}"
        out.append(f"{k + 1}. **▶ {text}**{zero}" if k == k_now else line)
    return out


def step_blocks(
    ident: Identification, step: int, phase: float = 0.0, diagnosis: str | None = None
) -> StepBlocks:
    """The Step tab's text for ``step`` at ``phase`` (lengths mm/m/km, angles deg).

    Args:
        ident: The identification.
        step: 0..n.
        phase: Animation phase in [0, 4] (the current motion is highlighted).
        diagnosis: The pair's diagnosis text; None: computed when the pair is near
            parallel (a few ms).
    """
    _check_step(ident, step)
    n = len(ident.axes)
    fs = ident.frames[step]
    row_md = step_row_markdown(ident, step, phase)
    if step == 0:
        return StepBlocks(
            title=f"Step 0 of {n}: the base frame",
            what=(
                f"Frame 0 is where the chain starts: {_rule(fs.rule)}. Its z is axis 1. "
                "Nothing moves in this step; every next step builds one frame from two "
                "neighbouring axes and reads one DH row off the move."
            ),
            why="",
            careful="",
            row=row_md,
        )
    if step == n:
        what = [
            f"No axis {n + 1} follows, so frame {n} is placed by a convention: "
            f"{_rule(fs.rule)}. Frame {n - 1} moves onto it:",
            "",
            *_what_lines(ident, step, phase),
        ]
        return StepBlocks(
            title=f"Step {n} of {n}: frame {n}, the last",
            what="\n".join(what),
            why="",
            careful="",
            row=row_md,
        )
    i, j = step, step + 1
    rel = fs.relation
    assert rel is not None
    what = [
        f"Axes {i} and {j} are **{rel.kind}**. Frame {i} goes on axis {j}: "
        f"{_rule(fs.rule)}. Frame {i - 1} moves onto it:",
        "",
        *_what_lines(ident, step, phase),
    ]
    meaning = _KIND_MEANING[rel.kind].format(j=j, p=i - 1)
    why = [
        f"{meaning[0].upper()}{meaning[1:]}.",
        "",
        f"Dual dot product of the axis lines: {rel.real:.6f} + ε {rel.dual * 1e3:.4f} mm "
        f"(real part cos(angle): {fmt_angle(rel.angle)}; dual part distance·sin(angle); "
        f"distance {fmt_length(rel.distance)}). Against the "
        f"`{ident.conventions.tolerance_mode}` tolerances:",
        "",
        *_test_rows(ident, i),
    ]
    careful = ""
    if rel.angle < NEAR_PARALLEL_DIAGNOSE:
        careful = diagnosis if diagnosis is not None else diagnose(ident)[i - 1].explanation
    ghost = origin_ghost(ident, step)
    if ghost is not None:
        careful += (
            ("\n\n" if careful else "")
            + f"The ghost (pale blue) is where `{ghost.rule}` would put the origin: "
            f"d{i} = {fmt_length(ghost.d)}, d{j} = {fmt_length(ghost.d_next)}, the same robot."
        )
    return StepBlocks(
        title=f"Step {i} of {n}: frame {i}, from axes {i} and {j} ({rel.kind})",
        what="\n".join(what),
        why="\n".join(why),
        careful=careful,
        row=row_md,
    )


# ----------------------------------------------------------------------------- scene

STRIP_COLOR: RGB = (120, 160, 255)
"""The strip of equally valid common normals of a parallel pair."""

STRIP_OPACITY = 0.22
"""The strip is translucent: the axes and frames show through it."""

SITS_COLOR: RGB = (40, 90, 230)
"""The common normal moved by "where the normal sits"."""

STEP_LINE = 0.004
"""Line thickness of the step's normal (fraction of the step's size)."""

FAR_POINTER = 0.5
"""The arrow towards a frame kilometres away is this fraction of the step's size long."""


class FrameStepper(ConstructionScene):
    """Owns the scene nodes of the step-by-step construction (teach mode) under ``root``.

    ``show`` rebuilds the step's static nodes only when the identification or the
    step changes; a phase change moves the animated frame and relabels it (a few
    property assignments and a label layout), so a play timer can call it every tick.
    ``relayout(view)`` places the labels for another camera view (call it when the
    camera moves). ``focus_points(ident, step)`` is what the camera should frame.
    """

    def __init__(self, scene: viser.SceneApi, root: str = "/stepper") -> None:
        super().__init__(scene, root)
        self._group: viser.FrameHandle | None = None
        self._span: tuple[float, float] = (0.0, 0.0)
        self.normal_offset = 0.0
        """Where the normal of a parallel pair sits: offset (m) along axis i+1."""
        self.shift: NormalShift | None = None
        """The last :meth:`set_normal_offset` result (None: not a parallel step)."""

    # -- bookkeeping ---------------------------------------------------------------

    @property
    def ghosts(self) -> tuple[Ghost, ...]:
        """The ghosts currently drawn."""
        names: dict[str, Ghost] = {"ghost_x": "x sign", "ghost_origin": "origin"}
        return tuple(g for key, g in names.items() if key in self._static)

    def _ensure_root(self) -> bool:
        made = super()._ensure_root()
        if made:
            self._group = None
        return made

    # -- what the step is about ---------------------------------------------------

    def _core_points(self, ident: Identification, step: int) -> np.ndarray:
        """The step's near objects (see :meth:`focus_points`), without pointer or axes."""
        n = len(ident.axes)
        fs = ident.frames[step]
        pts = [ident.frames[max(step - 1, 0)].origin, fs.origin]
        if fs.feet is not None:
            pts += list(fs.feet)
        joints = [1] if step == 0 else ([step] if step == n else [step, step + 1])
        for j in joints:
            fit = (ident.fits or (None,) * n)[j - 1]
            if fit is not None:
                pts.append(fit.points.min(axis=0))
                pts.append(fit.points.max(axis=0))
            else:
                pts.append(ident.axes[j - 1].point)
        ghost = origin_ghost(ident, step)
        if ghost is not None:
            pts.append(ghost.origin)
        near = [p for p in pts if self._near(ident, p)]
        return np.array(near if near else [ident.axes[max(step, 1) - 1].point], dtype=float)

    def _step_size(self, ident: Identification, step: int) -> float:
        """Size (m) of what the step is about: its drawing is scaled to it."""
        return self._focus_size(self._core_points(ident, step))

    def focus_points(self, ident: Identification, step: int) -> np.ndarray:
        """(N, 3) what ``step`` is about, for the camera to frame (m): the frames it
        moves between, the common normal's feet, the points of its joints, the ghost
        origin, the pointer to a frame kilometres away (not the frame itself), and
        the reach of the moving frame's axes."""
        _check_step(ident, step)
        out = self._core_points(ident, step)
        size = self._focus_size(out)
        if not self._near(ident, ident.frames[step].origin):
            out = np.concatenate([out, self._far_tip(ident, step, size)[None]])
        length = self._moving_length(ident, size)
        return np.concatenate([out, out[:2] + length, out[:2] - length])

    # -- drawing -------------------------------------------------------------------

    def _add(self, key: str, handle: viser.SceneNodeHandle) -> viser.SceneNodeHandle:
        self._static[key] = handle
        return handle

    def _label(
        self, key: str, text: str, point: np.ndarray, priority: int, reserve: str = ""
    ) -> None:
        self._specs.append(LabelSpec(key, text, np.asarray(point, dtype=float), priority, reserve))

    def _build_static(self, ident: Identification, step: int, scale: SceneScale) -> None:
        group_name = f"{self._root_name}/step"
        if self._alive(self._group, group_name):
            self._group.remove()
        self._static.clear()
        self._specs = []
        self._group = self._scene.add_frame(group_name, show_axes=False)
        sc, n = self._scene, len(ident.axes)
        self.normal_offset, self.shift = 0.0, None

        def name(key: str) -> str:
            return f"{group_name}/{key}"

        focus = self.focus_points(ident, step)[:-4]
        size = self._step_size(ident, step)
        hi = [1] if step == 0 else ([step] if step == n else [step, step + 1])
        # The step's axes, spanning what the step shows (not the whole robot).
        segs_arr = np.array([axis_span(ident.axes[k - 1], focus, size) for k in hi])
        colors_hi = np.array([joint_color(k) for k in hi], np.uint8)
        self._add("axes_hi", add_step_axes(sc, name("axes_hi"), segs_arr, colors_hi, size))
        for k, seg in zip(hi, segs_arr, strict=True):
            self._label(f"axis{k}", f"axis {k} ({ident.axes[k - 1].joint_type})", seg[1], 2)

        # Points and fits of the step's joints.
        for k in hi:
            fit = (ident.fits or (None,) * n)[k - 1]
            if fit is None:
                continue
            color = joint_color(k)
            self._add(
                f"points{k}",
                sc.add_point_cloud(
                    name(f"points{k}"),
                    points=np.asarray(fit.points, dtype=np.float32),
                    colors=np.array(color, np.uint8),
                    point_size=scale.size(POINT_SIZE),
                    point_shape="circle",
                    precision="float32",
                ),
            )
            if fit.axis.joint_type == "R":
                self._add(
                    f"circle{k}",
                    sc.add_spline_catmull_rom(
                        name(f"circle{k}"),
                        points=circle_points(fit.axis.point, fit.axis.direction, fit.radius),
                        closed=True,
                        thickness=scale.size(LINE_THICKNESS),
                        color=color,
                    ),
                )

        # Frames already built, faded; frame i-1 labelled (where the motion starts).
        length = scale.size(FRAME_AXES_LENGTH)
        built = [f for f in ident.frames[: max(step, 1)] if self._near(ident, f.origin)]
        if built:
            poses = [f.pose for f in built]
            self._add("built", add_faded_frames(sc, name("built"), poses, length))
        if step > 0 and self._near(ident, ident.frames[step - 1].origin):
            prev = ident.frames[step - 1]
            self._label("previous", f"frame {step - 1}", prev.origin, 3)
        fs = ident.frames[step]
        if step > 0:
            # Where the motion ends: frame i, faded (the moving frame lands on it).
            goal_length = self._moving_length(ident, size)
            self._add("target", add_faded_frames(sc, name("target"), [fs.pose], goal_length))
            if self._near(ident, fs.origin):
                self._label("target", f"frame {step} (goal)", fs.origin, 3)
        if not self._near(ident, fs.origin):
            self._far_pointer(ident, step, scale, size, name)

        rel = fs.relation
        if fs.feet is not None and all(self._near(ident, f) for f in fs.feet):
            self._add(
                "normal",
                sc.add_line_segments(
                    name("normal"),
                    points=np.array([fs.feet]),
                    colors=np.array(NORMAL_COLOR, np.uint8),
                    thickness=STEP_LINE * size,
                ),
            )
            if rel is not None:
                self._label(
                    "relation",
                    f"common normal: {rel.kind}, {fmt_angle(rel.angle)}, "
                    f"{fmt_length(rel.distance)}",
                    0.5 * (fs.feet[0] + fs.feet[1]),
                    1,
                )
        ghosts = ghosts_for(ident, step)
        radius = length * FRAME_AXES_RADIUS
        if "x sign" in ghosts and fs.x_alternative is not None and self._near(ident, fs.origin):
            tip = fs.origin + self._moving_length(ident, size) * 1.1 * fs.x_alternative
            self._add(
                "ghost_x",
                sc.add_arrows(
                    name("ghost_x"),
                    points=np.array([[fs.origin, tip]]),
                    colors=np.array(GHOST_COLOR, np.uint8),
                    shaft_radius=radius,
                    head_radius=radius * 2.5,
                    head_length=length * 0.25,
                ),
            )
            self._label("ghost_x", "other x sign", tip, 4)
        if rel is not None and rel.kind == "parallel" and fs.feet is not None:
            self._strip(ident, step, fs, size, name)
        ghost = origin_ghost(ident, step)
        if ghost is not None and self._near(ident, ghost.origin):
            foot = fs.feet[0] + (ghost.origin - fs.origin) if fs.feet is not None else ghost.origin
            self._add(
                "ghost_origin",
                sc.add_icosphere(
                    name("ghost_origin"),
                    radius=scale.size(CENTRE_RADIUS) * 1.5,
                    color=GHOST_ORIGIN_COLOR,
                    opacity=0.7,
                    position=ghost.origin,
                ),
            )
            self._add(
                "ghost_normal",
                sc.add_line_segments(
                    name("ghost_normal"),
                    points=np.array([[foot, ghost.origin]]),
                    colors=np.array(GHOST_ORIGIN_COLOR, np.uint8),
                    thickness=STEP_LINE * size,
                ),
            )
            self._label(
                "ghost_origin",
                f"`{ghost.rule}` rule: d{step} = {fmt_length(ghost.d)}",
                ghost.origin,
                4,
            )

    def _strip(self, ident: Identification, step: int, fs, size: float, name) -> None:
        """The translucent strip of common normals between a parallel pair, and the
        movable normal ("where the normal sits")."""
        u = fs.z
        lo, hi = normal_range(ident, step)
        margin = FOCUS_MARGIN * size
        focus = self.focus_points(ident, step)[:-4]
        t = (focus - fs.origin) @ u
        lo, hi = max(lo, t.min() - margin), min(hi, t.max() + margin)
        self._span = (lo, hi)
        a, b = fs.feet
        verts = np.array([a + lo * u, a + hi * u, b + hi * u, b + lo * u], dtype=np.float32)
        self._add(
            "strip",
            self._scene.add_mesh_simple(
                name("strip"),
                vertices=verts,
                faces=np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32),
                color=STRIP_COLOR,
                opacity=STRIP_OPACITY,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            ),
        )
        # On the strip, away from the axes' ends and the origin.
        self._label("strip", "every line here is a common normal", 0.5 * (a + b) + 0.7 * hi * u, 5)
        self._add(
            "normal_sits",
            self._scene.add_line_segments(
                name("normal_sits"),
                points=np.array([[a, b]]),
                colors=np.array(SITS_COLOR, np.uint8),
                thickness=STEP_LINE * size,
                visible=False,
            ),
        )

    def _far_pointer(
        self, ident: Identification, step: int, scale: SceneScale, size: float, name
    ) -> None:
        """Frame i lies kilometres away (a near-parallel pair taken as skew): an arrow
        from the last near frame towards it, labelled with the distance."""
        start = self._far_start(ident, step)
        dist = float(np.linalg.norm(ident.frames[step].origin - start))
        tip = self._far_tip(ident, step, size)
        shaft = STEP_SHAFT * size
        self._add(
            "far",
            self._scene.add_arrows(
                name("far"),
                points=np.array([[start, tip]]),
                colors=np.array((255, 140, 0), np.uint8),
                shaft_radius=shaft,
                head_radius=shaft * 3,
                head_length=shaft * 9,
            ),
        )
        self._label("far", f"frame {step} is {fmt_length(dist)} away this way", tip, 1)

    def _far_start(self, ident: Identification, step: int) -> np.ndarray:
        """Where the pointer to a far frame i starts: frame i-1, or when that is far
        too (the pair before was the skew one), axis i's fitted point."""
        if step > 0 and self._near(ident, ident.frames[step - 1].origin):
            return ident.frames[step - 1].origin
        return ident.axes[max(step, 1) - 1].point

    def _far_tip(self, ident: Identification, step: int, size: float) -> np.ndarray:
        """Tip of the arrow towards a far frame i: :data:`FAR_POINTER` of the step's size."""
        start = self._far_start(ident, step)
        away = ident.frames[step].origin - start
        return start + away / float(np.linalg.norm(away)) * FAR_POINTER * size

    def set_normal_offset(self, ident: Identification, step: int, offset: float) -> NormalShift:
        """Move the parallel pair's normal (and frame i's origin) by ``offset`` (m) along
        the axes: draws it, returns d_i, d_i+1 and the forward-kinematics change.

        Raises:
            ValueError: ``step`` is not a parallel pair.
        """
        shift = shift_normal(ident, step, offset)
        self.normal_offset, self.shift = float(offset), shift
        handle = self._static.get("normal_sits")
        fs = ident.frames[step]
        if isinstance(handle, viser.LineSegmentsHandle) and fs.feet is not None:
            u = fs.z
            handle.points = np.array([[fs.feet[0] + offset * u, fs.feet[1] + offset * u]])
            handle.visible = abs(offset) > 0.0
        return shift

    def show(
        self, ident: Identification, step: int, phase: float, view: CameraView | None = None
    ) -> None:
        """Show ``step`` of the construction of ``ident`` at animation ``phase`` in [0, 4].

        Args:
            ident: The identification.
            step: 0..n.
            phase: Animation phase.
            view: The camera view to lay the labels out for (None: the last one).

        Raises:
            ValueError: ``step`` outside 0..step_count(ident) - 1.
        """
        _check_step(ident, step)
        phase = min(max(float(phase), 0.0), PHASE_MAX)
        self._ensure_root()
        scale = self._scales.get(ident)
        shown = self._shown
        rebuilt = False
        if (
            shown is None
            or shown[0] is not ident
            or shown[1] != step
            or not self._alive(self._group, f"{self._root_name}/step")
        ):
            self._build_static(ident, step, scale)
            self._shown = (ident, step)
            rebuilt = True
        pose = motion_pose(ident, step, phase)
        length = self._moving_length(ident, self._step_size(ident, step))
        self._show_moving(
            ident,
            pose,
            length,
            rebuilt=rebuilt,
            label=lambda: (motion_label(ident, step, phase), motion_label_reserve(ident, step)),
            view=view,
        )

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole construction."""
        self._ensure_root()
        if self._root is not None:  # made by _ensure_root
            self._root.visible = bool(visible)

    def remove(self) -> None:
        """Remove every node of the stepper (a later ``show`` draws it afresh)."""
        super().remove()
        self._group = None
        self.shift = None


__all__ = [
    "MOTIONS",
    "MOTION_SECONDS",
    "PHASE_MAX",
    "STEP_HOLD_SECONDS",
    "ZERO_MOTION",
    "FrameStepper",
    "Ghost",
    "Motion",
    "NormalShift",
    "OriginGhost",
    "Player",
    "StepBlocks",
    "current_motion",
    "ghosts_for",
    "landing_error",
    "motion_fractions",
    "motion_label",
    "motion_pose",
    "motion_sizes",
    "motion_text",
    "normal_range",
    "origin_ghost",
    "recording_row",
    "row_for_step",
    "shift_normal",
    "step_blocks",
    "step_count",
    "step_row_markdown",
    "step_text",
    "widest_motion_text",
]
