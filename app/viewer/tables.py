"""Markdown of the viewer's Tables tab and status lines: fit quality, pair relations,
and what a change did to the kinematics and to the table.

SI in, millimetres and degrees out. Every user-supplied string (file names) goes
through :func:`identify.export.escape_markdown` before it is written here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np

from dhscope.app.viewer.tabs.conventions_tab import NUMBER_SCALES, convention_label
from dhscope.identify.calibrate.known_joints import ESTIMATOR_NAMES
from dhscope.identify.forms.all_forms import (
    ModifiedComparison,
    describe_convention,
    kinematic_forms,
    modified_comparison,
)
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.export import escape_markdown, table_markdown
from dhscope.identify.forms.kinematics import fk_deviation
from dhscope.identify.forms.modified import DHConvention, modified_frame_poses
from dhscope.identify.geometry.conventions import Conventions
from dhscope.identify.geometry.model_fit import model_rms
from dhscope.identify.identification import Identification, NominalComparison
from dhscope.identify.numbers import FINE_DECIMALS, fmt_angle, fmt_count, fmt_length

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


def _shown_value(name: str, value: object) -> str:
    """A convention value as the panel shows it: deg / mm as typed, on / off for flags."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        scale = NUMBER_SCALES.get(name, (1.0, 0.0))[0]
        return f"{value * scale:.6g}"
    return str(value)


def convention_changes(before: Conventions, after: Conventions) -> list[str]:
    """Every field that differs, in the panel's words: ``Parallel origin: nominal -> paper``,
    ``Angle tol. (deg): 0.5 -> 0.003``, ``Copy previous x: off -> on``."""
    out = []
    for f in fields(Conventions):
        if f.name == "preset":
            continue
        a, b = getattr(before, f.name), getattr(after, f.name)
        if a != b:
            label = convention_label(f.name)
            out.append(f"{label}: {_shown_value(f.name, a)} -> {_shown_value(f.name, b)}")
    return out


def changed_positions(before: DHTable, after: DHTable) -> set[tuple[int, int]]:
    """(row 1-based, column in :data:`PARAM_NAMES`) of the cells whose shown value changed."""
    if before.n != after.n:
        return set()
    old, new = shown_values(before), shown_values(after)
    moved = np.abs(new - old) >= MIN_CELL_CHANGE
    return {(int(i) + 1, int(c)) for i, c in zip(*np.nonzero(moved), strict=True)}


FIRST_PARAM_CELL = 2
"""Cells of a DH table row before ``a`` (``i``, ``type``) in :func:`table_markdown`."""


def mark_cells(markdown: str, cells: set[tuple[int, int]]) -> str:
    """The DH table's markdown with ``cells`` marked (``<mark>``): what a change moved."""
    if not cells:
        return markdown
    out = []
    for line in markdown.splitlines():
        parts = line.split("|")
        if len(parts) > 7 and parts[1].strip().isdigit():
            row = int(parts[1].strip())
            for col in range(4):
                if (row, col) in cells:
                    k = 1 + FIRST_PARAM_CELL + col
                    parts[k] = f" <mark>{parts[k].strip()}</mark> "
            line = "|".join(parts)
        out.append(line)
    return "\n".join(out) + ("\n" if markdown.endswith("\n") else "")


def fit_comparison(
    before: Identification, after: Identification, points: Sequence[np.ndarray]
) -> tuple[float, float]:
    """RMS distance (m) of the recorded points from the previous and the new model."""
    old, _ = model_rms(before.table, [float(v) for v in before.home], points)
    new, _ = model_rms(after.table, [float(v) for v in after.home], points)
    return old, new


def fit_residual(ident: Identification) -> float | None:
    """RMS of the axis fits' residuals (m): the scale below which the kinematics did not
    move, as far as the measurement can tell (None: exact axes, no fits)."""
    if not ident.fits:
        return None
    values = [f.rms_radial**2 + f.rms_plane**2 for f in ident.fits]
    values = [v for v in values if math.isfinite(v)]
    return math.sqrt(sum(values) / len(values)) if values else None


