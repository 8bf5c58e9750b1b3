"""The Step tab's text for the modified construction (:mod:`app.viewer.modified_step_model`).

:func:`modified_step_blocks` writes a step as the standard text does
(:class:`~app.viewer.step_text.StepBlocks`), :func:`modified_motion_label` is the
moving frame's label (``α2 (1 of 4): 12.3 of 90.0 deg``). No viser.
"""

from __future__ import annotations

from dhscope.app.viewer.modified_step_model import (
    check_modified_step,
    frame_name,
    modified_motion_sizes,
    modified_motion_values,
    modified_of,
)
from dhscope.app.viewer.step_model import ZERO_MOTION, current_motion
from dhscope.app.viewer.step_text import (
    StepBlocks,
    motion_progress,
    motion_text,
    widest_motion_text,
)
from dhscope.app.viewer.step_transform import modified_factors, transform_markdown
from dhscope.identify.numbers import fmt_angle, fmt_length
from dhscope.identify.pipeline import Identification

CRAIG_SYMBOLS: tuple[str, ...] = ("α", "a", "θ", "d")
"""How the four motions of :data:`~identify.modified.CRAIG_MOTIONS` are written."""

_STANDARD_INDEX: tuple[int, ...] = (3, 2, 0, 1)
"""Craig's motion k as the standard stepper's motion index (theta, d, a, alpha):
:func:`~app.viewer.step_text.motion_progress` writes 0 and 3 as angles."""

CRAIG_MARKS: tuple[tuple[float, str], ...] = (
    (0.0, "α"),
    (1.0, "a"),
    (2.0, "θ"),
    (3.0, "d"),
    (4.0, "✓"),
)
"""The Motion slider's marks in modified (the standard ones read θ, d, a, α)."""


def modified_motion_label(ident: Identification, step: int, phase: float) -> str:
    """The moving frame's label, as the standard one: ``α2 (1 of 4): 12.3 of 90.0 deg``;
    ``frame 2`` when done; ``frame 0 (base)`` on step 0."""
    check_modified_step(ident, step)
    if step == 0:
        return "frame 0 (base)"
    k = current_motion(phase)
    if k is None:
        return f"frame {frame_name(ident, step)}"
    full = modified_motion_values(ident, step)[k]
    done = min(max(phase - k, 0.0), 1.0) * full
    return motion_text(CRAIG_SYMBOLS[k], step, k, motion_progress(done, full, _STANDARD_INDEX[k]))


def modified_motion_label_reserve(ident: Identification, step: int) -> str:
    """The widest :func:`modified_motion_label` of a step (its box is sized for it)."""
    if step == 0:
        return "frame 0 (base)"
    full = modified_motion_values(ident, step)
    return widest_motion_text(CRAIG_SYMBOLS, step, full, _STANDARD_INDEX)


def _row_cells(ident: Identification, step: int, phase: float) -> str:
    table, _ = modified_of(ident)
    a, alpha, d, theta = (float(v) for v in table.with_flange()[step - 1])
    k = current_motion(phase)
    cells = [fmt_angle(alpha), fmt_length(a), fmt_angle(theta), fmt_length(d)]
    shown = [f"**▶ {c}**" if j == k else c for j, c in enumerate(cells)]
    i = frame_name(ident, step)
    return "\n".join(
        [
            f"| row | α{step - 1} | a{step - 1} | θ{i} | d{i} |",
            "|---|---|---|---|---|",
            f"| {i} | " + " | ".join(shown) + " |",
        ]
    )


def modified_step_blocks(ident: Identification, step: int, phase: float = 0.0) -> StepBlocks:
    """The Step tab's text for the modified construction (lengths mm/m/km, angles deg)."""
    check_modified_step(ident, step)
    n = len(ident.axes)
    if step == 0:
        return StepBlocks(
            title=f"Step 0 of {n + 1}: the base frame (modified DH)",
            what=(
                "Frame 0 is the same base frame as in standard DH; its z is axis 1. "
                "Every next step puts frame i **on axis i** (standard DH puts it on "
                "axis i+1) and reads modified row i, (a_{i-1}, α_{i-1}, d_i, θ_i), off "
                "the move, in Craig's order: twist α and slide a along x_{i-1}, then "
                "turn θ and slide d along the new axis."
            ),
            why="",
            careful="",
            row="_Step 0 builds no row: frame 0 is where the chain starts._",
        )
    alpha, a, theta, d = modified_motion_values(ident, step)
    sizes = modified_motion_sizes(ident, step)
    p, i = step - 1, frame_name(ident, step)
    axis = f"axis {step}" if step <= n else f"the last frame (standard frame {n})"
    texts = [
        f"twist α{p} = {fmt_angle(alpha)} about x{p} (z{p} onto the direction of {axis})",
        f"slide a{p} = {fmt_length(a)} along x{p}",
        f"turn θ{i} = {fmt_angle(theta)} about the new z",
        f"slide d{i} = {fmt_length(d)} along it",
    ]
    k_now = current_motion(phase)
    lines = []
    for k, text in enumerate(texts):
        zero = " (nothing to do)" if sizes[k] <= ZERO_MOTION else ""
        lines.append(f"{k + 1}. **▶ {text}**{zero}" if k == k_now else f"{k + 1}. {text}{zero}")
    if step <= n:
        title = f"Step {step} of {n + 1}: frame {step}, on axis {step} (modified DH)"
        lead = (
            f"Frame {step} goes on axis {step} itself, where the common normal from axis "
            f"{step - 1} meets it; its x points along the normal towards axis {step + 1}. "
            f"Frame {p} moves onto it:"
        )
    else:
        title = f"Step {step} of {n + 1}: the flange row F (modified DH)"
        lead = (
            f"The fixed row F carries frame {n} (on axis {n}) to the last frame, where the "
            f"standard table's frame {n} is: the tracked point means the same in both."
        )
    home = float(ident.home[step - 1]) if step <= n else 0.0
    note = ""
    if home != 0.0:
        var = "θ" if ident.table.joint_types[step - 1] == "R" else "d"
        note = (
            f"\n\n_The motions play the row at the recording pose: the table takes joint "
            f"{step}'s value there off {var}._"
        )
    return StepBlocks(
        title=title,
        what=lead + "\n\n" + "\n".join(lines),
        why="",
        careful="",
        row=_row_cells(ident, step, phase) + note,
        transform=transform_markdown(step, modified_factors(ident, step)),
    )


# ----------------------------------------------------------------------------- scene


__all__ = [
    "CRAIG_MARKS",
    "CRAIG_SYMBOLS",
    "modified_motion_label",
    "modified_motion_label_reserve",
    "modified_step_blocks",
]
