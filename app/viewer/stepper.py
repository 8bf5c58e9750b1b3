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
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
import viser

from dhscope.app.viewer.layers import (
    ARROW_HEAD_LENGTH,
    ARROW_HEAD_RADIUS,
    ARROW_SHAFT,
    CENTRE_RADIUS,
    FRAME_AXES_LENGTH,
    FRAME_AXES_RADIUS,
    LINE_THICKNESS,
    NORMAL_COLOR,
    RGB,
    ScaleCache,
    SceneScale,
    axis_segments,
    joint_color,
    place,
    rotation_wxyz,
)
from dhscope.identify.dh import DHRow, row_between
from dhscope.identify.diagnostics import NEAR_PARALLEL_DIAGNOSE, diagnose, fmt_deg, fmt_mm
from dhscope.identify.kinematics import dh_matrices
from dhscope.identify.lines import PluckerLine
from dhscope.identify.pipeline import Identification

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

MOVING_ORIGIN_COLOR: RGB = (220, 0, 220)
"""Origin sphere of the animated frame: magenta, unlike every static frame."""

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
    return tuple(min(max(phase - k, 0.0), 1.0) for k in range(4))  # type: ignore[return-value]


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
    free, the other origin when the placement was (a parallel pair)."""
    _check_step(ident, step)
    if step == 0 or step == len(ident.axes):
        return ()
    fs = ident.frames[step]
    out: list[Ghost] = []
    if "x sign" in fs.free and fs.x_alternative is not None:
        out.append("x sign")
    if fs.origin_alternative is not None:
        out.append("origin")
    return tuple(out)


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


# ----------------------------------------------------------------------------- scene


class FrameStepper:
    """Owns the scene nodes of the step-by-step construction under ``root``.

    ``show`` rebuilds the step's static nodes only when the identification or
    the step changes; a phase change moves the animated frame and relabels it
    (a few property assignments), so a play timer can call it every tick.
    """

    def __init__(self, scene: viser.SceneApi, root: str = "/stepper") -> None:
        self._scene = scene
        self._root_name = "/" + root.strip("/")
        self._root: viser.FrameHandle | None = None
        self._group: viser.FrameHandle | None = None
        self._moving: viser.FrameHandle | None = None
        self._label: viser.LabelHandle | None = None
        self._static: dict[str, viser.SceneNodeHandle] = {}
        self._shown: tuple[Identification, int] | None = None
        self._scales = ScaleCache()
        self.moving_pose: np.ndarray | None = None
        """(4, 4) pose of the animated frame as last shown (float64)."""

    # -- bookkeeping ---------------------------------------------------------------

    @property
    def root(self) -> str:
        """Name of the stepper's root node."""
        return self._root_name

    @property
    def ghosts(self) -> tuple[Ghost, ...]:
        """The ghosts currently drawn."""
        names: dict[str, Ghost] = {"ghost_x": "x sign", "ghost_origin": "origin"}
        return tuple(g for key, g in names.items() if key in self._static)

    @property
    def handles(self) -> dict[str, viser.SceneNodeHandle]:
        """Live handles by key: the step's static nodes, plus ``moving`` and ``moving/label``."""
        out = dict(self._static)
        if self._moving is not None:
            out["moving"] = self._moving
        if self._label is not None:
            out["moving/label"] = self._label
        return out

    def _alive(self, handle: viser.SceneNodeHandle | None, name: str) -> bool:
        return handle is not None and self._scene.get_handle_by_name(name) is handle

    def _ensure_root(self) -> None:
        if not self._alive(self._root, self._root_name):
            self._root = self._scene.add_frame(self._root_name, show_axes=False)
            self._group = self._moving = self._label = None
            self._static.clear()
            self._shown = None

    # -- drawing -------------------------------------------------------------------

    def _add(self, key: str, handle: viser.SceneNodeHandle) -> None:
        self._static[key] = handle

    def _build_static(self, ident: Identification, step: int, scale: SceneScale) -> None:
        group_name = f"{self._root_name}/step"
        if self._alive(self._group, group_name):
            self._group.remove()  # type: ignore[union-attr]
        self._static.clear()
        self._group = self._scene.add_frame(group_name, show_axes=False)
        sc, n = self._scene, len(ident.axes)

        def name(key: str) -> str:
            return f"{group_name}/{key}"

        hi = [step] if step in (0, n) else [step, step + 1]
        hi = [max(k, 1) for k in hi]  # step 0 highlights axis 1
        segs = axis_segments(ident, scale)
        arrow = {
            "shaft_radius": scale.size(ARROW_SHAFT),
            "head_radius": scale.size(ARROW_HEAD_RADIUS),
            "head_length": scale.size(ARROW_HEAD_LENGTH),
        }
        dim = [k for k in range(1, n + 1) if k not in hi]
        if dim:
            self._add(
                "axes_dim",
                sc.add_arrows(
                    name("axes_dim"),
                    points=segs[[k - 1 for k in dim]],
                    colors=np.array(DIM_COLOR, np.uint8),
                    **arrow,
                ),
            )
        self._add(
            "axes_hi",
            sc.add_arrows(
                name("axes_hi"),
                points=segs[[k - 1 for k in hi]],
                colors=np.array([joint_color(k) for k in hi], np.uint8),
                **{k: v * HIGHLIGHT_SCALE for k, v in arrow.items()},
            ),
        )
        for k in hi:
            self._add(
                f"axis_label{k}",
                sc.add_label(name(f"axis_label{k}"), f"axis {k}", position=segs[k - 1, 1]),
            )

        length = scale.size(FRAME_AXES_LENGTH)
        radius = length * FRAME_AXES_RADIUS
        fs = ident.frames[step]
        if step > 0:
            prev = ident.frames[step - 1]
            self._add(
                "previous", self._frame(name("previous"), prev.pose, length, PREVIOUS_ORIGIN_COLOR)
            )
            self._add(
                "previous/label",
                sc.add_label(name("previous/label"), f"frame {step - 1}", anchor="top-right"),
            )
        self._add("target", self._frame(name("target"), fs.pose, length))
        self._add("target/label", sc.add_label(name("target/label"), f"frame {step}"))

        if fs.feet is not None:
            self._add(
                "normal",
                sc.add_line_segments(
                    name("normal"),
                    points=np.array([fs.feet]),
                    colors=np.array(NORMAL_COLOR, np.uint8),
                    thickness=scale.size(LINE_THICKNESS) * HIGHLIGHT_SCALE,
                ),
            )
        rel = fs.relation
        if rel is not None:
            where = 0.5 * (fs.feet[0] + fs.feet[1]) if fs.feet is not None else fs.origin
            self._add(
                "relation",
                sc.add_label(
                    name("relation"),
                    f"axes {step}-{step + 1}: {rel.kind}, {fmt_deg(rel.angle)}, "
                    f"{fmt_mm(rel.distance)}",
                    position=where,
                    anchor="top-center",
                ),
            )
        ghosts = ghosts_for(ident, step)
        if "x sign" in ghosts:
            tip = fs.origin + length * 1.2 * fs.x_alternative  # type: ignore[operator]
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
            # The arrows node sits at the identity: its points, and so this child
            # label's position, are in world coordinates.
            self._add(
                "ghost_x/label",
                sc.add_label(name("ghost_x/label"), "other x sign", position=tip),
            )
        if "origin" in ghosts:
            alt = fs.origin_alternative
            assert alt is not None
            l1 = PluckerLine.through(ident.axes[step - 1].point, ident.axes[step - 1].direction)
            self._add(
                "ghost_origin",
                sc.add_icosphere(
                    name("ghost_origin"),
                    radius=scale.size(CENTRE_RADIUS) * 1.5,
                    color=GHOST_ORIGIN_COLOR,
                    opacity=0.6,
                    position=alt,
                ),
            )
            self._add(
                "ghost_normal",
                sc.add_line_segments(
                    name("ghost_normal"),
                    points=np.array([[l1.foot(alt), alt]]),
                    colors=np.array(GHOST_ORIGIN_COLOR, np.uint8),
                    thickness=scale.size(LINE_THICKNESS),
                ),
            )
            self._add(
                "ghost_origin/label",
                sc.add_label(name("ghost_origin/label"), "other origin rule"),
            )

    def _frame(
        self, name: str, pose: np.ndarray, length: float, origin: RGB = (236, 236, 0)
    ) -> viser.FrameHandle:
        return self._scene.add_frame(
            name,
            axes_length=length,
            axes_radius=length * FRAME_AXES_RADIUS,
            origin_color=origin,
            wxyz=rotation_wxyz(pose[:3, :3]),
            position=pose[:3, 3],
        )

    def _motion_text(self, ident: Identification, step: int, phase: float) -> str:
        if step == 0:
            return "frame 0"
        if phase >= PHASE_MAX:
            return f"frame {step} reached"
        i = step
        row = recording_row(ident, i)
        k = min(int(max(phase, 0.0)), 3)
        s = motion_fractions(phase)[k]
        value, full, unit_fmt, what = {
            0: (s * row.theta, row.theta, fmt_deg, f"θ{i} about z{i - 1}"),
            1: (s * row.d, row.d, fmt_mm, f"d{i} along z{i - 1}"),
            2: (s * row.a, row.a, fmt_mm, f"a{i} along x{i}"),
            3: (s * row.alpha, row.alpha, fmt_deg, f"α{i} about x{i}"),
        }[k]
        return f"{k + 1}/4 {what}: {unit_fmt(value)} of {unit_fmt(full)}"

    def show(self, ident: Identification, step: int, phase: float) -> None:
        """Show ``step`` of the construction of ``ident`` at animation ``phase`` in [0, 4].

        Raises:
            ValueError: ``step`` outside 0..step_count(ident) - 1.
        """
        _check_step(ident, step)
        phase = min(max(float(phase), 0.0), PHASE_MAX)
        self._ensure_root()
        scale = self._scales.get(ident)
        shown = self._shown
        if (
            shown is None
            or shown[0] is not ident
            or shown[1] != step
            or not self._alive(self._group, f"{self._root_name}/step")
        ):
            self._build_static(ident, step, scale)
            self._shown = (ident, step)
        pose = motion_pose(ident, step, phase)
        wxyz, pos = rotation_wxyz(pose[:3, :3]), pose[:3, 3]
        length = scale.size(FRAME_AXES_LENGTH) * MOVING_SCALE
        moving_name = f"{self._root_name}/moving"
        if not self._alive(self._moving, moving_name):
            self._moving = self._scene.add_frame(
                moving_name,
                axes_length=length,
                axes_radius=length * FRAME_AXES_RADIUS,
                origin_color=MOVING_ORIGIN_COLOR,
                wxyz=wxyz,
                position=pos,
            )
            self._label = self._scene.add_label(
                f"{moving_name}/label", "", anchor="bottom-left", position=(0.0, 0.0, length)
            )
        else:
            place(self._moving, pos, wxyz)  # type: ignore[arg-type]
        text = self._motion_text(ident, step, phase)
        if self._label is not None and self._label.text != text:
            self._label.text = text
        self.moving_pose = pose

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole construction."""
        self._ensure_root()
        self._root.visible = bool(visible)  # type: ignore[union-attr]

    def remove(self) -> None:
        """Remove every node of the stepper (a later ``show`` draws it afresh)."""
        if self._alive(self._root, self._root_name):
            self._root.remove()  # type: ignore[union-attr]
        self._root = self._group = self._moving = self._label = None
        self._static.clear()
        self._shown = None
        self.moving_pose = None


__all__ = [
    "MOTIONS",
    "PHASE_MAX",
    "FrameStepper",
    "Ghost",
    "Motion",
    "ghosts_for",
    "landing_error",
    "motion_fractions",
    "motion_pose",
    "recording_row",
    "row_for_step",
    "step_count",
    "step_text",
]
