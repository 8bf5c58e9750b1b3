"""Step-by-step construction of Craig's modified DH frames (the Step tab's "Modified").

The same identification as :mod:`app.viewer.stepper`, written the other way: step 0
is frame 0 (the same base frame), step i (1..n) moves frame i-1 onto frame i,
which sits **on axis i** (the standard frame i sits on axis i+1), and step n+1 is
the fixed flange row onto the last frame (the standard frame n). Each step plays
the four elementary motions of modified row i in Craig's order,

    A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i),

by :func:`identify.modified.modified_motion_pose` (phase k..k+1 plays motion k of
:data:`~identify.modified.CRAIG_MOTIONS`): the frames and rows come from
:func:`identify.modified.standard_to_modified` of the identified table, never
from a second identification.

:class:`ModifiedStepper` draws what the step is about (the axis the new frame goes
on, the frames built so far faded, the goal frame, the moving frame) with labels
through a :class:`~app.viewer.labels.LabelBoard`; it has the interface the
:class:`~app.viewer.choreography.SceneDirector` drives (``show``, ``focus_points``,
``relayout``, ``remove``). :func:`modified_step_blocks` is the Step tab's text,
:class:`ModifiedPlayer` plays it.
"""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.camera import CameraView
from dhscope.app.viewer.construction import (
    ZERO_MOTION,
    ConstructionScene,
    add_faded_frames,
    add_step_axes,
    axis_span,
    next_motion,
)
from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layers import FRAME_AXES_LENGTH, joint_color
from dhscope.app.viewer.stepper import (
    PHASE_MAX,
    Player,
    StepBlocks,
    _short,
    current_motion,
    motion_text,
    widest_motion_text,
)
from dhscope.identify.identification import Identification
from dhscope.identify.modified import (
    CRAIG_MOTIONS,
    ModifiedTable,
    modified_frame_poses,
    modified_motion_pose,
    standard_to_modified,
)
from dhscope.identify.numbers import fmt_angle, fmt_length

CRAIG_SYMBOLS: tuple[str, ...] = ("α", "a", "θ", "d")
"""How the four motions of :data:`~identify.modified.CRAIG_MOTIONS` are written."""

_STANDARD_INDEX: tuple[int, ...] = (3, 2, 0, 1)
"""Craig's motion k as the standard stepper's motion index (theta, d, a, alpha):
:func:`~app.viewer.stepper._short` writes 0 and 3 as angles."""

CRAIG_MARKS: tuple[tuple[float, str], ...] = (
    (0.0, "α"),
    (1.0, "a"),
    (2.0, "θ"),
    (3.0, "d"),
    (4.0, "✓"),
)
"""The Motion slider's marks in modified (the standard ones read θ, d, a, α)."""

_TABLES: dict[int, tuple[Identification, ModifiedTable, np.ndarray]] = {}
_TABLES_SIZE = 16


def modified_of(ident: Identification) -> tuple[ModifiedTable, np.ndarray]:
    """The modified table of ``ident`` and its frames 0..n and the last frame at the
    recording pose, (n+2, 4, 4) world poses (cached per identification)."""
    hit = _TABLES.get(id(ident))
    if hit is not None and hit[0] is ident:
        return hit[1], hit[2]
    table = standard_to_modified(ident.table)
    frames = modified_frame_poses(table, ident.home)
    if len(_TABLES) > _TABLES_SIZE:
        _TABLES.clear()
    _TABLES[id(ident)] = (ident, table, frames)
    return table, frames


def modified_step_count(ident: Identification) -> int:
    """Steps: frame 0, frames 1..n (one per axis), the flange row (n + 2)."""
    return len(ident.axes) + 2


def _check(ident: Identification, step: int) -> None:
    if not 0 <= step < modified_step_count(ident):
        raise ValueError(f"step {step} outside 0..{modified_step_count(ident) - 1}")


def is_flange_step(ident: Identification, step: int) -> bool:
    """Step n+1: the fixed flange row onto the last frame."""
    return step == len(ident.axes) + 1


