"""The identification, end to end: recording -> axis fits -> frames -> DH table.

Split in two so that a convention change does not refit: :func:`fit_axes`
depends only on the points and ``conventions.fit_key()`` (and, for a joint too short
for its noise, on whether the conventions refine: such a fit is seeded and flagged
only then, and :func:`identify` refuses a flagged fit under conventions that do not);
:func:`identify_axes` does everything else from the axes (and is what the URDF model
DH uses too).

Long because each warning about a result (every discrete choice, with its margin) is
written beside the step that makes the choice.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

import numpy as np

from dhscope.identify import forked
from dhscope.identify.blas import single_blas_thread
from dhscope.identify.calibrate.known_joints import (
    calibrate_known_joints,
    distrust,
    known_joint_samples,
)
from dhscope.identify.calibrate.refinement import refine_chain, refinement_start
from dhscope.identify.calibrate.solver import sum_of_squares
from dhscope.identify.calibrate.uncertainty import axis_direction_std
from dhscope.identify.calibrate.validation import (
    VALIDATION_FOLDS,
    GeometricRefit,
    combine_folds,
    score_folds,
)
from dhscope.identify.errors import GeometryError, InputError
from dhscope.identify.forms.dh import DHTable, table_difference, table_from_frames
from dhscope.identify.forms.kinematics import end_pose, fk_deviation, frame_poses
from dhscope.identify.geometry.axis_signs import reference_axes_of_poses, sign_is_unsettled
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.fits import (
    AxisFit,
    JointAxis,
    ShortArcError,
    fit_circle,
    fit_messages,
)
from dhscope.identify.geometry.frames import (
    EXACTLY_IDENTICAL_ANGLE,
    MIN_NORMAL_LENGTH,
    FrameStep,
    build_frames,
)
from dhscope.identify.geometry.joint_fit import (
    NOMINAL_NAMES,
    fit_joint,
    flag_blocker,
    seed_directions,
    short_arc_refusal,
)
from dhscope.identify.geometry.lines import margin_notes
from dhscope.identify.geometry.tracked_point import locate_tracked_point, pose_hints
from dhscope.identify.identification import Identification, NominalComparison
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.value_bounds import (
    check_home,
    check_tracked_offset,
    recording_size_warning,
)

FEW_SAMPLES = 10
"""A circle needs 3 points and passes through them exactly: under this many samples
the residuals cannot reveal a bad recording: warn."""

SHORT_ARC = math.radians(20.0)
"""Arcs shorter than this give poorly determined centres: warn (the paper
recommends a third of the joint's range)."""

LARGE_RESIDUAL = 1e-3
"""RMS residuals above this (m) suggest the wrong joint, a loose part or outliers."""

POOR_FLATNESS = 100.0
"""Arcs whose width is under 100 x their out-of-plane scatter leave the axis
direction uncertain to ~1/100 rad (0.6 deg): warn. (Refused under
:data:`identify.fits.MIN_FLATNESS`.)"""

NEAR_PARALLEL_WARN = math.radians(5.0)
"""A pair classified skew under this angle has its common normal far out and a
d that swings with the slightest tilt: warn."""

PARALLEL_FIT_SAMPLES = 200_000
"""Recordings with more samples than this (all joints) are fitted on a thread pool;
below it, starting threads costs more than it saves."""

SNAP_WARN = math.radians(0.01)
"""The paper's copy of the previous x snaps anything within 2.56 deg; above this
angle the snap changes the kinematics measurably (0.2 mm at 1 m): warn."""

IDENTITY_BASE_ANGLE_WARN = math.radians(0.5)
"""The ``identity`` base (the paper's) assumes axis 1 is the base z: tilted by more
than this (rad) the table is off by the tilt times the reach: warn."""

IDENTITY_BASE_DISTANCE_WARN = 1e-3
"""... and that axis 1 passes through the base origin: further than this (m), the
whole table is off by about that distance: warn."""

UNIT_SLIP_ANGLE = 2 * math.pi * math.pi / 180
"""Revolute initial positions all under this (rad, i.e. all under 6.28 "degrees")
with some non-zero look like radians typed where degrees were asked: warn."""

SNAP_COST_WARN = 1e-6
"""Snapping a nearly identical pair onto one line that would move the end by more
than this (m) is worth a sentence: a noise-free recording identifies to 1e-6 m."""

EQ21_OFF_AXIS_RATIO = 2.0
"""Eq. 21's point on axes that miss by d lies on one of them but 1.4 d off the
other (median over random pairs), tens or hundreds of d when the base origin is
near the pair's plane (n2 . k1 small); the closest points are d apart. Beyond
this many times d, warn..."""

EQ21_OFF_AXIS_WARN = 0.01e-3
"""... when that is also more than this (m): below it the frame is on the axis for
any use."""

SNAP_PROBE = 0.1
"""Metres off frame n's origin (along its x, then its y) where the cost of
snapping a nearly identical pair is also measured: a tilt about the last axis
does not move points on it."""

FK_SAMPLES = 1000
"""Random configurations for the forward-kinematics comparison with the nominal."""

FK_SEED = 0
"""Seed for those configurations, so that reports are reproducible."""

VALIDATION_PARTS = 2
"""The held-out validation's folds are scored in this many parts (alternate folds),
each forked beside the refinement where a fork is safe (:mod:`identify.forked`): with
the refinement that makes three processes on two cores, against the validation's one
part measured as long as the refinement and half again (0.35-0.4 s against 0.27 s at
7 x 200k). In place (the viewer) the parts run one after the other: the same result."""


def apply_tracked_offsets(
    recording: Recording, offsets: Mapping[int, np.ndarray] | None
) -> list[np.ndarray]:
    """Points per joint, with ``offsets[j]`` (1-based joint, m, base frame) subtracted."""
    pts = [jr.points for jr in recording.joints]
    for j, off in (offsets or {}).items():
        if not 1 <= j <= len(pts):
            raise InputError(
                f"tracked offset for joint {j}, but the recording has {len(pts)} joints",
                "--tracked-offset",
            )
        check_tracked_offset(j, off, "--tracked-offset")
        pts[j - 1] = pts[j - 1] - np.asarray(off, dtype=float)
    return pts


@single_blas_thread()
def fit_axes(
    recording: Recording,
    joint_types: str,
    conv: Conventions,
    tracked_offsets: Mapping[int, np.ndarray] | None = None,
    *,
    reference: Sequence[JointAxis] | None = None,
    nominal_names: str = NOMINAL_NAMES,
) -> tuple[AxisFit, ...]:
    """Fit every joint's recording (circles for R, lines for P).

    A revolute joint whose arc is too short for its noise is seeded from ``reference``
    (the nominal's or URDF's axes at the recording pose, in its own base frame) placed
    on the other joints' fitted axes, and flagged (:mod:`identify.geometry.joint_fit`),
    when the conventions refine the whole chain; otherwise it is refused, saying what
    would allow the flagged answer (``nominal_names``: the front door's words for what
    gives a nominal).
    """
    if len(joint_types) != recording.n_joints:
        raise InputError(
            f"{len(joint_types)} joint types ({joint_types}) for {recording.n_joints} recordings",
            "--joint-types",
        )
    pts = apply_tracked_offsets(recording, tracked_offsets)
    jobs = list(zip(pts, joint_types, recording.joints, strict=True))

    def fit(
        job: tuple[np.ndarray, str, JointRecording], seed: np.ndarray | None = None
    ) -> AxisFit | ShortArcError:
        p, jt, jr = job
        try:
            return fit_joint(
                p,
                "P" if jt == "P" else "R",  # as fit_joint reads it; the table checks the letters
                conv.circle_fit,
                conv.direction_rule,
                jr.source,
                # The paper's rules reproduce its code: every sample, positions only.
                robust=conv.direction_rule == "robust",
                joint_values=jr.joint_values,
                orientations=jr.orientations if conv.direction_rule == "robust" else None,
                seed=seed,
            )
        except ShortArcError as exc:
            return exc

    if sum(len(p) for p in pts) < PARALLEL_FIT_SAMPLES:
        found = list(map(fit, jobs))
    else:
        # numpy releases the GIL in the chunked passes: joints fit side by side on every core.
        with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
            found = list(pool.map(fit, jobs))
    refused = [j for j, f in enumerate(found) if isinstance(f, ShortArcError)]
    if refused:
        first = found[refused[0]]
        assert isinstance(first, ShortArcError)
        why = flag_blocker(conv, reference is not None, nominal_names)
        if why or reference is None or len(reference) != len(found):
            raise short_arc_refusal(first, why)
        fitted = {
            j: f.axis
            for j, f in enumerate(found)
            if isinstance(f, AxisFit) and not sign_is_unsettled(f)
        }
        seeds = seed_directions(reference, fitted, refused, first.source or "")
        for j in refused:
            found[j] = fit(jobs[j], seeds[j])
    fits = tuple(f for f in found if isinstance(f, AxisFit))
    assert len(fits) == len(found)
    for f, jt, jr in zip(fits, joint_types, recording.joints, strict=True):
        if jt == "P":
            _refuse_arc_as_line(f, jr.source)
    return fits


ARC_OFF_LINE_RATIO = 0.02
"""A prismatic joint's points more than this fraction of their travel (RMS) off their
line may be an arc: a real prismatic recording sits ~6e-4 of its travel off it (the
paper's COBRA joint 3: 0.12 mm over 200 mm), the UR3's arcs read as lines 0.09-0.16."""

ARC_GAIN = 0.25
"""...and is one when a circle fits it this much better (RMS) than the line: noise
alone (a short, noisy prismatic sweep) fits a circle no better than a line."""


def _refuse_arc_as_line(line: AxisFit, source: str) -> None:
    """Refuse a "prismatic" joint whose points trace an arc (a revolute joint typed P):
    the mirror of the circle fit's "points lie on a line" refusal, and what keeps a
    chain of such lines (``--joint-types PPPPPP`` on an arm) out of a refinement that
    has nothing to converge to."""
    if not line.rms_radial > ARC_OFF_LINE_RATIO * line.span:
        return
    try:
        circle = fit_circle(line.points)
    except GeometryError:
        return  # no plane, no arc: a noisy line
    if circle.rms_radial < ARC_GAIN * line.rms_radial:
        raise GeometryError(
            f"points lie on an arc (radius {circle.radius * 1e3:.0f} mm, "
            f"{circle.rms_radial * 1e3:.2g} mm RMS off it), not a line "
            f"({line.rms_radial * 1e3:.0f} mm RMS off the best one): is this joint "
            "revolute, not prismatic? (--joint-types)",
            source,
        )


def _random_configurations(table: DHTable, count: int) -> np.ndarray:
    rng = np.random.default_rng(FK_SEED)
    lo = np.array([-math.pi if t == "R" else -0.1 for t in table.joint_types])
    return rng.uniform(lo, -lo, size=(count, table.n))


def compare_with_nominal(table: DHTable, nominal: DHTable) -> NominalComparison:
    """Parameter differences and forward-kinematics deviation over random joint values."""
    if nominal.n != table.n or nominal.joint_types != table.joint_types:
        raise InputError(
            f"nominal has joints {nominal.joint_types}, the identification {table.joint_types}",
            "--nominal",
        )
    q = _random_configurations(table, FK_SAMPLES)
    dev = fk_deviation(table, nominal, q)
    return NominalComparison(
        nominal=nominal,
        difference=table_difference(table, nominal),
        fk_rms=float(np.sqrt((dev * dev).mean())),
        fk_max=float(dev.max()),
        samples=len(q),
    )


def flagged_warning(joint: int, fit: AxisFit, axis_std: Sequence[float] | None = None) -> str:
    """The warning of a flagged joint (1-based ``joint``): what the geometric step could
    not do, where its axis came from, and (``axis_std``: every joint's axis direction
    std, rad, once refined) how little is known of it."""
    why = fit.flagged.split(";")[0]
    known = ""
    if axis_std is not None:
        others = [s for k, s in enumerate(axis_std, start=1) if k != joint]
        known = f"; its axis direction std is {math.degrees(axis_std[joint - 1]):.3f} deg" + (
            f" (the other joints' at most {math.degrees(max(others)):.3f} deg)" if others else ""
        )
    rows = f"rows {joint - 1} and {joint} are" if joint > 1 else "row 1 is"
    return (
        f"joint {joint} FLAGGED: {why} on its {math.degrees(fit.span):.1f} deg arc: the "
        "geometric step cannot fit it alone, so its axis was seeded from the nominal placed "
        f"on the other joints' axes and is fitted by the whole-chain refinement only{known}; "
        f"{rows} as good as their std says (sweep it further for a measured answer)"
    )


def _warnings(
    fits: Sequence[AxisFit] | None,
    frames: Sequence[FrameStep],
    conv: Conventions,
    axes: Sequence[JointAxis],
) -> list[str]:
    out: list[str] = []
    for j, fit in enumerate(fits or (), start=1):
        if fit.samples < FEW_SAMPLES:
            out.append(
                f"joint {j}: only {fit.samples} samples: the fit has little or no redundancy "
                "(its residuals say nothing)"
            )
        if fit.flagged:
            out.append(flagged_warning(j, fit))
            continue
        if fit.axis.joint_type == "R" and fit.span < SHORT_ARC:
            out.append(
                f"joint {j}: short arc ({math.degrees(fit.span):.1f} deg): centre poorly determined"
            )
        if fit.axis.joint_type == "R" and fit.flatness < POOR_FLATNESS:
            out.append(
                f"joint {j}: arc plane poorly determined (width only {fit.flatness:.0f} x the "
                "out-of-plane scatter): the axis direction may be off by degrees"
            )
        if fit.axis.joint_type == "P" and fit.rms_radial > LARGE_RESIDUAL:
            # A line fit has no plane: its one residual is the distance from the line.
            out.append(
                f"joint {j}: large residuals ({fit.rms_radial * 1e3:.2f} mm RMS from the line)"
            )
        elif fit.axis.joint_type == "R" and (
            fit.rms_radial > LARGE_RESIDUAL or fit.rms_plane > LARGE_RESIDUAL
        ):
            out.append(
                f"joint {j}: large residuals (radial {fit.rms_radial * 1e3:.2f} mm, "
                f"plane {fit.rms_plane * 1e3:.2f} mm)"
            )
    for step in frames:
        if step.snapped > SNAP_WARN:
            cause = (
                "the paper's copy of the previous x (copy_previous_x)"
                if conv.copy_previous_x
                else "the sign rule's x made normal to z (orthonormal frames)"
                if conv.orthonormal_frames
                else "the sign rule"
            )
            out.append(
                f"frame {step.index}: x moved {math.degrees(step.snapped):.3f} deg from the "
                f"common normal by {cause}: the table no longer follows the measured axes exactly"
            )
        rel = step.relation
        if rel is None:
            continue
        pair = f"axes {step.index}-{step.index + 1}"
        if rel.kind == "intersecting" and conv.intersection == "paper":
            # Eq. 21's point is on one of the two axes (p x n2 = k2 exactly; on axis i
            # in the branch for an origin near the pair's plane): it is off the other by
            # at least the pair's distance (the closest points), often by several times.
            offs = []
            for k in (step.index - 1, step.index):
                off = step.origin - axes[k].point
                offs.append(
                    float(np.linalg.norm(off - (off @ axes[k].direction) * axes[k].direction))
                )
            which = int(np.argmax(offs))
            off = offs[which]
            if off > EQ21_OFF_AXIS_WARN and off > EQ21_OFF_AXIS_RATIO * rel.distance:
                out.append(
                    f"frame {step.index}: the paper's intersection point (eq. 21) is "
                    f"{off * 1e3:.3f} mm off axis {step.index + which} where the axes miss by "
                    f"only {rel.distance * 1e3:.3f} mm: --intersection foot takes their "
                    "closest point"
                )
        if rel.kind == "skew" and rel.angle < NEAR_PARALLEL_WARN:
            out.append(
                f"{pair}: nearly parallel ({math.degrees(rel.angle):.3f} deg) but classified skew: "
                f"d{step.index} is ill-determined (common normal far away)"
            )
        elif rel.kind == "parallel":
            out.append(
                f"{pair}: parallel: d{step.index} is not determined by the geometry "
                f"(set by the parallel-origin rule)"
            )
    return out


def _identity_base_miss(axes: Sequence[JointAxis], conv: Conventions) -> tuple[float, float] | None:
    """Under the identity base, axis 1's angle from the base z (rad) and distance from
    the base origin (m) when either is over its warning; None otherwise."""
    if conv.base_frame != "identity":
        return None
    first = axes[0]
    n = first.direction / np.linalg.norm(first.direction)
    angle = math.acos(max(-1.0, min(1.0, float(n[2]))))
    distance = float(np.linalg.norm(np.cross(first.point, n)))
    if angle <= IDENTITY_BASE_ANGLE_WARN and distance <= IDENTITY_BASE_DISTANCE_WARN:
        return None
    return angle, distance


def _base_warnings(axes: Sequence[JointAxis], conv: Conventions) -> list[str]:
    """The identity base assumes axis 1 is the base z through the origin: say how far it is."""
    miss = _identity_base_miss(axes, conv)
    if miss is None:
        return []
    angle, distance = miss
    return [
        f"frame 0 is the base frame (identity base, paper rule), but axis 1 is "
        f"{math.degrees(angle):.2f} deg from the base z and passes {distance * 1e3:.1f} mm "
        "from the base origin: the table can be that far off the measured robot; "
        "use --base-frame computed"
    ]


def _identical_warnings(
    axes: Sequence[JointAxis],
    conv: Conventions,
    frames: Sequence[FrameStep],
    table: DHTable,
    home: np.ndarray,
    nominal: DHTable | None,
) -> list[str]:
    """Nearly identical pairs: what treating them as one line does, or would do.

    The other choice is built too (every such pair snapped if none was, else every
    one followed), so the warning can say what it costs: the largest distance of
    frame n's origin and of points :data:`SNAP_PROBE` off it, over random joint values.
    """
    near = [
        f
        for f in frames
        if f.relation is not None
        and f.relation.kind == "identical"
        and (f.relation.angle > EXACTLY_IDENTICAL_ANGLE or f.relation.distance > MIN_NORMAL_LENGTH)
    ]
    if not near:
        return []
    snapped = any(f.snapped_identical for f in near)
    other = build_frames(
        axes, conv, home=home, nominal=nominal, identical_rule="follow" if snapped else "snap"
    )
    other_table = table_from_frames([f.pose for f in other], table.joint_types, home)
    q = _random_configurations(table, FK_SAMPLES)
    # The two frames n may differ by a turn about the last axis (a DH choice, not the
    # robot): compare points fixed to the end, placed where they coincide at home.
    fixed = np.linalg.inv(end_pose(other_table, home)) @ end_pose(table, home)
    probes = np.array([[0, 0, 0, 1], [SNAP_PROBE, 0, 0, 1], [0, SNAP_PROBE, 0, 1]]).T
    here = end_pose(table, q) @ probes
    there = end_pose(other_table, q) @ fixed @ probes
    cost = float(np.linalg.norm((here - there)[:, :3], axis=1).max())
    out = []
    for f in near:
        rel = f.relation
        assert rel is not None
        pair = f"axes {f.index}-{f.index + 1}"
        apart = f"{math.degrees(rel.angle):.3f} deg and {rel.distance * 1e3:.3f} mm apart"
        if f.snapped_identical:
            why = "paper rule, copy_previous_x" if conv.copy_previous_x else "as the nominal has"
            out.append(
                f"{pair}: nearly identical ({apart}), snapped onto one line ({why}): the end "
                f"moves up to {cost * 1e3:.3f} mm from the measured robot; --sign-rule "
                "continuity (without --copy-previous-x) follows the measured axes"
            )
        elif cost > SNAP_COST_WARN:
            out.append(
                f"{pair}: nearly identical ({apart}): followed as measured, so theta and a "
                f"carry the tilt; snapping them onto one line would move the end up to "
                f"{cost * 1e3:.3f} mm"
            )
    return out


def _home_warnings(home: np.ndarray | None, joint_types: str) -> list[str]:
    """Initial positions not given, or looking like radians typed as degrees."""
    if home is None:
        return [
            "initial joint positions not given: taken as 0 for every joint, so theta (R) "
            "and d (P) are measured from the recording pose (give --home, in degrees and metres)"
        ]
    revolute = np.array([h for h, t in zip(home, joint_types, strict=True) if t == "R"])
    if revolute.size and np.any(revolute) and np.all(np.abs(revolute) < UNIT_SLIP_ANGLE):
        typed = ", ".join(f"{math.degrees(h):g}" for h in revolute)
        return [
            f"initial positions of the revolute joints are all under 6.28 deg ({typed} deg): "
            "radians typed where degrees are asked? (--home is in degrees)"
        ]
    return []


def place_prismatic_axes(axes: Sequence[JointAxis], conv: Conventions) -> list[JointAxis]:
    """Move prismatic axes through the next axis's point, if the conventions say so.

    Done from the last joint backwards, so that a prismatic joint followed by
    another one lands on where that one was placed. The last joint keeps its
    measured line (there is no next axis).
    """
    placed = list(axes)
    if conv.prismatic_axis == "measured":
        return placed
    for i in range(len(placed) - 2, -1, -1):
        if placed[i].joint_type == "P":
            placed[i] = JointAxis("P", placed[i + 1].point.copy(), placed[i].direction)
    return placed


@single_blas_thread()
def identify_axes(
    axes: Sequence[JointAxis],
    conv: Conventions,
    *,
    home: np.ndarray | None = None,
    nominal: DHTable | None = None,
    fits: Sequence[AxisFit] | None = None,
    notes: Sequence[str] = (),
    extra_warnings: Sequence[str] = (),
) -> Identification:
    """Frames, DH table, warnings and nominal comparison from joint axes.

    ``home`` None means the initial positions were not given (0 is used, and said);
    ``extra_warnings`` are the caller's (e.g. about the recording), listed last.
    """
    if len(axes) < 1:
        raise InputError("no joints to identify")
    joint_types = "".join(ax.joint_type for ax in axes)
    home_arr = np.zeros(len(axes)) if home is None else np.asarray(home, dtype=float)
    if home is not None and home_arr.shape != (len(axes),):
        raise InputError(
            f"{home_arr.size} initial joint positions for {len(axes)} joints", "--home"
        )
    axes = place_prismatic_axes(axes, conv)
    frames = build_frames(axes, conv, home=home_arr, nominal=nominal)
    table = table_from_frames([f.pose for f in frames], joint_types, home_arr)
    comparison = compare_with_nominal(table, nominal) if nominal is not None else None
    return Identification(
        axes=tuple(axes),
        fits=tuple(fits) if fits is not None else None,
        frames=tuple(frames),
        table=table,
        conventions=conv,
        home=home_arr,
        warnings=tuple(
            [
                *fit_messages(fits)[1],
                *_warnings(fits, frames, conv, axes),
                *_base_warnings(axes, conv),
                *_identical_warnings(axes, conv, frames, table, home_arr, nominal),
                *_home_warnings(home, table.joint_types),
                *extra_warnings,
            ]
        ),
        comparison=comparison,
        notes=(
            *notes,
            *fit_messages(fits)[0],
            *(n for f in frames if f.relation for n in margin_notes(f.relation, conv, f.index)),
        ),
    )


@single_blas_thread()
def identify(
    recording: Recording,
    joint_types: str,
    conv: Conventions,
    *,
    home: np.ndarray | None = None,
    nominal: DHTable | None = None,
    tracked_offsets: Mapping[int, np.ndarray] | None = None,
    fits: Sequence[AxisFit] | None = None,
) -> Identification:
    """The whole identification of a recording.

    Args:
        recording: One recording per joint.
        joint_types: ``R``/``P`` per joint.
        conv: Conventions (see :func:`identify.conventions.resolve_conventions`).
        home: Joint values during the recording (rad for R, m for P).
        nominal: Nominal table to follow and compare with.
        tracked_offsets: Per joint (1-based), offset (m, base frame) to subtract
            from its points (the tracked point is not on the flange).
        fits: Fits already made with the same ``conv.fit_key()`` (skip refitting).
    """
    if home is not None:
        check_home(home, joint_types, "--home")
    if fits is None:
        reference = None
        if nominal is not None and nominal.n == len(joint_types):
            q = np.zeros(nominal.n) if home is None else np.asarray(home, dtype=float)
            reference = reference_axes_of_poses(frame_poses(nominal, q), nominal.joint_types)
        fits = fit_axes(recording, joint_types, conv, tracked_offsets, reference=reference)
    flagged = [j for j, f in enumerate(fits) if f.flagged]
    if flagged:
        # Fits made under other conventions (a viewer's cache keyed by the fit choices)
        # are flagged only while these conventions refine.
        why = flag_blocker(conv, True)
        if why:
            j = flagged[0]
            raise short_arc_refusal(GeometryError(fits[j].flagged, recording.joints[j].source), why)
    notes = [n for n in (recording.unit_note, *recording.notes) if n]
    # The joints that tracked another point (an offset) do not meet the shared point.
    skip = sorted(j - 1 for j in (tracked_offsets or {}) if 1 <= j <= len(fits))
    choice = locate_tracked_point(fits, skip, lambda: pose_hints(recording, fits, home))
    ident = identify_axes(
        [f.axis for f in fits],
        conv,
        home=home,
        nominal=nominal,
        fits=fits,
        notes=[*notes, *choice.notes()],
        extra_warnings=[
            *choice.warnings(),
            *_offset_warnings(recording, tracked_offsets),
            *_size_warnings(recording),
        ],
    )
    ident = replace(ident, tracked_point_choice=choice)
    if not conv.refine:
        return ident
    refined = refine_identification(ident, tracked_offsets)
    outcome = _flagged_outcome(refined, flagged, recording) if flagged else refined
    return calibrate_with_joint_values(outcome, recording, tracked_offsets)


def _flagged_outcome(
    ident: Identification, flagged: Sequence[int], recording: Recording
) -> Identification:
    """A refined identification with flagged joints, or their refusal when the
    refinement did not run (or did not converge): a seeded axis is no answer alone."""
    ref = ident.refinement
    fits = ident.fits or ()
    j = flagged[0]
    if ref is None or not ref.converged:
        why = (
            "the whole-chain refinement that could answer with the joint flagged did not run"
            if ref is None
            else f"the whole-chain refinement did not converge in {ref.iterations} iterations"
        )
        skipped = [w for w in ident.warnings if w.startswith("refinement skipped")]
        raise short_arc_refusal(
            GeometryError(fits[j].flagged, recording.joints[j].source),
            why + (f" ({skipped[0]})" if skipped else ""),
        )
    axis_std = axis_direction_std(
        ref.solution, ident.table.joint_types, ref.uncertainty.noise, ref.uncertainty.covariance
    )
    said = {
        flagged_warning(k + 1, fits[k]): flagged_warning(k + 1, fits[k], axis_std.tolist())
        for k in flagged
    }
    warnings = tuple(said.get(w, w) for w in ident.warnings)
    notes = ident.notes
    if ident.validation is None:
        joints = ", ".join(str(k + 1) for k in flagged)
        notes = (
            *notes,
            f"held-out validation not run: joint(s) {joints} have no geometric fit to "
            "compare the refined chain with (the refinement is the only answer)",
        )
    return replace(ident, notes=notes, warnings=warnings)


@single_blas_thread()
def calibrate_with_joint_values(
    ident: Identification,
    recording: Recording,
    tracked_offsets: Mapping[int, np.ndarray] | None = None,
) -> Identification:
    """The identification calibrated with every sample's joint values, when the
    recording has them (a take split by its joint log), from its table as the start
    (identify.calibrate.known_joints); else as it is.

    The joint values are not used, with a warning saying why, when tracked offsets
    were given (the samples are then of several points), or when the fit leaves the
    samples further off than the sweeps' noise allows (known_joints.TRUST_FACTOR).
    """
    if ident.fits is None:
        return ident
    samples = known_joint_samples(recording, tuple(f.outliers for f in ident.fits))
    if samples is None or _identity_base_miss(ident.axes, ident.conventions) is not None:
        return ident
    if tracked_offsets:
        return replace(
            ident,
            warnings=(
                *ident.warnings,
                "joint values not used: with tracked offsets the samples are of several "
                "points (the sweep geometry is kept)",
            ),
        )
    ref = ident.refinement
    if ref is not None:
        state, layout, noise = ref.solution.state, ref.solution.layout, ref.uncertainty.noise
    else:
        choice = ident.tracked_point_choice
        start = refinement_start(
            ident.table,
            ident.frames,
            ident.fits,
            ident.home,
            base_held=ident.conventions.base_frame == "identity",
            start_point=choice.point if choice is not None else None,
        )
        state, layout = start.state, start.layout
        ssr = sum_of_squares(state, layout, start.problem)
        noise = math.sqrt(ssr / max(2 * start.problem.samples, 1))
    try:
        cal = calibrate_known_joints(
            samples, state, layout, ident.table.joint_types, ident.home, sweep_noise=noise
        )
    except (np.linalg.LinAlgError, ValueError) as exc:
        return replace(ident, warnings=(*ident.warnings, f"joint values not used: {exc}"))
    refused = distrust(cal)
    if refused is not None:
        return replace(ident, warnings=(*ident.warnings, refused))
    return _with_table(
        ident,
        cal.table,
        known_joints=cal,
        warnings=(*ident.warnings, *(f"known joint values: {w}" for w in cal.warnings)),
    )


@single_blas_thread()
def _with_table(ident: Identification, table: DHTable, **changes: Any) -> Identification:
    """The identification with ``table`` in place of its own: the frames posed by it and
    the comparison with the nominal redone (a refinement or a calibration replaces the
    geometric table), with ``changes`` to its other fields."""
    poses = frame_poses(table, ident.home)
    nominal = ident.comparison.nominal if ident.comparison is not None else None
    return replace(
        ident,
        table=table,
        frames=tuple(replace(f, pose=p) for f, p in zip(ident.frames, poses, strict=True)),
        comparison=compare_with_nominal(table, nominal) if nominal is not None else None,
        **changes,
    )


@single_blas_thread()
def refine_identification(
    ident: Identification, tracked_offsets: Mapping[int, np.ndarray] | None = None
) -> Identification:
    """The identification with its table and frames refined on every sample.

    A refinement that is undefined (a tracked point on a revolute axis) leaves the
    geometric identification as it is, with a warning saying why.
    """
    if ident.fits is None:
        return ident
    conv = ident.conventions
    miss = _identity_base_miss(ident.axes, conv)
    if miss is not None:
        # The refinement holds frame 0 (the gauge): joint 1 would turn about the base z,
        # not about its measured axis, and no chain of that shape fits the samples.
        return replace(
            ident,
            warnings=(
                *ident.warnings,
                f"refinement skipped: the identity base holds frame 0 on the base z through "
                f"the origin, {math.degrees(miss[0]):.2f} deg and {miss[1] * 1e3:.1f} mm from "
                "axis 1, so no refined chain turns joint 1 about its measured axis; "
                "--base-frame computed refines it",
            ),
        )
    base_held = conv.base_frame == "identity"
    start_point = ident.tracked_point_choice.point if ident.tracked_point_choice else None
    # The held-out validation needs nothing of the refinement: its folds run beside it,
    # in two halves on the other core where a fork is safe (see identify.forked).
    refit = _geometric_refit(ident)
    parts = [
        forked.start(
            score_folds,
            ident.fits,
            ident.home,
            refit,
            range(half, VALIDATION_FOLDS, VALIDATION_PARTS),
            base_held=base_held,
            own=sorted(tracked_offsets or {}),
            loss=conv.robust_loss,
            start_point=start_point,
        )
        for half in range(VALIDATION_PARTS)
    ]
    try:
        ref = refine_chain(
            ident.table,
            ident.frames,
            ident.fits,
            ident.home,
            base_held=base_held,
            tracked_offsets=tracked_offsets,
            loss=conv.robust_loss,
            start_point=start_point,
        )
    except BaseException as exc:
        for part in parts:  # their result is not wanted: stop the children now
            part.cancel()
        if not isinstance(exc, (GeometryError, np.linalg.LinAlgError)):
            raise
        return replace(ident, warnings=(*ident.warnings, f"refinement skipped: {exc}"))
    validation = combine_folds([part.result() for part in parts], VALIDATION_FOLDS)
    notes = ident.notes if validation is None else (*ident.notes, validation.reason)
    if validation is not None and validation.chosen == "geometric":
        return replace(ident, notes=notes, validation=validation)
    return _with_table(
        ident,
        ref.table,
        refinement=ref,
        warnings=(*ident.warnings, *ref.warnings),
        notes=notes,
        validation=validation,
    )


def _size_warnings(recording: Recording) -> list[str]:
    """A recording no arm could make (a unit declared wrong): one warning."""
    warning = recording_size_warning([jr.points for jr in recording.joints])
    return [warning] if warning else []


def _geometric_refit(ident: Identification) -> GeometricRefit:
    """The geometric identification of ``ident`` on other samples (the validation's
    folds): the same conventions, pose and nominal; the samples' offsets already off."""
    conv = ident.conventions
    fits = ident.fits or ()
    nominal = ident.comparison.nominal if ident.comparison is not None else None

    def refit(
        points: Sequence[np.ndarray],
    ) -> tuple[DHTable, Sequence[FrameStep], Sequence[AxisFit]]:
        if any(f.flagged for f in fits):
            # A seeded joint has no geometric fit: there is no geometric model to score.
            raise GeometryError("a flagged joint has no geometric fit")
        new = tuple(
            fit_joint(
                p,
                f.axis.joint_type,
                conv.circle_fit,
                conv.direction_rule,
                robust=conv.direction_rule == "robust",
            )
            for p, f in zip(points, fits, strict=True)
        )
        # Each fold's axes point as the full recording's do (a direction rule decided
        # on fewer samples may flip one): the same table written the same way.
        new = tuple(
            replace(g, axis=replace(g.axis, direction=-g.axis.direction))
            if float(g.axis.direction @ f.axis.direction) < 0
            else g
            for g, f in zip(new, fits, strict=True)
        )
        fold = identify_axes(
            [g.axis for g in new], conv, home=ident.home, nominal=nominal, fits=new
        )
        return fold.table, fold.frames, new

    return refit


def _offset_warnings(recording: Recording, offsets: Mapping[int, np.ndarray] | None) -> list[str]:
    """A tracked offset longer than the whole recording is spread looks like mm typed as m."""
    if not offsets:
        return []
    every = np.concatenate([jr.points for jr in recording.joints])
    extent = float(np.linalg.norm(np.ptp(every, axis=0)))
    return [
        f"joint {j}: tracked offset {np.linalg.norm(off) * 1e3:.0f} mm is longer than the "
        f"whole recording spans ({extent * 1e3:.0f} mm): millimetres typed where metres "
        "are asked? (--tracked-offset is in metres)"
        for j, off in sorted(offsets.items())
        if float(np.linalg.norm(off)) > extent
    ]


__all__ = [
    "FK_SAMPLES",
    "LARGE_RESIDUAL",
    "NEAR_PARALLEL_WARN",
    "SHORT_ARC",
    "Identification",
    "NominalComparison",
    "apply_tracked_offsets",
    "calibrate_with_joint_values",
    "compare_with_nominal",
    "fit_axes",
    "flagged_warning",
    "identify",
    "identify_axes",
    "place_prismatic_axes",
    "refine_identification",
]
