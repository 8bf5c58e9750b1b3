"""Parallel-axis diagnostics: why a near-parallel pair's d is not what it seems.

For two parallel axes every normal to both is a common normal, so the geometry
does not fix where along axis i the normal (and with it row i's d) sits: a
convention does (``parallel_origin``). For two *nearly* parallel axes treated as
skew lines, the strict common normal exists but sits about D / angle away along
the axes, and a tilt far below any measurement error moves it by metres. This
module says so with numbers, pair by pair, for the report and the viewer:

* every consecutive pair: angle, distance, and the margins to the
  classification tolerances (from :class:`identify.lines.LineRelation`);
* pairs under :data:`NEAR_PARALLEL_DIAGNOSE`: the feet of the strict common
  normal (or that they are undefined), the d that row would get there, the d it
  would get if axis i+1 were tilted by ±:data:`DIAG_TILT`, and the d every
  parallel-origin rule gives, with a plain-language explanation.

Pure numpy (no viewer imports). SI inside (m, rad); mm and deg only in text.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from dhscope.identify.forms.dh import DHTable, table_from_frames
from dhscope.identify.geometry.conventions import PARALLEL_ORIGINS
from dhscope.identify.geometry.frames import FrameStep, build_frames
from dhscope.identify.geometry.lines import LineKind, PluckerLine, closest_points
from dhscope.identify.numbers import PLUS_MINUS, fmt_angle, fmt_length
from dhscope.identify.pipeline import NEAR_PARALLEL_WARN, Identification

NEAR_PARALLEL_DIAGNOSE = NEAR_PARALLEL_WARN
"""Pairs closer to parallel than this (rad; 5 deg) get the strict-normal and tilt
diagnosis. The same angle as the pipeline's near-parallel warning, so every
warned pair is explained; beyond it the normal is within ~D / tan(5 deg) = 11 D
of the axes and a 0.01 deg tilt moves it by well under a millimetre per metre."""

DIAG_TILT = math.radians(0.01)
"""Tilt (rad) of axis i+1 used to show how d swings: 0.01 deg, ten times below
the ~0.1 deg to which real arms are assembled and axes are fitted, so a swing
under this tilt is one the measurement cannot rule out."""

STRICT_FEET_MIN_SINE = 1e-9
"""Below this sine of the angle the pair is parallel to machine precision (unit
directions carry ~1e-16 of rounding): the strict feet, D / sin away, would be
rounding noise (>1e8 m for D = 0.1 m) and are reported as undefined."""

MIN_OFFSET = 1e-12
"""Distances between the axes below this (m) give no direction to tilt towards:
any normal of axis i+1 is used instead."""

D_CHANGE_REPORT = 1e-5
"""Other rows whose d moves by more than this (m; 0.01 mm, the last digit the
text prints) under another parallel-origin rule are named in the explanation."""

StrictFeet = Literal["skipped", "undefined", "defined"]
"""State of the strict common normal of a pair. ``skipped``: the pair is not
near parallel, the ordinary feet are well determined and not re-examined.
``undefined``: parallel to machine precision, no unique common normal.
``defined``: computed (possibly very far away)."""


@dataclass(frozen=True)
class PairDiagnosis:
    """What the geometry of axes (i, i+1) decides about frame i and row i's d."""

    index: int
    """Frame number i (1..n-1); the pair is axes i and i+1, its d is row i's."""
    kind: LineKind
    """How the pair was classified with the identification's conventions."""
    angle: float
    """Angle between the axes as undirected lines, in [0, pi/2] (rad)."""
    distance: float
    """Distance between the axes (m): the parallel distance for pairs classified
    parallel or identical, the skew distance otherwise."""
    real: float
    """Real part of the dual dot product, cos(angle) with signs (unitless)."""
    dual: float
    """Dual part of the dual dot product, -distance sin(angle) (m)."""
    tolerance_mode: Literal["raw", "metric"]
    """How the pair was classified (see :data:`identify.conventions.ToleranceMode`)."""
    parallel_tolerance: float
    """The parallel test's threshold: raw, on 1 - |cos| (unitless); metric, on the
    angle (rad)."""
    meet_tolerance: float
    """The meeting test's threshold: raw, on |dual| (recording unit, m here);
    metric, on the distance (m)."""
    parallel_margin: float
    """Tolerance minus the parallel test's quantity (same unit as
    ``parallel_tolerance``); positive: classified parallel or identical."""
    meet_margin: float
    """Tolerance minus the meeting test's quantity (same unit as
    ``meet_tolerance``); positive: classified as meeting."""
    reason: str
    """The classification's one-sentence reason, from the relation."""
    rule: str
    """How frame i's origin and x were chosen (from the frame step)."""
    near_parallel: bool
    """The angle is under :data:`NEAR_PARALLEL_DIAGNOSE`: d was examined."""
    table_d: float
    """Row i's d in the identification's table (m)."""
    strict: StrictFeet
    """Whether the strict common normal was computed, and whether it exists."""
    strict_feet: tuple[np.ndarray, np.ndarray] | None
    """Feet of the strict common normal (lines taken as skew) on axis i and on
    axis i+1 (m, base frame); None unless ``strict == "defined"``."""
    strict_d: float | None
    """Row i's d if frame i sat at the strict feet (m)."""
    strict_offset: float | None
    """Signed distance (m) along axis i+1 from frame i's origin to the strict foot
    on it: how far away the strict normal is."""
    tilt: float
    """Tilt applied to axis i+1 for the swing (rad, :data:`DIAG_TILT`)."""
    tilt_axis: np.ndarray | None
    """Unit direction the tilt turns about, through axis i+1's fitted point (its
    circle centre: where the measurement pins the axis, so where errors pivot):
    normal to axis i+1 and to the pair's connecting normal, i.e. the normal of the
    plane the two axes (nearly) share. Tilting about the connecting normal itself
    would leave the feet where they are; this tilt moves them the most."""
    d_tilt_plus: float | None
    """Row i's d at the strict feet with axis i+1 turned by +tilt about
    ``tilt_axis`` (m)."""
    d_tilt_minus: float | None
    """Same for -tilt (m)."""
    d_by_rule: dict[str, float]
    """Row i's d under each parallel-origin rule (m), everything else unchanged;
    empty unless the pair is classified parallel."""
    explanation: str
    """Plain-language explanation, in mm and deg."""

    @property
    def pair(self) -> tuple[int, int]:
        """The axes, 1-based: (i, i+1)."""
        return (self.index, self.index + 1)

    @property
    def d_swing(self) -> float | None:
        """Half the spread of d between the two tilts (m), a size for "how much d swings"."""
        if self.d_tilt_plus is None or self.d_tilt_minus is None:
            return None
        return abs(self.d_tilt_plus - self.d_tilt_minus) / 2.0


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _any_normal(n: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    return _unit(np.cross(n, helper))


def strict_feet(l1: PluckerLine, l2: PluckerLine) -> tuple[np.ndarray, np.ndarray] | None:
    """Feet of the common normal of two lines taken as skew, or None when parallel.

    Args:
        l1: Axis i.
        l2: Axis i+1.

    Returns:
        The foot on ``l1`` and on ``l2`` (m), from
        :func:`identify.lines.closest_points`; None when the sine of their angle
        is below :data:`STRICT_FEET_MIN_SINE`.
    """
    sin_g = float(np.linalg.norm(np.cross(l1.direction, l2.direction)))
    if sin_g < STRICT_FEET_MIN_SINE:
        return None
    return closest_points(l1, l2)


def tilt_axis(l1: PluckerLine, l2: PluckerLine, pivot: np.ndarray) -> np.ndarray:
    """The direction axis i+1 is tilted about for the d swing (see :attr:`PairDiagnosis.tilt_axis`).

    Args:
        l1: Axis i.
        l2: Axis i+1.
        pivot: The point of ``l2`` the tilt turns about (m).

    Returns:
        Unit m = n2 x w, w the unit connecting normal from ``l1`` towards ``l2``
        (n1 x n2 for skew lines, the perpendicular offset for parallel ones).
    """
    n1, n2 = l1.direction, l2.direction
    cross = np.cross(n1, n2)
    offset = pivot - l1.foot(pivot)
    if float(np.linalg.norm(cross)) >= STRICT_FEET_MIN_SINE:
        w = _unit(cross)
        if offset @ w < 0:
            w = -w
    elif float(np.linalg.norm(offset)) > MIN_OFFSET:
        w = _unit(offset - (offset @ n2) * n2)
    else:
        w = _any_normal(n2)
    return _unit(np.cross(n2, w))


def tilted(line: PluckerLine, pivot: np.ndarray, axis: np.ndarray, angle: float) -> PluckerLine:
    """``line`` turned by ``angle`` (rad) about unit ``axis`` through ``pivot`` (Rodrigues)."""
    n = line.direction
    c, s = math.cos(angle), math.sin(angle)
    n_t = n * c + np.cross(axis, n) * s + axis * (axis @ n) * (1 - c)
    return PluckerLine.through(pivot, n_t)


def _row_d(point: np.ndarray, prev: FrameStep, joint_type: str, home: float) -> float:
    """Row i's d if frame i's origin were ``point`` (m), joint value compensated as the table is."""
    d = float((point - prev.origin) @ prev.z)
    return d - home if joint_type == "P" else d


def tables_by_rule(ident: Identification) -> dict[str, DHTable]:
    """The DH table under each parallel-origin rule, every other convention unchanged.

    ``nominal`` is included only when the identification has a nominal table.
    The conventions are changed with :func:`dataclasses.replace`, so the preset's
    other behaviour (e.g. the paper's non-orthonormal frames) is kept.
    """
    nominal = ident.comparison.nominal if ident.comparison is not None else None
    rules = [r for r in PARALLEL_ORIGINS if r != "nominal" or nominal is not None]
    joint_types = "".join(ax.joint_type for ax in ident.axes)
    out: dict[str, DHTable] = {}
    for rule in rules:
        if rule == ident.conventions.parallel_origin:
            out[rule] = ident.table
            continue
        conv = replace(ident.conventions, parallel_origin=rule)
        frames = build_frames(ident.axes, conv, home=ident.home, nominal=nominal)
        out[rule] = table_from_frames([f.pose for f in frames], joint_types, ident.home)
    return out


def _tolerances(ident: Identification) -> tuple[float, float]:
    conv = ident.conventions
    if conv.tolerance_mode == "raw":
        return conv.raw_tolerance, conv.raw_tolerance
    return conv.angle_tolerance, conv.distance_tolerance


def fmt_mm(metres: float) -> str:
    """A length for text, as everywhere: :func:`identify.numbers.fmt_length` (mm below
    10 m, then m, km; two decimals; no signed zero)."""
    return fmt_length(metres)


def fmt_deg(radians: float) -> str:
    """An angle for text, as everywhere: :func:`identify.numbers.fmt_angle`."""
    return fmt_angle(radians)


def _explain(diag: PairDiagnosis, ident: Identification, tables: dict[str, DHTable]) -> str:
    i, j = diag.pair
    conv = ident.conventions
    parts: list[str] = []
    if not diag.near_parallel:
        return (
            f"Axes {i} and {j} are {diag.kind} at {fmt_deg(diag.angle)}: far from parallel, "
            f"so their common normal is well determined and d{i} = {fmt_mm(diag.table_d)} "
            "follows from the geometry."
        )
    if diag.kind == "parallel":
        here = conv.parallel_origin
        parts.append(
            f"Axes {i} and {j} are parallel within tolerance ({fmt_deg(diag.angle)} apart, "
            f"{fmt_mm(diag.distance)} between them). Every line normal to both is a common "
            f"normal, so the geometry does not fix where along axis {i} it sits, nor d{i}: "
            f"the parallel-origin rule `{here}` set d{i} = {fmt_mm(diag.table_d)}."
        )
        others = []
        for rule, table in tables.items():
            if rule == here:
                continue
            d_rule = table.rows[i - 1].d
            moved = [
                f"d{k + 1} {fmt_mm(ident.table.rows[k].d)} -> {fmt_mm(table.rows[k].d)}"
                for k in range(ident.table.n)
                if k != i - 1 and abs(table.rows[k].d - ident.table.rows[k].d) > D_CHANGE_REPORT
            ]
            also = f" (and {', '.join(moved)})" if moved else ""
            others.append(f"`{rule}` would give d{i} = {fmt_mm(d_rule)}{also}")
        if others:
            parts.append(
                "With the other rule the table would say: " + "; ".join(others) + ". The robot "
                "is the same: the forward kinematics does not change, only which equivalent "
                "numbers are written down."
            )
    elif diag.kind == "identical":
        parts.append(
            f"Axes {i} and {j} coincide within tolerance: frame {i} keeps frame {i - 1}'s "
            f"origin, so d{i} = {fmt_mm(diag.table_d)} is a convention, not a measurement."
        )
    else:
        tol = (
            fmt_deg(diag.parallel_tolerance)
            if diag.tolerance_mode == "metric"
            else f"{diag.parallel_tolerance:g} on 1 - |cos|"
        )
        parts.append(
            f"Axes {i} and {j} are only {fmt_deg(diag.angle)} from parallel but were classified "
            f"{diag.kind} (parallel tolerance {tol}), so frame {i} sits at their strict common "
            f"normal and d{i} = {fmt_mm(diag.table_d)} is ill-determined. A parallel tolerance "
            f"above {fmt_deg(diag.angle)} would let the parallel-origin rule fix it instead."
        )
    if diag.strict == "undefined":
        parts.append(
            "Taken strictly as skew lines, the pair has no common normal at all: the axes are "
            "parallel to machine precision, so the strict feet are undefined."
        )
    elif diag.strict == "defined" and diag.strict_d is not None and diag.strict_offset is not None:
        parts.append(
            f"Taken strictly as skew lines ({fmt_deg(diag.angle)} apart), the common normal "
            f"would sit {fmt_mm(abs(diag.strict_offset))} along axis {j} from frame {i}'s "
            f"origin, giving d{i} = {fmt_mm(diag.strict_d)}."
        )
    if diag.d_tilt_plus is not None and diag.d_tilt_minus is not None:
        parts.append(
            f"Tilting axis {j} by only {PLUS_MINUS}{fmt_deg(diag.tilt)} would move that strict "
            f"normal so that d{i} = {fmt_mm(diag.d_tilt_plus)} / {fmt_mm(diag.d_tilt_minus)}: "
            "d is not determined by the measured geometry."
        )
    return " ".join(parts)


def diagnose(ident: Identification) -> tuple[PairDiagnosis, ...]:
    """Diagnose every consecutive pair of axes of an identification.

    Args:
        ident: The identification (its axes, frames, table and conventions).

    Returns:
        One :class:`PairDiagnosis` per pair (1, 2) .. (n-1, n), in order.
    """
    n = len(ident.axes)
    if n < 2:
        return ()
    lines = [PluckerLine.through(ax.point, ax.direction) for ax in ident.axes]
    par_tol, meet_tol = _tolerances(ident)
    any_parallel = any(
        f.relation is not None and f.relation.kind == "parallel" for f in ident.frames[1:n]
    )
    tables = tables_by_rule(ident) if any_parallel else {}
    out: list[PairDiagnosis] = []
    for step in ident.frames[1:n]:
        i = step.index
        rel = step.relation
        assert rel is not None  # frames 1..n-1 always carry their pair's relation
        l1, l2 = lines[i - 1], lines[i]
        prev = ident.frames[i - 1]
        jtype, home = ident.axes[i - 1].joint_type, float(ident.home[i - 1])
        near = rel.angle < NEAR_PARALLEL_DIAGNOSE
        strict: StrictFeet = "skipped"
        feet = strict_d = strict_offset = axis = d_plus = d_minus = None
        if near:
            pivot = l2.foot(ident.axes[i].point)
            feet = strict_feet(l1, l2)
            if feet is None:
                strict = "undefined"
            else:
                strict = "defined"
                strict_d = _row_d(feet[1], prev, jtype, home)
                strict_offset = float((feet[1] - pivot) @ l2.direction)
            axis = tilt_axis(l1, l2, pivot)
            d_tilts = []
            for sign in (1.0, -1.0):
                f_t = strict_feet(l1, tilted(l2, pivot, axis, sign * DIAG_TILT))
                d_tilts.append(None if f_t is None else _row_d(f_t[1], prev, jtype, home))
            d_plus, d_minus = d_tilts
        d_by_rule = (
            {rule: t.rows[i - 1].d for rule, t in tables.items()} if rel.kind == "parallel" else {}
        )
        diag = PairDiagnosis(
            index=i,
            kind=rel.kind,
            angle=rel.angle,
            distance=rel.distance,
            real=rel.real,
            dual=rel.dual,
            tolerance_mode=ident.conventions.tolerance_mode,
            parallel_tolerance=par_tol,
            meet_tolerance=meet_tol,
            parallel_margin=rel.parallel_margin,
            meet_margin=rel.meet_margin,
            reason=rel.reason,
            rule=step.rule,
            near_parallel=near,
            table_d=ident.table.rows[i - 1].d,
            strict=strict,
            strict_feet=feet,
            strict_d=strict_d,
            strict_offset=strict_offset,
            tilt=DIAG_TILT,
            tilt_axis=axis,
            d_tilt_plus=d_plus,
            d_tilt_minus=d_minus,
            d_by_rule=d_by_rule,
            explanation="",
        )
        out.append(replace(diag, explanation=_explain(diag, ident, tables)))
    return tuple(out)


def margin_text(diag: PairDiagnosis) -> tuple[str, str]:
    """The two margins for text: (parallel, meet), in deg / mm (metric) or unitless (raw)."""
    if diag.tolerance_mode == "metric":
        return fmt_deg(diag.parallel_margin), fmt_mm(diag.meet_margin)
    return f"{diag.parallel_margin:.3g}", f"{diag.meet_margin:.3g}"


def _cell(value: float | None) -> str:
    return "-" if value is None else fmt_mm(value).removesuffix(" mm")


def diagnosis_markdown(diags: tuple[PairDiagnosis, ...] | list[PairDiagnosis]) -> str:
    """The diagnoses as a GFM table plus one explanation per near-parallel pair.

    Lengths in mm, angles in deg; margins in the tolerance test's own units
    (deg / mm in metric mode, unitless in raw mode).
    """
    if not diags:
        return "_No pairs of axes to diagnose (fewer than two joints)._"
    tilt = fmt_deg(diags[0].tilt)
    lines = [
        "| axes | relation | angle (deg) | distance (mm) | parallel margin | meet margin "
        f"| d in table (mm) | strict d (mm) | d at {PLUS_MINUS}{tilt} tilt (mm) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for dg in diags:
        par, meet = margin_text(dg)
        if dg.strict == "undefined":
            strict_cell = "undefined (parallel)"
        elif dg.strict == "skipped":
            strict_cell = "-"
        else:
            strict_cell = _cell(dg.strict_d)
        tilt_cell = (
            "-" if dg.d_tilt_plus is None else f"{_cell(dg.d_tilt_plus)} / {_cell(dg.d_tilt_minus)}"
        )
        lines.append(
            f"| {dg.index}-{dg.index + 1} | {dg.kind} | {math.degrees(dg.angle):.4f} "
            f"| {dg.distance * 1e3:.2f} | {par} | {meet} | {_cell(dg.table_d)} "
            f"| {strict_cell} | {tilt_cell} |"
        )
    notes = [
        f"- **Axes {dg.index}-{dg.index + 1}.** {dg.explanation}"
        for dg in diags
        if dg.near_parallel
    ]
    if notes:
        lines += ["", *notes]
    return "\n".join(lines)


__all__ = [
    "DIAG_TILT",
    "NEAR_PARALLEL_DIAGNOSE",
    "STRICT_FEET_MIN_SINE",
    "PairDiagnosis",
    "StrictFeet",
    "diagnose",
    "diagnosis_markdown",
    "fmt_deg",
    "fmt_mm",
    "margin_text",
    "strict_feet",
    "tables_by_rule",
    "tilt_axis",
    "tilted",
]
