"""DH frames from joint axes (paper section III A-E): where each origin and x go.

Frame i (i = 1..n-1) has z on axis i+1; its origin and x come from the pair
(axis i, axis i+1): the intersection and n1 x n2 for meeting axes, the feet of
the common normal for skew axes, a chosen point for parallel axes, the previous
frame for identical axes. Frame 0 is the base, frame n copies frame n-1 at the
last axis point. Each :class:`FrameStep` keeps what was decided and the
alternative the conventions did not take, so the viewer can teach and diagnose.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from dhscope.identify.errors import GeometryError
from dhscope.identify.forms.dh import DHTable, row_between, wrap_angle
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.geometry.lines import (
    LineRelation,
    PluckerLine,
    closest_points,
    intersection_paper,
    relate,
    unit_common_normal,
)

PAPER_SIGN_Y_THRESHOLD = 0.5
"""Paper sign rule: when |(n1 x n2)_y| exceeds this, x gets a positive base-y component."""

CONTINUITY_TIE = 1e-6
"""|x . x_prev| below this: both signs are equally continuous (theta = +-90 deg);
the one giving theta = +90 deg is taken, so that the choice is deterministic."""

NOMINAL_LENGTH_SCALE = 0.1
"""Metres that weigh like one radian when a row is compared with the nominal to
choose a sign: angles decide, the sign of a breaks ties."""


@dataclass(frozen=True)
class FrameStep:
    """How frame ``index`` was placed, and what else it could have been."""

    index: int
    """Frame number, 0..n."""
    pose: np.ndarray
    """(4, 4) world pose at the recording pose: columns x, y, z, origin."""
    relation: LineRelation | None
    """Relation of axes (index, index+1), for frames 1..n-1."""
    rule: str
    """How the origin and x were chosen, in a sentence."""
    free: tuple[str, ...]
    """The choices the geometry left open here: ``x sign``, ``d``, ``x``."""
    x_alternative: np.ndarray | None
    """The x the sign rule did not take (ghost), when the sign was free."""
    origin_alternative: np.ndarray | None
    """For a parallel pair: the origin another placement rule would give."""
    feet: tuple[np.ndarray, np.ndarray] | None
    """Common-normal segment drawn for this pair: its foot on axis ``index`` and
    on axis ``index + 1`` (None for identical axes and the end frames)."""
    snapped: float = 0.0
    """Angle (rad) by which x was replaced with the previous x (the paper's
    ``copy_previous_x``); not 0 means the table no longer follows the axes exactly."""
    snapped_identical: bool = False
    """A nearly (not exactly) identical pair was treated as one line: its measured
    tilt and offset are not in the table (see :func:`build_frames`)."""

    @property
    def origin(self) -> np.ndarray:
        return self.pose[:3, 3]

    @property
    def x(self) -> np.ndarray:
        return self.pose[:3, 0]

    @property
    def z(self) -> np.ndarray:
        return self.pose[:3, 2]


IdenticalRule = Literal["conventions", "snap", "follow"]
"""A pair classified identical (within the tolerances) but not exactly one line.
``snap``: one line, the origin and x kept (the measured tilt and offset are
dropped, and the kinematics with them). ``follow``: the measured lines, through
their common normal (or the parallel rule when parallel but apart): exact.
``conventions``: snap under the paper's ``copy_previous_x``, or when the nominal
rules follow a nominal whose row makes the pair identical (a = 0, alpha = 0 or
180 deg); follow otherwise. Exactly identical pairs (within
:data:`EXACTLY_IDENTICAL_ANGLE` and :data:`MIN_NORMAL_LENGTH`) are one line under
every rule."""

NOMINAL_IDENTICAL = 1e-9
"""A nominal row with |a| (m) and |sin alpha| under this makes its pair identical."""


def _nominal_identical(target: np.ndarray) -> bool:
    return abs(target[0]) < NOMINAL_IDENTICAL and abs(math.sin(target[1])) < NOMINAL_IDENTICAL


def _pose(x: np.ndarray, z: np.ndarray, p: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2], out[:3, 3] = x, np.cross(z, x), z, p
    return out


MIN_NORMAL_LENGTH = 1e-6
"""A parallel pair's common normal shorter than this (m) at the chosen point means
the two lines cross there: the placement falls back to the circle centre."""

EXACTLY_IDENTICAL_ANGLE = 1e-8
"""Axes classified identical and closer in angle than this (rad) are treated as
one line: snapping them moves a point 1 m away by under 0.01 um, and their
common normal (the exact DH choice) would be rounding noise. Above it, the pair
is *nearly* identical: the frame follows the measured axes exactly (common
normal, or the parallel rule when the lines are parallel but apart), unless
``copy_previous_x`` (the paper's snapping) is set."""

MIN_VECTOR = 1e-12
"""Shorter vectors (m, or unitless for directions) have no direction to normalise:
normalising one would turn rounding noise into a random axis."""


def _unit(v: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    if norm < MIN_VECTOR:
        raise GeometryError("degenerate frame: a common normal of zero length")
    return v / norm


def _normal_to(v: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``v`` made normal to unit ``z`` and unit (Gram-Schmidt)."""
    return _unit(v - (v @ z) * z)


def _rotate_about(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues rotation of ``v`` about unit ``axis``."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * (axis @ v) * (1 - c)


BASE_X_ALONG_AXIS = 0.99
"""|cos| of the reference x with axis 1 above which frame 0's x is taken from the
reference y instead (within 8.1 deg, x made normal to z would be ill-conditioned);
either is a valid frame 0 (the same robot), the rule says which was taken."""


def base_frame(
    first: JointAxis, conv: Conventions, reference: np.ndarray | None = None
) -> tuple[np.ndarray, str]:
    """Frame 0: the identity, or computed from axis 1 (z on it, x from a reference).

    Where frame 0 sits along axis 1 and where its x points are free: they follow
    ``reference`` (the nominal's base, under the nominal rules), else the base
    frame (identity).
    """
    if conv.base_frame == "identity":
        return np.eye(4), "frame 0 is the base frame (identity)"
    ref = np.eye(4) if reference is None else reference
    z = first.direction
    line = PluckerLine.through(first.point, z)
    p = line.foot(ref[:3, 3])
    along_x = abs(float(ref[:3, 0] @ z))
    helper, name = (ref[:3, 0], "x") if along_x < BASE_X_ALONG_AXIS else (ref[:3, 1], "y")
    what = "the nominal base" if reference is not None else "the base frame"
    why = (
        ""
        if name == "x"
        else f" (axis 1 is {math.degrees(math.acos(min(1.0, along_x))):.1f} deg from its x)"
    )
    return _pose(_normal_to(helper, z), z, p), (
        f"frame 0: z on axis 1, origin at the foot of {what}'s origin, "
        f"x = its {name} made normal to z{why}"
    )


def _nominal_target(
    nominal: DHTable | None, home: np.ndarray, i: int, jtype: str
) -> np.ndarray | None:
    """Row i (1-based) of the nominal in the recording pose's terms (theta or d + home)."""
    if nominal is None or i > nominal.n:
        return None
    row = nominal.rows[i - 1].as_array().copy()
    row[3 if jtype == "R" else 2] += home[i - 1]
    return row


def _sign_cost(
    prev: np.ndarray, x: np.ndarray, z: np.ndarray, p: np.ndarray, target: np.ndarray
) -> float:
    row = row_between(prev, _pose(x, z, p)).as_array()
    return (
        abs(float(wrap_angle(row[3] - target[3])))
        + abs(float(wrap_angle(row[1] - target[1])))
        + abs(row[0] - target[0]) / NOMINAL_LENGTH_SCALE
    )


def _choose_sign(
    x: np.ndarray,
    prev: np.ndarray,
    z: np.ndarray,
    p: np.ndarray,
    cross: np.ndarray,
    conv: Conventions,
    target: np.ndarray | None,
    parallel: bool,
    home_angle: float,
) -> tuple[np.ndarray, str]:
    """Apply the sign rule to a computed common normal ``x``.

    ``home_angle`` is the previous joint's recording position when it is revolute
    (0 for a prismatic joint).
    """
    x_prev, z_prev = prev[:3, 0], prev[:3, 2]
    rule = conv.sign_rule
    if rule == "nominal" and target is None:
        rule = "continuity"
    if rule == "paper":
        if parallel:
            # The public code takes a parallel pair's normal as computed (towards
            # the next axis): Table II's UR3 theta2 = 0.1516 deg is not snapped.
            return x, "x: from the previous axis towards the next, as computed"
        if abs(x_prev @ x) > 1 - conv.raw_tolerance:
            if conv.copy_previous_x:
                return x_prev.copy(), "x: the previous x (aligned within tolerance)"
            return (x if x_prev @ x > 0 else -x), "x: the sign of the previous x"
        if abs(cross[1]) > PAPER_SIGN_Y_THRESHOLD:
            return (x if x[1] > 0 else -x), "x: the sign with positive base y"
        return x, "x: n_i x n_i+1 as computed"
    if rule == "nominal" and target is not None:
        flip = _sign_cost(prev, -x, z, p, target) < _sign_cost(prev, x, z, p, target)
        return (-x if flip else x), "x: the sign nearest the nominal row"
    # Continuity in the robot's own joint values: compare with the previous x turned
    # by this joint's recording position, so that theta stays within +-90 deg at q = 0.
    x_ref = _rotate_about(x_prev, z_prev, home_angle)
    dot = float(x_ref @ x)
    flip = float(np.cross(x_ref, x) @ z_prev) < 0 if abs(dot) < CONTINUITY_TIE else dot < 0
    return (-x if flip else x), "x: the sign nearest the previous x (theta within 90 deg)"


def build_frames(
    axes: Sequence[JointAxis],
    conv: Conventions,
    *,
    home: np.ndarray | None = None,
    nominal: DHTable | None = None,
    identical_rule: IdenticalRule = "conventions",
) -> list[FrameStep]:
    """Frames 0..n at the recording pose from the n joint axes.

    Args:
        axes: Joint axes 1..n (fitted, or exact from a URDF).
        conv: The conventions.
        home: Joint values at the recording pose (rad, m); needed with a nominal.
        nominal: Nominal table; the ``nominal`` rules follow it.
        identical_rule: What a pair classified identical becomes (see
            :data:`IdenticalRule`).
    """
    n = len(axes)
    home_arr = np.zeros(n) if home is None else np.asarray(home, dtype=float)
    lines = [PluckerLine.through(ax.point, ax.direction) for ax in axes]
    follow_nominal = nominal is not None and conv.sign_rule == "nominal"
    pose0, rule0 = base_frame(
        axes[0], conv, nominal.base if follow_nominal and nominal is not None else None
    )
    steps = [FrameStep(0, pose0, None, rule0, (), None, None, None)]
    strict = conv.orthonormal_frames

    for i in range(1, n):
        prev = steps[-1].pose
        p_prev, z_prev = prev[:3, 3], prev[:3, 2]
        l1, l2 = lines[i - 1], lines[i]
        z = l2.direction
        rel = relate(l1, l2, conv, near=axes[i - 1].point)
        target = _nominal_target(nominal, home_arr, i, axes[i - 1].joint_type)
        cross = np.cross(l1.direction, l2.direction)
        x_alt = origin_alt = feet = None
        kind = rel.kind
        near_identical = kind == "identical" and (
            rel.angle > EXACTLY_IDENTICAL_ANGLE or rel.distance > MIN_NORMAL_LENGTH
        )
        if identical_rule == "conventions":
            snap = conv.copy_previous_x or (
                follow_nominal and target is not None and _nominal_identical(target)
            )
        else:
            snap = identical_rule == "snap"
        if near_identical and not snap:
            # Nearly identical: the measured lines are still two lines. Follow them
            # (DH is exact for any pair), and let the pipeline diagnose the pair.
            if rel.angle > EXACTLY_IDENTICAL_ANGLE:
                kind = "intersecting"
            elif rel.distance > MIN_NORMAL_LENGTH:
                kind = "parallel"

        if kind == "identical":
            p = l2.foot(p_prev) if strict else p_prev.copy()
            why = "identical axes: origin stays"
            if conv.parallel_origin == "nominal" and target is not None:
                # Where the origin sits along the shared line is free too: d follows the nominal.
                p = l2.foot(p_prev + float(target[2]) * z_prev)
                why = "identical axes: origin moved along the axis by the nominal d"
            x = prev[:3, 0].copy()
            why += ", x is the previous x"
            if conv.sign_rule == "nominal" and target is not None:
                x = _rotate_about(x, z_prev, float(target[3]))
                why += ", x turned by the nominal theta"
            if strict:
                x = _normal_to(x, z)
            steps.append(
                FrameStep(
                    i,
                    _pose(x, z, p),
                    rel,
                    why,
                    ("x", "d"),
                    None,
                    None,
                    None,
                    snapped_identical=near_identical,
                )
            )
            continue

        if kind == "parallel":
            anchors = {
                "paper": axes[i - 1].point,
                "previous-origin": p_prev,
            }
            if target is not None:
                anchors["nominal"] = p_prev + float(target[2]) * z_prev
            placement = (
                conv.parallel_origin if conv.parallel_origin in anchors else "previous-origin"
            )
            if placement != "paper":
                # Lines within the parallel tolerance may still cross (at a shallow angle)
                # near the chosen point: no normal there. The pair was judged parallel at
                # the circle centre, where the separation is above tolerance: use it.
                gap = np.linalg.norm(l2.foot(anchors[placement]) - l1.foot(anchors[placement]))
                if gap < MIN_NORMAL_LENGTH:
                    placement = "paper"
            anchor = anchors[placement]
            foot1 = l1.foot(anchor)
            if conv.intersection == "paper":
                # Paper eq. 24-25: the line from c1 normal to n1 towards line 2, met with line 2.
                x = _unit(np.cross(l1.direction, np.cross(axes[i].point - anchor, l1.direction)))
                p = intersection_paper(PluckerLine.through(anchor, x), l2, conv.raw_tolerance)
            else:
                p = l2.foot(anchor)
                x = _normal_to(p - foot1, l1.direction)
            other = "previous-origin" if placement != "previous-origin" else "paper"
            origin_alt = l2.foot(anchors[other])
            feet = (foot1, p)
            why = {
                "paper": "parallel axes: common normal through the previous circle centre",
                "previous-origin": "parallel axes: normal through the previous origin, d = 0",
                "nominal": "parallel axes: common normal where the nominal d puts it",
            }[placement]
            free: tuple[str, ...] = ("d", "x sign")
        else:
            e = unit_common_normal(l1, l2)
            f1, f2 = closest_points(l1, l2)
            if kind == "intersecting" and conv.intersection == "paper" and rel.kind != "identical":
                p = intersection_paper(l1, l2, conv.raw_tolerance)
                feet = (p, p)
            else:
                p = f2
                feet = (f1, f2)
            x = e
            why = (
                "intersecting axes: origin at the intersection, x = n_i x n_i+1"
                if rel.kind == "intersecting"
                else "nearly identical axes, followed as measured: origin at the foot of "
                "their common normal on axis i+1, x = n_i x n_i+1"
                if rel.kind == "identical"
                else "skew axes: origin at the foot of the common normal on axis i+1"
            )
            free = ("x sign",)

        x_signed, sign_why = _choose_sign(
            x,
            prev,
            z,
            p,
            cross,
            conv,
            target,
            kind == "parallel",
            float(home_arr[i - 1]) if axes[i - 1].joint_type == "R" else 0.0,
        )
        if strict:
            x_signed = _normal_to(x_signed, z)
        x_alt = -x_signed
        snapped = math.atan2(float(np.linalg.norm(np.cross(x_signed, x))), abs(float(x_signed @ x)))
        steps.append(
            FrameStep(
                i,
                _pose(x_signed, z, p),
                rel,
                f"{why}; {sign_why}",
                free,
                x_alt,
                origin_alt,
                feet,
                snapped,
            )
        )

    # Frame n: the orientation of frame n-1 (z_n parallel to the last axis) at the
    # last axis point: the foot of the tracked point on the last axis.
    prev = steps[-1].pose
    x, z = prev[:3, 0].copy(), prev[:3, 2].copy()
    last = axes[-1]
    p = last.point.copy()
    why = "frame n: orientation of frame n-1, origin at the last axis point"
    target = _nominal_target(nominal, home_arr, n, last.joint_type)
    if conv.sign_rule == "nominal" and target is not None and (target[3] or target[1]):
        x = _rotate_about(x, z, float(target[3]))
        z = _rotate_about(z, x, float(target[1]))
        why += ", turned by the nominal theta and alpha"
    steps.append(FrameStep(n, _pose(x, z, p), None, why, (), None, None, None))
    return steps


__all__ = [
    "BASE_X_ALONG_AXIS",
    "CONTINUITY_TIE",
    "EXACTLY_IDENTICAL_ANGLE",
    "MIN_NORMAL_LENGTH",
    "MIN_VECTOR",
    "NOMINAL_IDENTICAL",
    "NOMINAL_LENGTH_SCALE",
    "PAPER_SIGN_Y_THRESHOLD",
    "FrameStep",
    "IdenticalRule",
    "base_frame",
    "build_frames",
]
