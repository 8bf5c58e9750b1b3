"""Markdown of the viewer's Tables tab and status lines: fit quality, pair relations,
and what a change did to the kinematics and to the table.

SI in, millimetres and degrees out. Every user-supplied string (file names) goes
through :func:`identify.export.escape_markdown` before it is written here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dhscope.identify.dh import DHTable
from dhscope.identify.export import escape_markdown, table_markdown
from dhscope.identify.forms import describe_convention, kinematic_forms, modified_comparison
from dhscope.identify.kinematics import fk_deviation
from dhscope.identify.modified import DHConvention, modified_frame_poses
from dhscope.identify.pipeline import Identification, NominalComparison

MM_PER_M = 1e3
"""Millimetres in a metre: lengths are shown in mm."""

CHANGE_SAMPLES = 200
"""Random configurations for the forward-kinematics difference after a change: enough
to catch any real change of the chain (a different robot differs almost everywhere),
in ~2 ms; a convention change gives the same figure at every configuration."""

CHANGE_SEED = 1
"""Seed of those configurations: the same change always reports the same figure."""

PRISMATIC_SPAN = 0.1
"""Half-range (m) of prismatic joints in those configurations (the pipeline's too)."""

SHOWN_DECIMALS = 2
"""Decimals of cells in the change summary (0.01 mm, 0.01 deg)."""

MIN_CELL_CHANGE = 10.0**-SHOWN_DECIMALS
"""A cell is listed as changed when it moved by at least one shown unit (0.01 mm or
deg): the re-fit noise of other rows (thousandths) is not a change a user asked for."""

MAX_CHANGED_CELLS = 8
"""Changed cells listed one by one; beyond this, a count."""

PARAM_NAMES = ("a", "alpha", "d", "theta")
"""DH columns, in :meth:`DHTable.as_array` order."""

ANGLE_COLUMNS = frozenset({1, 3})
"""Columns of :data:`PARAM_NAMES` that are angles (shown in degrees)."""


def shown_values(table: DHTable) -> np.ndarray:
    """(n, 4) a, alpha, d, theta in mm and degrees."""
    arr = table.as_array().copy()
    arr[:, [0, 2]] *= MM_PER_M
    arr[:, [1, 3]] = np.degrees(arr[:, [1, 3]])
    return arr


def fk_difference(before: DHTable, after: DHTable) -> float | None:
    """Largest distance (m) between the two chains' end points over random configurations,
    or None when they are not the same kind of chain (joint count or types differ)."""
    if before.joint_types != after.joint_types:
        return None
    rng = np.random.default_rng(CHANGE_SEED)
    half = np.array([math.pi if t == "R" else PRISMATIC_SPAN for t in after.joint_types])
    q = rng.uniform(-half, half, size=(CHANGE_SAMPLES, after.n))
    return float(fk_deviation(before, after, q).max())


def changed_cells(before: DHTable, after: DHTable) -> list[str]:
    """Cells whose shown value changed, as ``d2 112.37 -> 0.00 mm``."""
    if before.n != after.n:
        return []
    old, new = shown_values(before), shown_values(after)
    out = []
    for i in range(after.n):
        for col, name in enumerate(PARAM_NAMES):
            a, b = old[i, col], new[i, col]
            if abs(b - a) >= MIN_CELL_CHANGE:
                unit = "deg" if col in ANGLE_COLUMNS else "mm"
                # round(..) + 0.0: no "-0.00" for a value that rounds to zero
                before_text, after_text = (f"{round(v, 2) + 0.0:.2f}" for v in (a, b))
                out.append(f"{name}{i + 1} {before_text} -> {after_text} {unit}")
    return out


def change_summary(before: DHTable, after: DHTable) -> str:
    """``kinematics: max FK difference 0.000 mm; table: d2 112.37 -> 0.00 mm``."""
    fk = fk_difference(before, after)
    kin = (
        "kinematics: a different chain (joint types changed)"
        if fk is None
        else f"kinematics: max FK difference {fk * MM_PER_M:.3f} mm"
    )
    cells = changed_cells(before, after)
    if not cells:
        tab = "table: unchanged"
    elif len(cells) > MAX_CHANGED_CELLS:
        more = len(cells) - MAX_CHANGED_CELLS
        tab = "table: " + ", ".join(cells[:MAX_CHANGED_CELLS]) + f" and {more} more"
    else:
        tab = "table: " + ", ".join(cells)
    return f"{kin}; {tab}"


def _mm(value: float) -> str:
    return "–" if not math.isfinite(value) else f"{value * MM_PER_M:.3f}"


def fit_quality_markdown(ident: Identification, sources: Sequence[str] = ()) -> str:
    """Per-joint fit quality: method, radius, residuals, arc or travel, samples."""
    if ident.fits is None:
        return "_Exact axes (URDF model): no fits._"
    lines = [
        "| joint | file | fit | radius mm | RMS radial mm | RMS plane mm "
        "| arc deg / travel mm | n |",
        "|---|---|---|---:|---:|---:|---:|---:|",
    ]
    for j, fit in enumerate(ident.fits, start=1):
        src = escape_markdown(sources[j - 1]) if j - 1 < len(sources) else ""
        revolute = fit.axis.joint_type == "R"
        span = f"{math.degrees(fit.span):.1f}" if revolute else f"{fit.span * MM_PER_M:.1f}"
        lines.append(
            f"| {j} {fit.axis.joint_type} | {src} | {fit.method} | {_mm(fit.radius)} "
            f"| {_mm(fit.rms_radial)} | {_mm(fit.rms_plane)} | {span} | {fit.samples} |"
        )
    return "\n".join(lines)


def relations_markdown(ident: Identification) -> str:
    """Pair relations: kind, angle, distance, margins to the tolerances, what decided."""
    raw = ident.conventions.tolerance_mode == "raw"
    unit_p, unit_m = ("", "") if raw else (" deg", " mm")
    lines = [
        f"| pair | relation | angle deg | distance mm | parallel margin{unit_p} "
        f"| meet margin{unit_m} |",
        "|---|---|---:|---:|---:|---:|",
    ]
    for step in ident.frames[1:-1]:
        rel = step.relation
        if rel is None:
            continue
        if raw:
            pm, mm = f"{rel.parallel_margin:+.2e}", f"{rel.meet_margin:+.2e}"
        else:
            pm = f"{math.degrees(rel.parallel_margin):+.3f}"
            mm = f"{rel.meet_margin * MM_PER_M:+.3f}"
        lines.append(
            f"| {step.index}-{step.index + 1} | **{rel.kind}** | {math.degrees(rel.angle):.4f} "
            f"| {rel.distance * MM_PER_M:.3f} | {pm} | {mm} |"
        )
    lines.append("")
    lines.append("Margins: positive means the test passed (parallel, meeting).")
    return "\n".join(lines)


def difference_markdown(comparison: NominalComparison) -> str:
    """Identified minus nominal per row (mm, deg), and the forward-kinematics deviation."""
    diff = comparison.difference.copy()
    diff[:, [0, 2]] *= MM_PER_M
    diff[:, [1, 3]] = np.degrees(diff[:, [1, 3]])
    lines = [
        "| i | Δa (mm) | Δalpha (deg) | Δd (mm) | Δtheta (deg) |",
        "|---:|---:|---:|---:|---:|",
    ]
    for i, row in enumerate(diff, start=1):
        lines.append(f"| {i} | " + " | ".join(f"{v + 0.0:+.4f}" for v in row) + " |")
    lines += [
        "",
        f"Forward kinematics: RMS {comparison.fk_rms * MM_PER_M:.4f} mm, max "
        f"{comparison.fk_max * MM_PER_M:.4f} mm over {comparison.samples} random configurations.",
    ]
    return "\n".join(lines)


def dh_markdown(
    ident: Identification,
    convention: DHConvention,
    *,
    highlight: int | None = None,
    warnings_by_row: dict[int, str] | None = None,
) -> str:
    """The Tables tab's DH table in either convention (the Standard / Modified switch).

    A parallel pair's warning stays on row i in both: standard row i and modified
    row i hold the same free d_i. The modified table ends with its flange row F.
    """
    table = kinematic_forms(ident).modified if convention == "modified" else ident.table
    # A code span: the formula's underscores and brackets are not Markdown (our own text).
    heading = f"`{describe_convention(convention)}`\n\n"
    return heading + table_markdown(table, highlight=highlight, warnings_by_row=warnings_by_row)


def nominal_difference_markdown(ident: Identification, convention: DHConvention) -> str:
    """Identified minus nominal in either convention (modified: with the flange row)."""
    if ident.comparison is None:
        return ""
    if convention == "standard":
        return difference_markdown(ident.comparison)
    comp = modified_comparison(ident)
    assert comp is not None
    table = kinematic_forms(ident).modified
    return table_markdown(table, comparison=comp)


def modified_frames(ident: Identification, q: np.ndarray | None = None) -> np.ndarray:
    """World poses of the modified frames 0..n and the last (flange) frame at ``q``
    (default: the recording pose), for drawing them beside the standard ones:
    modified frame i sits on axis i where standard frame i sits on axis i+1."""
    forms = kinematic_forms(ident)
    return modified_frame_poses(forms.modified, ident.home if q is None else q)


def warnings_markdown(ident: Identification, extra: Sequence[str] = ()) -> str:
    """Warnings and notes of the identification, as a list (escaped: notes name files)."""
    items = [f"- ⚠ {escape_markdown(w)}" for w in ident.warnings]
    items += [f"- {escape_markdown(n)}" for n in (*ident.notes, *extra)]
    return "\n".join(items) if items else "_No warnings._"


__all__ = [
    "CHANGE_SAMPLES",
    "MAX_CHANGED_CELLS",
    "change_summary",
    "changed_cells",
    "dh_markdown",
    "difference_markdown",
    "fit_quality_markdown",
    "fk_difference",
    "modified_frames",
    "nominal_difference_markdown",
    "relations_markdown",
    "shown_values",
    "warnings_markdown",
]