@dataclass(frozen=True)
class ChangeText:
    """What a change did, in the panel's words."""

    headline: str
    """One line for the status: the first change, FK movement, how many cells."""
    details: str
    """Markdown for the Conventions tab: every change, the kinematics, the cells."""
    cells: frozenset[tuple[int, int]]
    """Cells that changed (highlighted for a moment)."""
    moved_beyond_fits: bool
    """The kinematics moved by more than the fits' residuals: the fit to the measured
    points is worth comparing."""


def describe_change(before: Identification, after: Identification) -> ChangeText:
    """The convention change from ``before`` to ``after`` (same source)."""
    changes = convention_changes(before.conventions, after.conventions) or ["conventions"]
    fk = fk_difference(before.table, after.table)
    cells = changed_positions(before.table, after.table)
    cell_text = changed_cells(before.table, after.table)
    head = changes[0] + (f" (+{len(changes) - 1} more)" if len(changes) > 1 else "")
    kin = "another chain" if fk is None else f"FK moved {fk * MM_PER_M:.3f} mm"
    n_cells = (
        f"{len(cells)} cell{'s' if len(cells) != 1 else ''} changed"
        if cells
        else ("table unchanged")
    )
    headline = f"{head} · {kin} · {n_cells}"
    lines = ["**Last change**", *[f"- {c}" for c in changes]]
    if fk is None:
        lines.append("\nKinematics: a different chain (joint types changed).")
    else:
        lines.append(
            f"\nKinematics: max FK difference {fk * MM_PER_M:.3f} mm over {CHANGE_SAMPLES} "
            "random configurations."
        )
    if not cell_text:
        lines.append("Table: unchanged.")
    elif len(cell_text) > MAX_CHANGED_CELLS:
        more = len(cell_text) - MAX_CHANGED_CELLS
        lines.append("Table: " + ", ".join(cell_text[:MAX_CHANGED_CELLS]) + f" and {more} more.")
    else:
        lines.append("Table: " + ", ".join(cell_text) + ".")
    residual = fit_residual(after)
    beyond = fk is not None and residual is not None and fk > residual
    conditioning = conditioning_text(before, after)
    if conditioning and after.refinement is not None:  # a conditioning text needs one
        lines.append(conditioning)
        cond = after.refinement.uncertainty.condition_number
        if beyond and cond >= ILL_CONDITIONED:
            headline += f" · ill-conditioned table (condition number {fmt_count(cond)})"
    return ChangeText(headline, "\n".join(lines), frozenset(cells), beyond)


ILL_CONDITIONED = 1e4
"""Condition number (of the refinement's Jacobi-scaled Jacobian) from which the table is
called ill-conditioned: some combination of its parameters is fixed by the data
10,000 times more weakly than another, so the refinement can move the FK by more than
the residuals while fitting the points as well (a near-parallel pair taken as skew)."""


def conditioning_text(before: Identification, after: Identification) -> str:
    """Why the FK moved, when it did: the new table's condition number and predicted FK
    error (from the refinement's uncertainty), against the previous table's. Empty
    without a refinement."""
    ref, old = after.refinement, before.refinement
    if ref is None:
        return ""
    unc = ref.uncertainty
    cond, fk_rms = unc.condition_number, unc.fk_rms
    text = (
        f"Table conditioning: condition number {fmt_count(cond)}"
        + (f" (was {fmt_count(old.uncertainty.condition_number)})" if old is not None else "")
        + f"; predicted FK error {fmt_length(fk_rms, FINE_DECIMALS)} RMS"
        + (
            f" (was {fmt_length(old.uncertainty.fk_rms, FINE_DECIMALS)})"
            if old is not None and math.isfinite(old.uncertainty.fk_rms)
            else ""
        )
        + "."
    )
    if cond >= ILL_CONDITIONED:
        text += (
            f" Ill-conditioned (from {fmt_count(ILL_CONDITIONED)} on): the data fix some "
            "combination of the parameters only weakly, so the table can move the forward "
            "kinematics while fitting the recorded points as well."
        )
    return text


def fit_verdict(old: float, new: float) -> str:
    """Which table fits the measured points better, in one sentence (markdown)."""
    if abs(old - new) < FIT_TIE:
        better = "both fit them equally"
    else:
        better = (
            "the new table fits them better"
            if new < old
            else ("the previous table fits them better")
        )
    return (
        "The kinematics moved by more than the fit residuals. Recorded points from each "
        f"model (RMS): previous {old * MM_PER_M:.3f} mm, new {new * MM_PER_M:.3f} mm: "
        f"{better}."
    )