def frame_name(ident: Identification, k: int) -> str:
    """How modified frame ``k`` is called (0..n, and ``F`` the last frame)."""
    return "F" if k == len(ident.axes) + 1 else str(k)


def modified_motion_values(ident: Identification, step: int) -> tuple[float, float, float, float]:
    """(alpha_{i-1}, a_{i-1}, theta_i, d_i) played by ``step`` at the recording pose
    (theta or d include the joint's value there, as :func:`modified_motion_pose`)."""
    _check(ident, step)
    if step == 0:
        return (0.0, 0.0, 0.0, 0.0)
    table, _ = modified_of(ident)
    a, alpha, d, theta = (float(v) for v in table.with_flange()[step - 1])
    if step <= table.n:
        if table.joint_types[step - 1] == "R":
            theta += float(ident.home[step - 1])
        else:
            d += float(ident.home[step - 1])
    return (alpha, a, theta, d)


def modified_motion_sizes(ident: Identification, step: int) -> tuple[float, float, float, float]:
    """|alpha|, |a|, |theta|, |d| of the step (Craig's order; zeros for step 0)."""
    alpha, a, theta, d = modified_motion_values(ident, step)
    return abs(alpha), abs(a), abs(theta), abs(d)


def modified_pose(ident: Identification, step: int, phase: float) -> np.ndarray:
    """(4, 4) pose of the animated frame: frame step-1 carried part way to frame step."""
    _check(ident, step)
    table, frames = modified_of(ident)
    if step == 0:
        return frames[0].copy()
    return modified_motion_pose(table, ident.home, step, min(max(phase, 0.0), PHASE_MAX))


def modified_motion_label(ident: Identification, step: int, phase: float) -> str:
    """The moving frame's label, as the standard one: ``α2 (1 of 4): 12.3 of 90.0 deg``;
    ``frame 2`` when done; ``frame 0 (base)`` on step 0."""
    _check(ident, step)
    if step == 0:
        return "frame 0 (base)"
    k = current_motion(phase)
    if k is None:
        return f"frame {frame_name(ident, step)}"
    full = modified_motion_values(ident, step)[k]
    done = min(max(phase - k, 0.0), 1.0) * full
    return motion_text(CRAIG_SYMBOLS[k], step, k, _short(done, full, _STANDARD_INDEX[k]))


def modified_motion_label_reserve(ident: Identification, step: int) -> str:
    """The widest :func:`modified_motion_label` of a step (its box is sized for it)."""
    if step == 0:
        return "frame 0 (base)"
    full = modified_motion_values(ident, step)
    return widest_motion_text(CRAIG_SYMBOLS, step, full, _STANDARD_INDEX)


def _next_motion(ident: Identification, step: int, phase: float) -> float | None:
    return next_motion(modified_motion_sizes(ident, step), phase)


class ModifiedPlayer(Player):
    """Play for the modified construction: Craig's motions, n + 2 steps."""

    def _count(self, ident: Identification) -> int:
        return modified_step_count(ident)

    def _next(self, ident: Identification, step: int, phase: float) -> float | None:
        return _next_motion(ident, step, phase)


# ----------------------------------------------------------------------------- text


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
    _check(ident, step)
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
    )


# ----------------------------------------------------------------------------- scene


