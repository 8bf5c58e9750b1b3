"""The scene of the standard step-by-step construction (teach mode).

:class:`FrameStepper` draws only what the step is about: the two axes (spanning the
step, not the robot), the points and fits of their joints, the common normal, the
frame being built (large, magenta origin), the frames already built faded, the ghost
of the alternative rule that differs most, and for a parallel pair a translucent
strip of the equally valid common normals with a movable "where the normal sits"
origin. Its labels go through a :class:`~app.viewer.labels.LabelBoard` (one per
object, never two at one place); :meth:`FrameStepper.focus_points` is what the
camera frames. What a step is: :mod:`app.viewer.step_model`; its text:
:mod:`app.viewer.step_text`.
"""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.arrows import ArrowSet
from dhscope.app.viewer.camera import CameraView
from dhscope.app.viewer.construction import (
    FOCUS_MARGIN,
    ConstructionScene,
    add_faded_frames,
    add_step_axes,
    axis_span,
    step_arrows,
)
from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layers import (
    CENTRE_RADIUS,
    FRAME_AXES_LENGTH,
    FRAME_AXES_RADIUS,
    LINE_PX,
    LINE_UNITS,
    NORMAL_COLOR,
    POINT_SIZE,
    RGB,
    SceneScale,
    circle_points,
    joint_color,
)
from dhscope.app.viewer.step_model import (
    PHASE_MAX,
    Ghost,
    NormalShift,
    check_step,
    ghosts_for,
    motion_pose,
    normal_range,
    origin_ghost,
    shift_normal,
)
from dhscope.app.viewer.step_text import motion_label, motion_label_reserve, strip_label
from dhscope.identify.numbers import fmt_angle, fmt_length
from dhscope.identify.pipeline import Identification

GHOST_COLOR: RGB = (255, 175, 175)
"""The alternative the convention did not take: a pale red (x is red)."""

GHOST_SHAFT_PX = 3.0
"""The other x sign's arrow shaft (screen px)."""

FAR_COLOR: RGB = (255, 140, 0)
"""The pointer towards a frame kilometres away (the diagnosis layer's orange)."""

GHOST_ORIGIN_COLOR: RGB = (190, 190, 255)
"""The other placement of a parallel pair's origin: pale blue."""


STRIP_COLOR: RGB = (120, 160, 255)
"""The strip of equally valid common normals of a parallel pair."""

STRIP_OPACITY = 0.22
"""The strip is translucent: the axes and frames show through it."""

SITS_COLOR: RGB = (40, 90, 230)
"""The common normal moved by "where the normal sits"."""

STEP_LINE_PX = 4.0
"""The step's common normal (and its ghost and moved twin), in screen px: heavier than
the fitted lines (LINE_PX), as the line the step is about."""

FAR_POINTER = 0.5
"""The arrow towards a frame kilometres away is this fraction of the step's size long."""


