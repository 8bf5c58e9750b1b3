"""The conventions: every choice the geometry leaves free, defined once.

The CLI, the viewer and the tests all build a :class:`Conventions` through
:func:`resolve_conventions`, so that "paper" and "recommended" mean the same thing
everywhere. Conventions change the DH *table* (which of several equivalent
parameter sets is written down), never the robot: every combination gives the
same forward kinematics for the same measured axes (tests check it), with two
exceptions of the paper's code, kept for Table II: the ``identity`` base assumes
the first axis is the base z axis (the pipeline warns when it is not), and
``copy_previous_x`` snaps x onto the previous x when within 2.56 deg (warned above
0.01 deg) and nearly identical axes onto one line (warned with what it costs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any, Literal, get_args

Preset = Literal["paper", "recommended"]
"""``paper``: the rules of the paper's public code, to reproduce its Table II.
``recommended``: unit-aware tolerances, robust axis directions, computed base."""

SignRule = Literal["paper", "continuity", "nominal"]
"""Sign of a common normal x, where both signs are valid.
``paper``: keep the previous x when nearly aligned with it, else make x's base-y
component positive when n1 x n2 has |y| > 0.5, else keep n1 x n2.
``continuity``: the sign nearest the previous x (theta within +-90 deg).
``nominal``: the sign that brings the row nearest the nominal table."""

ParallelOrigin = Literal["paper", "previous-origin", "nominal"]
"""Where the common normal of a parallel pair sits (it fixes that row's d).
``paper``: through the previous joint's circle centre.
``previous-origin``: through the previous frame's origin, so that d = 0.
``nominal``: where the nominal table's d puts it."""

PARALLEL_ORIGINS: tuple[ParallelOrigin, ...] = get_args(ParallelOrigin)
"""Every parallel-origin rule, in :data:`ParallelOrigin`'s order."""

CircleFit = Literal["algebraic", "geometric"]
"""``algebraic``: the paper's linear least squares (eq. 17). ``geometric``:
orthogonal distances, refined from the algebraic fit (better on short noisy arcs)."""

DirectionRule = Literal["paper", "robust"]
"""Orientation of a revolute axis. ``paper``: sign of n . ((p_last - c) x
(p_first - c)), c the centroid (the public code's eq. 8). ``robust``: sign of the
unwrapped angle swept about the circle centre (any arc, several turns)."""

ToleranceMode = Literal["raw", "metric"]
"""How a pair of axes is classified. ``raw``: the paper's 1e-3 on the dual
numbers, 1 - |n1.n2| and n1.k2 + k1.n2, in the recording's length unit.
``metric``: an angle (rad) for parallelism and a distance (m) for meeting."""

IntersectionRule = Literal["paper", "foot"]
"""Origin of a frame on intersecting axes that do not quite meet (noise).
``paper``: eq. 21-23, (k1 x k2) / (n2 . k1). ``foot``: the closest point on the
next axis, so that the frame lies exactly on its axis and a keeps the small
measured offset."""

BaseFrame = Literal["identity", "computed"]
"""Frame 0. ``identity``: the base frame (paper: requires axis 1 = base z through
the origin). ``computed``: z on axis 1, origin at the foot of the base origin
on it, x the base x made normal to z; reported as ``base``."""

PrismaticAxis = Literal["measured", "through-next"]
"""Where a prismatic joint's axis line sits. Points only give its direction: any
parallel line is the same joint. ``measured``: through the tracked points (the
paper; minus any ``--tracked-offset``). ``through-next``: through the next
joint's axis point, so that it meets (or coincides with) the next axis, as a
designer would draw it (SCARA, Stanford arm)."""

RobustLoss = Literal["linear", "soft_l1", "huber"]
"""Loss of the refinement on each sample's residual norm |r|, as scipy's
``least_squares`` defines them with z = (|r| / scale)^2: ``linear`` (least squares,
the maximum-likelihood estimate for Gaussian noise), ``soft_l1`` 2((1 + z)^0.5 - 1),
``huber`` z up to 1, then 2 z^0.5 - 1; the scale comes from the noise estimate."""

DHConvention = Literal["standard", "modified"]
"""How a DH table is written (not a choice of the identification: the same frames
either way). ``standard``: Denavit-Hartenberg's rows (a_i, alpha_i, d_i, theta_i),
A_i = Rz Tz Tx Rx, frame i on axis i+1. ``modified``: Craig's rows (a_{i-1},
alpha_{i-1}, d_i, theta_i), A_i = Rx Tx Rz Tz, frame i on axis i (identify.modified)."""

DH_CONVENTIONS: tuple[DHConvention, ...] = get_args(DHConvention)
"""The DH conventions, in menu order."""

TableForm = Literal["standard", "modified", "hayati", "poe"]
"""A way of writing the identified axes (``--also``): either DH table, Hayati's rows
for near-parallel pairs, the product of exponentials (identify.forms)."""

TABLE_FORMS: tuple[TableForm, ...] = get_args(TableForm)
"""The forms, in report order."""

PAPER_RAW_TOLERANCE = 1e-3
"""The paper's classification tolerance, on both dual-number parts (unitless real
part; dual part in the recording's length unit, metres here)."""

RECOMMENDED_ANGLE_TOLERANCE = math.radians(0.5)
"""Axes within 0.5 deg are parallel. Real arms are assembled to ~0.1 deg; a pair
tilted less than this is parallel by design, and treating it as skew would put
its common normal metres away (see the parallel diagnostics)."""

RECOMMENDED_DISTANCE_TOLERANCE = 0.5e-3
"""Axes closer than 0.5 mm meet (or coincide). Tracker and simulator noise on
the paper's data is ~0.05-0.2 mm on axis positions; a designed offset is cm."""


@dataclass(frozen=True)
class Conventions:
    """Every free choice of the identification. Build with :func:`resolve_conventions`."""

    preset: Preset | Literal["custom"] = "recommended"
    """The preset this came from (``custom`` once anything was overridden)."""
    sign_rule: SignRule = "continuity"
    """Sign of common normals where both are valid."""
    parallel_origin: ParallelOrigin = "previous-origin"
    """Where a parallel pair's common normal sits."""
    circle_fit: CircleFit = "algebraic"
    """Circle fit of revolute joints."""
    direction_rule: DirectionRule = "robust"
    """Orientation of revolute axes."""
    tolerance_mode: ToleranceMode = "metric"
    """How pairs are classified."""
    raw_tolerance: float = PAPER_RAW_TOLERANCE
    """``raw`` mode: tolerance on both dual-number parts."""
    angle_tolerance: float = RECOMMENDED_ANGLE_TOLERANCE
    """``metric`` mode: axes within this angle (rad) are parallel."""
    distance_tolerance: float = RECOMMENDED_DISTANCE_TOLERANCE
    """``metric`` mode: axes closer than this (m) meet, or coincide when parallel."""
    intersection: IntersectionRule = "foot"
    """Origin on intersecting pairs."""
    base_frame: BaseFrame = "computed"
    """Frame 0."""
    prismatic_axis: PrismaticAxis = "through-next"
    """Where prismatic axes sit (their position is not measurable)."""
    copy_previous_x: bool = False
    """Paper: when the new x is within tolerance of the previous x, use the
    previous x itself (theta exactly 0) instead of the computed one; and a pair
    classified identical is snapped onto one line even when its measured axes are
    slightly apart (otherwise they are followed; see ``frames.IdenticalRule``)."""
    orthonormal_frames: bool = True
    """Make every x exactly normal to its z and keep identical-pair origins on the
    axis. The paper's code does neither, so its frames are a hair off orthonormal."""
    refine: bool = True
    """After the geometric identification, refine the whole chain (DH rows, base,
    tracked point) on every sample at once, keeping this table's structure and gauge
    (``identify.refinement``). Like ``circle_fit`` it is a choice of estimator, so it
    lives here with the other choices: presets set it (the paper's has none), the
    CLI, viewer and sessions all read this one field."""
    robust_loss: RobustLoss = "linear"
    """The refinement's loss on each sample's residual."""

    def describe(self) -> dict[str, object]:
        """Plain dict for reports (angles in degrees, lengths in mm, labelled)."""
        out: dict[str, object] = {f.name: getattr(self, f.name) for f in fields(self)}
        out["angle_tolerance_deg"] = math.degrees(self.angle_tolerance)
        out["distance_tolerance_mm"] = self.distance_tolerance * 1e3
        del out["angle_tolerance"], out["distance_tolerance"]
        return out

    def fit_key(self) -> tuple[str, str]:
        """The part of the conventions the fits depend on (cache key)."""
        return (self.circle_fit, self.direction_rule)


PAPER = Conventions(
    preset="paper",
    sign_rule="paper",
    parallel_origin="paper",
    circle_fit="algebraic",
    direction_rule="paper",
    tolerance_mode="raw",
    intersection="paper",
    base_frame="identity",
    prismatic_axis="measured",
    copy_previous_x=True,
    orthonormal_frames=False,
    refine=False,
)
"""The paper's public code, exactly (reproduces Table II)."""

RECOMMENDED = Conventions()
"""Defaults for new work: metric tolerances, robust directions, computed base."""

PRESETS: dict[Preset, Conventions] = {"paper": PAPER, "recommended": RECOMMENDED}


def resolve_conventions(
    preset: Preset = "recommended",
    *,
    has_nominal: bool = False,
    **overrides: object,
) -> Conventions:
    """The conventions for a preset, the nominal defaults and the user's overrides.

    With a nominal table and the ``recommended`` preset, every free choice follows
    the nominal (``sign_rule`` and ``parallel_origin`` = ``nominal``), so that the
    differences left are measurement. The ``paper`` preset stays the paper's.

    Args:
        preset: ``paper`` or ``recommended``.
        has_nominal: A nominal table is given.
        **overrides: Any :class:`Conventions` field; ``None`` values are ignored.

    Raises:
        ValueError: an unknown field or an option outside its ``Literal``.
    """
    if preset not in PRESETS:
        raise ValueError(f"unknown preset {preset!r} (choose from {', '.join(PRESETS)})")
    conv = PRESETS[preset]
    if has_nominal and preset == "recommended":
        conv = replace(conv, sign_rule="nominal", parallel_origin="nominal")
    given = {k: v for k, v in overrides.items() if v is not None}
    names = {f.name: f for f in fields(Conventions)}
    for key, value in given.items():
        if key not in names or key == "preset":
            raise ValueError(f"unknown convention {key!r}")
        allowed = choices(key)
        if allowed and value not in allowed:
            raise ValueError(f"{key} must be one of {', '.join(allowed)}, not {value!r}")
        if isinstance(getattr(conv, key), bool) and not isinstance(value, bool):
            raise ValueError(f"{key} must be true or false, not {value!r}")
        if key.endswith("tolerance") and not (
            isinstance(value, float | int) and math.isfinite(value) and value > 0
        ):
            raise ValueError(f"{key} must be a positive finite number, not {value!r}")
    # Any: each value was checked above against its field's Literal or kind.
    changed: dict[str, Any] = {k: v for k, v in given.items() if getattr(conv, k) != v}
    if changed:
        conv = replace(conv, preset="custom", **changed)
    return conv


def choices(name: str) -> tuple[str, ...]:
    """Allowed values of an enumerated convention field (empty for numbers); for menus."""
    literal = {
        "sign_rule": SignRule,
        "parallel_origin": ParallelOrigin,
        "circle_fit": CircleFit,
        "direction_rule": DirectionRule,
        "tolerance_mode": ToleranceMode,
        "intersection": IntersectionRule,
        "base_frame": BaseFrame,
        "prismatic_axis": PrismaticAxis,
        "robust_loss": RobustLoss,
    }.get(name)
    return get_args(literal) if literal is not None else ()


__all__ = [
    "DH_CONVENTIONS",
    "PAPER",
    "PAPER_RAW_TOLERANCE",
    "PRESETS",
    "RECOMMENDED",
    "RECOMMENDED_ANGLE_TOLERANCE",
    "RECOMMENDED_DISTANCE_TOLERANCE",
    "TABLE_FORMS",
    "BaseFrame",
    "CircleFit",
    "Conventions",
    "DHConvention",
    "DirectionRule",
    "IntersectionRule",
    "ParallelOrigin",
    "Preset",
    "PrismaticAxis",
    "RobustLoss",
    "SignRule",
    "TableForm",
    "ToleranceMode",
    "choices",
    "resolve_conventions",
]