class ModifiedStepper(ConstructionScene):
    """Owns the scene nodes of the modified construction under ``root``.

    The same interface as :class:`~app.viewer.stepper.FrameStepper` for the director:
    ``show(ident, step, phase, view)``, ``focus_points``, ``relayout``, ``remove``,
    ``set_normal_offset`` (no normal to move here: None).
    """

    def __init__(self, scene: viser.SceneApi, root: str = "/modified_stepper") -> None:
        super().__init__(scene, root)

    def _axis_of(self, ident: Identification, step: int) -> int:
        """The axis the step's goal frame is on (step 0: axis 1; F: axis n)."""
        return min(max(step, 1), len(ident.axes))

    def focus_points(self, ident: Identification, step: int) -> np.ndarray:
        """(N, 3) what the step is about: frames step-1 and step, the axis's points."""
        _check(ident, step)
        _, frames = modified_of(ident)
        k = self._axis_of(ident, step)
        pts = [frames[max(step - 1, 0)][:3, 3], frames[step][:3, 3]]
        fit = (ident.fits or (None,) * len(ident.axes))[k - 1]
        if fit is not None:
            pts += [fit.points.min(axis=0), fit.points.max(axis=0)]
        else:
            pts.append(ident.axes[k - 1].point)
        near = [p for p in pts if self._near(ident, p)] or [ident.axes[k - 1].point]
        out = np.array(near, dtype=float)
        length = self._moving_length(ident, self._focus_size(out))
        return np.concatenate([out, out[:2] + length, out[:2] - length])

    def _build(self, ident: Identification, step: int) -> None:
        for handle in self._static.values():
            handle.remove()
        self._static.clear()
        self._specs = []
        sc, group = self._scene, f"{self._root_name}/step"
        _, frames = modified_of(ident)
        scale = self._scales.get(ident)
        focus = self.focus_points(ident, step)[:-4]
        size = self._focus_size(focus)
        k = self._axis_of(ident, step)
        ax = ident.axes[k - 1]
        seg = np.array([axis_span(ax, focus, size)])
        colors = np.array([joint_color(k)], np.uint8)
        self._static["axis"] = add_step_axes(sc, f"{group}/axis", seg, colors, size)
        self._specs.append(LabelSpec("axis", f"axis {k} ({ax.joint_type})", seg[0, 1], 2))
        length = scale.size(FRAME_AXES_LENGTH)
        built = [f for f in frames[: max(step, 1)] if self._near(ident, f[:3, 3])]
        if built:
            self._static["built"] = add_faded_frames(sc, f"{group}/built", built, length)
        if step > 0:
            prev, goal = frames[step - 1], frames[step]
            if self._near(ident, prev[:3, 3]):
                self._specs.append(
                    LabelSpec("previous", f"frame {frame_name(ident, step - 1)}", prev[:3, 3], 3)
                )
            goal_length = self._moving_length(ident, size)
            self._static["target"] = add_faded_frames(sc, f"{group}/target", [goal], goal_length)
            if self._near(ident, goal[:3, 3]):
                self._specs.append(
                    LabelSpec("target", f"frame {frame_name(ident, step)} (goal)", goal[:3, 3], 3)
                )

    def show(
        self, ident: Identification, step: int, phase: float, view: CameraView | None = None
    ) -> None:
        """Show ``step`` of the modified construction at ``phase`` in [0, 4].

        Raises:
            ValueError: ``step`` outside 0..n+1.
        """
        _check(ident, step)
        phase = min(max(float(phase), 0.0), PHASE_MAX)
        self._ensure_root()
        rebuilt = self._shown is None or self._shown[0] is not ident or self._shown[1] != step
        if rebuilt:
            self._build(ident, step)
            self._shown = (ident, step)
        pose = modified_pose(ident, step, phase)
        length = self._moving_length(ident, self._focus_size(self.focus_points(ident, step)[:-4]))
        self._show_moving(
            ident,
            pose,
            length,
            rebuilt=rebuilt,
            label=lambda: (
                modified_motion_label(ident, step, phase),
                modified_motion_label_reserve(ident, step),
            ),
            view=view,
        )

    def set_normal_offset(self, ident: Identification, step: int, offset: float) -> None:
        """No movable normal in the modified construction (the standard one has it)."""
        return None


__all__ = [
    "CRAIG_MARKS",
    "CRAIG_MOTIONS",
    "CRAIG_SYMBOLS",
    "ModifiedPlayer",
    "ModifiedStepper",
    "frame_name",
    "is_flange_step",
    "modified_motion_label",
    "modified_motion_label_reserve",
    "modified_motion_sizes",
    "modified_motion_values",
    "modified_of",
    "modified_pose",
    "modified_step_blocks",
    "modified_step_count",
]