class FrameStepper(ConstructionScene):
    """Owns the scene nodes of the step-by-step construction (teach mode) under ``root``.

    ``show`` rebuilds the step's static nodes only when the identification or the
    step changes; a phase change moves the animated frame and relabels it (a few
    property assignments and a label layout), so a play timer can call it every tick.
    ``relayout(view)`` places the labels for another camera view (call it when the
    camera moves). ``focus_points(ident, step)`` is what the camera should frame.
    """

    def __init__(self, scene: viser.SceneApi, root: str = "/stepper") -> None:
        super().__init__(scene, root)
        self._group: viser.FrameHandle | None = None
        self._span: tuple[float, float] = (0.0, 0.0)
        self.normal_offset = 0.0
        """Where the normal of a parallel pair sits: offset (m) along axis i+1."""
        self.shift: NormalShift | None = None
        """The last :meth:`set_normal_offset` result (None: not a parallel step)."""

    # -- bookkeeping ---------------------------------------------------------------

    @property
    def ghosts(self) -> tuple[Ghost, ...]:
        """The ghosts currently drawn."""
        names: dict[str, Ghost] = {"ghost_x": "x sign", "ghost_origin": "origin"}
        return tuple(g for key, g in names.items() if key in self._static)

    def _ensure_root(self) -> bool:
        made = super()._ensure_root()
        if made:
            self._group = None
        return made

    # -- what the step is about ---------------------------------------------------

    def _core_points(self, ident: Identification, step: int) -> np.ndarray:
        """The step's near objects (see :meth:`focus_points`), without pointer or axes."""
        n = len(ident.axes)
        fs = ident.frames[step]
        pts = [ident.frames[max(step - 1, 0)].origin, fs.origin]
        if fs.feet is not None:
            pts += list(fs.feet)
        joints = [1] if step == 0 else ([step] if step == n else [step, step + 1])
        for j in joints:
            fit = (ident.fits or (None,) * n)[j - 1]
            if fit is not None:
                pts.append(fit.points.min(axis=0))
                pts.append(fit.points.max(axis=0))
            else:
                pts.append(ident.axes[j - 1].point)
        ghost = origin_ghost(ident, step)
        if ghost is not None:
            pts.append(ghost.origin)
        near = [p for p in pts if self._near(ident, p)]
        return np.array(near if near else [ident.axes[max(step, 1) - 1].point], dtype=float)

    def _step_size(self, ident: Identification, step: int) -> float:
        """Size (m) of what the step is about: its drawing is scaled to it."""
        return self._focus_size(self._core_points(ident, step))

    def focus_points(self, ident: Identification, step: int) -> np.ndarray:
        """(N, 3) what ``step`` is about, for the camera to frame (m): the frames it
        moves between, the common normal's feet, the points of its joints, the ghost
        origin, the pointer to a frame kilometres away (not the frame itself), and
        the reach of the moving frame's axes."""
        check_step(ident, step)
        out = self._core_points(ident, step)
        size = self._focus_size(out)
        if not self._near(ident, ident.frames[step].origin):
            out = np.concatenate([out, self._far_tip(ident, step, size)[None]])
        length = self._moving_length(ident, size)
        return np.concatenate([out, out[:2] + length, out[:2] - length])

    # -- drawing -------------------------------------------------------------------

    def _add(self, key: str, handle: viser.SceneNodeHandle) -> viser.SceneNodeHandle:
        self._static[key] = handle
        return handle

    def _label(
        self, key: str, text: str, point: np.ndarray, priority: int, reserve: str = ""
    ) -> None:
        self._specs.append(LabelSpec(key, text, np.asarray(point, dtype=float), priority, reserve))

    def _build_static(self, ident: Identification, step: int, scale: SceneScale) -> None:
        group_name = f"{self._root_name}/step"
        if self._alive(self._group, group_name):
            self._group.remove()
        self._static.clear()
        self._specs = []
        self._group = self._scene.add_frame(group_name, show_axes=False)
        sc, n = self._scene, len(ident.axes)
        self.normal_offset, self.shift = 0.0, None

        def name(key: str) -> str:
            return f"{group_name}/{key}"

        focus = self.focus_points(ident, step)[:-4]
        size = self._step_size(ident, step)
        hi = [1] if step == 0 else ([step] if step == n else [step, step + 1])
        # The step's axes, spanning what the step shows (not the whole robot).
        segs_arr = np.array([axis_span(ident.axes[k - 1], focus, size) for k in hi])
        colors_hi = np.array([joint_color(k) for k in hi], np.uint8)
        self._add("axes_hi", add_step_axes(sc, name("axes_hi"), segs_arr, colors_hi, size))
        for k, seg in zip(hi, segs_arr, strict=True):
            self._label(f"axis{k}", f"axis {k} ({ident.axes[k - 1].joint_type})", seg[1], 2)

        # Points and fits of the step's joints.
        for k in hi:
            fit = (ident.fits or (None,) * n)[k - 1]
            if fit is None:
                continue
            color = joint_color(k)
            self._add(
                f"points{k}",
                sc.add_point_cloud(
                    name(f"points{k}"),
                    points=np.asarray(fit.points, dtype=np.float32),
                    colors=np.array(color, np.uint8),
                    point_size=scale.size(POINT_SIZE),
                    point_shape="circle",
                    precision="float32",
                ),
            )
            if fit.axis.joint_type == "R":
                self._add(
                    f"circle{k}",
                    sc.add_spline_catmull_rom(
                        name(f"circle{k}"),
                        points=circle_points(fit.axis.point, fit.axis.direction, fit.radius),
                        closed=True,
                        thickness=LINE_PX,
                        thickness_units=LINE_UNITS,
                        color=color,
                    ),
                )

        # Frames already built, faded; frame i-1 labelled (where the motion starts).
        length = scale.size(FRAME_AXES_LENGTH)
        built = [f for f in ident.frames[: max(step, 1)] if self._near(ident, f.origin)]
        if built:
            poses = [f.pose for f in built]
            self._add("built", add_faded_frames(sc, name("built"), poses, length))
        if step > 0 and self._near(ident, ident.frames[step - 1].origin):
            prev = ident.frames[step - 1]
            self._label("previous", f"frame {step - 1}", prev.origin, 3)
        fs = ident.frames[step]
        if step > 0:
            # Where the motion ends: frame i, faded (the moving frame lands on it).
            goal_length = self._moving_length(ident, size)
            self._add("target", add_faded_frames(sc, name("target"), [fs.pose], goal_length))
            if self._near(ident, fs.origin):
                self._label("target", f"frame {step} (goal)", fs.origin, 3)
        if not self._near(ident, fs.origin):
            self._far_pointer(ident, step, scale, size, name)

        rel = fs.relation
        if fs.feet is not None and all(self._near(ident, f) for f in fs.feet):
            self._add(
                "normal",
                sc.add_line_segments(
                    name("normal"),
                    points=np.array([fs.feet]),
                    colors=np.array(NORMAL_COLOR, np.uint8),
                    thickness=STEP_LINE_PX,
                    thickness_units=LINE_UNITS,
                ),
            )
            if rel is not None:
                self._label(
                    "relation",
                    f"common normal: {rel.kind}, {fmt_angle(rel.angle)}, "
                    f"{fmt_length(rel.distance)}",
                    0.5 * (fs.feet[0] + fs.feet[1]),
                    1,
                )
        ghosts = ghosts_for(ident, step)
        radius = length * FRAME_AXES_RADIUS
        if "x sign" in ghosts and fs.x_alternative is not None and self._near(ident, fs.origin):
            tip = fs.origin + self._moving_length(ident, size) * 1.1 * fs.x_alternative
            self._add(
                "ghost_x",
                ArrowSet(
                    sc,
                    name("ghost_x"),
                    np.array([[fs.origin, tip]]),
                    np.array(GHOST_COLOR, np.uint8),
                    shaft_px=GHOST_SHAFT_PX,
                    head_radius=radius * 2.5,
                    head_length=length * 0.25,
                ).group,
            )
            self._label("ghost_x", "other x sign", tip, 4)
        if rel is not None and rel.kind == "parallel" and fs.feet is not None:
            self._strip(ident, step, fs, size, name)
        ghost = origin_ghost(ident, step)
        if ghost is not None and self._near(ident, ghost.origin):
            foot = fs.feet[0] + (ghost.origin - fs.origin) if fs.feet is not None else ghost.origin
            self._add(
                "ghost_origin",
                sc.add_icosphere(
                    name("ghost_origin"),
                    radius=scale.size(CENTRE_RADIUS) * 1.5,
                    color=GHOST_ORIGIN_COLOR,
                    opacity=0.7,
                    position=ghost.origin,
                ),
            )
            self._add(
                "ghost_normal",
                sc.add_line_segments(
                    name("ghost_normal"),
                    points=np.array([[foot, ghost.origin]]),
                    colors=np.array(GHOST_ORIGIN_COLOR, np.uint8),
                    thickness=STEP_LINE_PX,
                    thickness_units=LINE_UNITS,
                ),
            )
            self._label(
                "ghost_origin",
                f"{ghost.rule} rule: d{step} = {fmt_length(ghost.d)}",
                ghost.origin,
                4,
            )

    def _strip(self, ident: Identification, step: int, fs, size: float, name) -> None:
        """The translucent strip of common normals between a parallel pair, and the
        movable normal ("where the normal sits")."""
        u = fs.z
        lo, hi = normal_range(ident, step, SceneScale.of(ident).extent)
        margin = FOCUS_MARGIN * size
        focus = self.focus_points(ident, step)[:-4]
        t = (focus - fs.origin) @ u
        lo, hi = max(lo, t.min() - margin), min(hi, t.max() + margin)
        self._span = (lo, hi)
        a, b = fs.feet
        verts = np.array([a + lo * u, a + hi * u, b + hi * u, b + lo * u], dtype=np.float32)
        self._add(
            "strip",
            self._scene.add_mesh_simple(
                name("strip"),
                vertices=verts,
                faces=np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32),
                color=STRIP_COLOR,
                opacity=STRIP_OPACITY,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            ),
        )
        # On the strip, away from the axes' ends and the origin.
        cost = shift_normal(ident, step, 0.0).cost
        self._label("strip", strip_label(cost), 0.5 * (a + b) + 0.7 * hi * u, 5)
        self._add(
            "normal_sits",
            self._scene.add_line_segments(
                name("normal_sits"),
                points=np.array([[a, b]]),
                colors=np.array(SITS_COLOR, np.uint8),
                thickness=STEP_LINE_PX,
                thickness_units=LINE_UNITS,
                visible=False,
            ),
        )

    def _far_pointer(
        self, ident: Identification, step: int, scale: SceneScale, size: float, name
    ) -> None:
        """Frame i lies kilometres away (a near-parallel pair taken as skew): an arrow
        from the last near frame towards it, labelled with the distance."""
        start = self._far_start(ident, step)
        dist = float(np.linalg.norm(ident.frames[step].origin - start))
        tip = self._far_tip(ident, step, size)
        self._add(
            "far",
            step_arrows(
                self._scene, name("far"), np.array([[start, tip]]), np.array(FAR_COLOR), size
            ).group,
        )
        self._label("far", f"frame {step} is {fmt_length(dist)} away this way", tip, 1)

    def _far_start(self, ident: Identification, step: int) -> np.ndarray:
        """Where the pointer to a far frame i starts: frame i-1, or when that is far
        too (the pair before was the skew one), axis i's fitted point."""
        if step > 0 and self._near(ident, ident.frames[step - 1].origin):
            return ident.frames[step - 1].origin
        return ident.axes[max(step, 1) - 1].point

    def _far_tip(self, ident: Identification, step: int, size: float) -> np.ndarray:
        """Tip of the arrow towards a far frame i: :data:`FAR_POINTER` of the step's size."""
        start = self._far_start(ident, step)
        away = ident.frames[step].origin - start
        return start + away / float(np.linalg.norm(away)) * FAR_POINTER * size

    def set_normal_offset(self, ident: Identification, step: int, offset: float) -> NormalShift:
        """Move the parallel pair's normal (and frame i's origin) by ``offset`` (m) along
        the axes: draws it, returns d_i, d_i+1 and the forward-kinematics change.

        Raises:
            ValueError: ``step`` is not a parallel pair.
        """
        shift = shift_normal(ident, step, offset)
        self.normal_offset, self.shift = float(offset), shift
        handle = self._static.get("normal_sits")
        fs = ident.frames[step]
        if isinstance(handle, viser.LineSegmentsHandle) and fs.feet is not None:
            u = fs.z
            handle.points = np.array([[fs.feet[0] + offset * u, fs.feet[1] + offset * u]])
            handle.visible = abs(offset) > 0.0
        return shift

    def show(
        self, ident: Identification, step: int, phase: float, view: CameraView | None = None
    ) -> None:
        """Show ``step`` of the construction of ``ident`` at animation ``phase`` in [0, 4].

        Args:
            ident: The identification.
            step: 0..n.
            phase: Animation phase.
            view: The camera view to lay the labels out for (None: the last one).

        Raises:
            ValueError: ``step`` outside 0..step_count(ident) - 1.
        """
        check_step(ident, step)
        phase = min(max(float(phase), 0.0), PHASE_MAX)
        self._ensure_root()
        scale = self._scales.get(ident)
        shown = self._shown
        rebuilt = False
        if (
            shown is None
            or shown[0] is not ident
            or shown[1] != step
            or not self._alive(self._group, f"{self._root_name}/step")
        ):
            self._build_static(ident, step, scale)
            self._shown = (ident, step)
            rebuilt = True
        pose = motion_pose(ident, step, phase)
        length = self._moving_length(ident, self._step_size(ident, step))
        self._show_moving(
            ident,
            pose,
            length,
            rebuilt=rebuilt,
            label=lambda: (motion_label(ident, step, phase), motion_label_reserve(ident, step)),
            view=view,
        )

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole construction."""
        self._ensure_root()
        if self._root is not None:  # made by _ensure_root
            self._root.visible = bool(visible)

    def remove(self) -> None:
        """Remove every node of the stepper (a later ``show`` draws it afresh)."""
        super().remove()
        self._group = None
        self.shift = None


__all__ = ["FAR_POINTER", "GHOST_COLOR", "GHOST_ORIGIN_COLOR", "FrameStepper"]
