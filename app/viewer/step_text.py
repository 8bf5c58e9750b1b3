"""The Step tab's text for the standard construction (:mod:`app.viewer.step_model`).

:func:`step_blocks` writes a step in three short blocks (what happens, with the
current motion marked; *Why*: the relation, the dual numbers, the tolerance test;
*Careful*: the diagnosis of a near-parallel pair) and its one-row DH table;
:func:`motion_label` is the moving frame's label (``θ2 (1 of 4): 12.3 of 45.0 deg``);
:func:`step_text` is the whole explanation in one markdown text. Lengths and angles
are written by :mod:`identify.numbers`. No viser.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from dhscope.app.viewer.step_model import (
    EXACTLY_PARALLEL,
    FK_SAME,
    LANDING_TOLERANCE,
    NORMAL_PROBE,
    ZERO_MOTION,
    NormalCost,
    NormalShift,
    NormalVerdict,
    check_step,
    current_motion,
    ghosts_for,
    landing_error,
    motion_fractions,
    motion_sizes,
    origin_ghost,
    recording_row,
)
from dhscope.app.viewer.step_transform import standard_factors, transform_markdown
from dhscope.identify.forms.dh import DHRow
from dhscope.identify.geometry.parallel_diagnostics import (
    NEAR_PARALLEL_DIAGNOSE,
    diagnose,
    fmt_deg,
    fmt_mm,
)
from dhscope.identify.numbers import FINE_DECIMALS, fmt_angle, fmt_length
from dhscope.identify.pipeline import Identification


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
    check_step(ident, step)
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


MOTION_SYMBOLS: tuple[str, ...] = ("θ", "d", "a", "α")
"""How the four motions are written."""


def motion_progress(value: float, full: float, k: int) -> str:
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


def motion_label(ident: Identification, step: int, phase: float) -> str:
    """The moving frame's label: ``θ2 (1 of 4): 12.3 of 45.0 deg``; ``frame 2`` when done;
    ``frame 0 (base)`` on step 0."""
    check_step(ident, step)
    if step == 0:
        return "frame 0 (base)"
    k = current_motion(phase)
    if k is None:
        return f"frame {step}"
    row = recording_row(ident, step)
    full = (row.theta, row.d, row.a, row.alpha)[k]
    done = motion_fractions(phase)[k] * full
    return motion_text(MOTION_SYMBOLS[k], step, k, motion_progress(done, full, k))


def motion_text(symbol: str, step: int, k: int, amount: str) -> str:
    """A moving frame's label during motion ``k`` (0-3) of ``step``: ``θ2 (1 of 4): 12.3
    of 45.0 deg`` (``amount``: what :func:`motion_progress` wrote). Both constructions' labels."""
    return f"{symbol}{step} ({k + 1} of 4): {amount}"


def widest_motion_text(
    symbols: Sequence[str], step: int, full: Sequence[float], kinds: Sequence[int]
) -> str:
    """The widest :func:`motion_text` of a step whose motions are ``full`` long (``kinds``:
    each motion's standard index, for :func:`motion_progress`): the label's box is sized for it."""
    texts = [
        motion_text(symbols[k], step, k, "-" + motion_progress(full[k], -full[k], kinds[k]))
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
    transform: str = ""
    """Markdown (collapsible): A_i, its four elementary factors and their product
    (:mod:`app.viewer.step_transform`); empty for step 0."""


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
    check_step(ident, step)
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
            transform=transform_markdown(step, standard_factors(ident, step)),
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
        transform=transform_markdown(step, standard_factors(ident, step)),
    )


# ----------------------------------------------------------------------------- the normal

VERDICT_COLORS: dict[NormalVerdict, str] = {
    "same robot": "#2b8a3e",
    "within the scatter": "#c77700",
    "another robot": "#c92a2a",
}
"""Colour of what moving the normal costs: green (nothing), amber (under the points'
scatter), red (more: another robot)."""


def fk_figure(change: float) -> str:
    """An FK change (m) for text, µm resolution: ``under 0.001 mm`` below :data:`FK_SAME`."""
    if change < FK_SAME:
        return f"under {fmt_length(FK_SAME, FINE_DECIMALS)}"
    return fmt_length(change, FINE_DECIMALS)


def normal_cost_markdown(step: int, shift: NormalShift) -> str:
    """What "where the normal sits" did, for the Step tab: d_i, d_i+1 and the forward
    kinematics change, measured over random configurations, coloured by its verdict.
    Before the normal is moved, what moving it :data:`NORMAL_PROBE` would cost."""
    cost = shift.cost
    head = f"d{step} = {fmt_length(shift.d)}, d{step + 1} = {fmt_length(shift.d_next)}"
    apart = f"the axes are {fmt_angle(cost.angle)} apart"
    scatter = f"the points' scatter is {fmt_length(cost.scatter, FINE_DECIMALS)}"
    verdict: NormalVerdict
    if cost.angle <= EXACTLY_PARALLEL:
        verdict = "same robot"
        said = (
            f"forward kinematics unchanged ({fk_figure(cost.fk_change)}): the axes are "
            "exactly parallel"
        )
    elif shift.offset == 0.0:
        probe = cost.probe_change
        if probe <= FK_SAME:
            verdict = "same robot"
        else:
            verdict = "within the scatter" if probe <= cost.scatter else "another robot"
        said = (
            f"moving the normal {fmt_length(NORMAL_PROBE)} changes the forward kinematics by "
            f"{fk_figure(probe)} ({apart}; {scatter})"
        )
    else:
        verdict = cost.verdict
        figure = fk_figure(cost.fk_change)
        if verdict == "same robot":
            said = f"forward kinematics unchanged to {figure} ({apart}; {scatter})"
        elif verdict == "within the scatter":
            said = (
                f"forward kinematics moves by {figure} ({apart}; {scatter}): only one of "
                "these normals is exact, but no recording tells them apart"
            )
        else:
            said = (
                f"forward kinematics moves by {figure}, more than the points' scatter "
                f"({fmt_length(cost.scatter, FINE_DECIMALS)}): {apart}, not parallel, and "
                "this table is another robot"
            )
    color = VERDICT_COLORS[verdict]
    return f'{head}; <span style="color:{color}"><b>{said}</b></span>.'


def strip_label(cost: NormalCost) -> str:
    """The label on the strip of common normals: for exactly parallel axes every line
    there is one; for a near-parallel pair, what a normal moved along it costs."""
    if cost.angle <= EXACTLY_PARALLEL:
        return "every line here is a common normal"
    return (
        f"nearly parallel ({fmt_angle(cost.angle)}): a normal moved "
        f"{fmt_length(NORMAL_PROBE)} moves the robot {fk_figure(cost.probe_change)}"
    )


__all__ = [
    "MOTION_SYMBOLS",
    "VERDICT_COLORS",
    "StepBlocks",
    "fk_figure",
    "motion_label",
    "motion_label_reserve",
    "motion_progress",
    "motion_text",
    "normal_cost_markdown",
    "step_blocks",
    "step_row_markdown",
    "step_text",
    "strip_label",
    "widest_motion_text",
]