FIT_TIE = 1e-6
"""Fits within this (m, 1 um) of each other are reported as equal."""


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


def difference_markdown(comparison: NominalComparison | ModifiedComparison) -> str:
    """Identified minus nominal per row (mm, deg), and the forward-kinematics deviation.

    Five columns in either convention, so that the table fits the panel: a modified
    comparison's rows are labelled 1..n and F (the flange row), the columns being the
    modified row's a_{i-1}, alpha_{i-1}, d_i, theta_i (the caller's lead-in says so).
    """
    diff = comparison.difference.copy()
    diff[:, [0, 2]] *= MM_PER_M
    diff[:, [1, 3]] = np.degrees(diff[:, [1, 3]])
    labels = [str(i) for i in range(1, len(diff) + 1)]
    if isinstance(comparison, ModifiedComparison):
        labels[-1] = "F"  # the flange row, last
    lines = [
        "| i | Δa (mm) | Δalpha (deg) | Δd (mm) | Δtheta (deg) |",
        "|---:|---:|---:|---:|---:|",
    ]
    for label, row in zip(labels, diff, strict=True):
        lines.append(f"| {label} | " + " | ".join(f"{v + 0.0:+.4f}" for v in row) + " |")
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
    std = refined_std(ident) if convention != "modified" else None  # modified rows: other numbers
    return heading + table_markdown(
        table, highlight=highlight, warnings_by_row=warnings_by_row, std=std
    )


def nominal_difference_markdown(ident: Identification, convention: DHConvention) -> str:
    """Identified minus nominal in either convention (modified: with the flange row)."""
    if ident.comparison is None:
        return ""
    if convention == "standard":
        return difference_markdown(ident.comparison)
    comp = modified_comparison(ident)
    assert comp is not None
    return difference_markdown(comp)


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


def refined_std(ident: Identification) -> list[dict[str, float]] | None:
    """Per row the refined table's standard deviations (m, rad); None when not refined
    (the known-joint calibration's when it gave the table)."""
    ref = ident.known_joints or ident.refinement
    if ref is None:
        return None
    return [ref.row_std(i) for i in range(1, ident.table.n + 1)]


def refinement_markdown(ident: Identification) -> str:
    """The refinement's summary for the Tables tab (mm at the edge; empty: not refined)."""
    ref = ident.refinement
    if ref is None:
        return ""
    lines = [
        "| | |",
        "| :--- | ---: |",
        f"| the table's estimator | {ESTIMATOR_NAMES[ident.estimator]} |",
        f"| residual RMS | {ref.residual_rms * 1e3:.4f} mm "
        f"(geometric {ref.initial_residual_rms * 1e3:.4f} mm) |",
        f"| samples | {ref.samples} |",
        f"| iterations | {ref.iterations} |",
        f"| converged | {'yes' if ref.converged else '**no**'} |",
        f"| loss | {ref.loss} |",
        f"| downweighted | {ref.downweighted} |",
    ]
    hay = ref.hayati
    if hay is None:
        verdict = "not computed (no pair taken as parallel)"
    else:
        rows = ", ".join(str(r) for r in hay.rows)
        verdict = (
            f"{'Hayati' if hay.supported == 'hayati' else 'DH'} supported for rows {rows} "
            f"(chi2 {hay.chi2:.2f}, {hay.dof} dof, p = {hay.p_value:.3g})"
        )
    lines.append(f"| Hayati | {verdict} |")
    return "\n".join(lines) + "\n"


__all__ = [
    "CHANGE_SAMPLES",
    "MAX_CHANGED_CELLS",
    "ChangeText",
    "change_summary",
    "changed_cells",
    "convention_changes",
    "describe_change",
    "dh_markdown",
    "difference_markdown",
    "fit_comparison",
    "fit_quality_markdown",
    "fit_residual",
    "fit_verdict",
    "fk_difference",
    "fmt_angle",
    "fmt_length",
    "mark_cells",
    "modified_frames",
    "nominal_difference_markdown",
    "refined_std",
    "refinement_markdown",
    "relations_markdown",
    "shown_values",
    "warnings_markdown",
]
