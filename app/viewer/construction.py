"""What the two step-by-step constructions of the Step tab draw the same way.

The standard construction (:mod:`app.viewer.step_scene`, frame i on axis i+1) and the
modified one (:mod:`app.viewer.modified_step_scene`, frame i on axis i) build other
frames with other motions, but show them alike: the step's axes as arrows spanning
what the step is about, the frames already built faded, the goal frame faded, a
large frame moving from one to the other with its label, all sized to the step.
This module owns those pieces and the bookkeeping of the scene nodes
(:class:`ConstructionScene`); each construction says what its step is about.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeGuard

import numpy as np
import viser

from dhscope.app.viewer.arrows import ArrowSet
from dhscope.app.viewer.camera import CameraView
from dhscope.app.viewer.labels import LabelBoard, LabelSpec
from dhscope.app.viewer.layer_base import Node
from dhscope.app.viewer.layers import (
    FAR_FRAME_FACTOR,
    FRAME_AXES_LENGTH,
    FRAME_AXES_RADIUS,
    RGB,
    ScaleCache,
    place,
    rotation_wxyz,
)
from dhscope.app.viewer.scene_style import LINE_UNITS
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.identification import Identification

MOVING_ORIGIN_COLOR: RGB = (220, 0, 220)
"""Origin sphere of the animated frame: magenta, unlike every static frame."""

FADED_AXES: tuple[RGB, RGB, RGB] = ((255, 185, 185), (175, 225, 175), (180, 180, 255))
"""x, y, z of the frames already built: pale, so the frame being built stands out."""

FOCUS_MARGIN = 0.3
"""The step's axes reach this fraction of the step's size beyond what it shows."""

MOVING_FRACTION = 0.22
"""The frame being built: axes this fraction of the step's size, to stay readable
when the camera frames a wrist step of a few centimetres."""

MOVING_MIN, MOVING_MAX = 0.6, 3.0
"""... but between these multiples of the robot's frame size."""

STEP_SHAFT_PX = 4.0
"""The step's axis arrows' shafts (screen px): the heaviest lines of a step."""

STEP_HEAD_RADIUS = 0.009
"""Their heads' base radius (fraction of the step's size); each head is 3x as long."""

MIN_FOCUS = 0.03
"""Smallest step size (m) the drawing is scaled to."""

FADED_THICKNESS_PX = 2.0
"""Screen thickness (px) of the faded frames (built and goal)."""


def pale_frame_segments(pose: np.ndarray, length: float) -> np.ndarray:
    """(3, 2, 3) segments: the x, y, z axes of ``pose``, ``length`` long."""
    o = pose[:3, 3]
    return np.array([[o, o + length * pose[:3, c]] for c in range(3)])


def axis_span(axis: JointAxis, focus: np.ndarray, size: float) -> list[np.ndarray]:
    """The part of ``axis`` the step shows: from the first to the last of the ``focus``
    points along it, :data:`FOCUS_MARGIN` of the step's ``size`` beyond each."""
    t = (focus - axis.point) @ axis.direction
    margin = FOCUS_MARGIN * size
    return [
        axis.point + (t.min() - margin) * axis.direction,
        axis.point + (t.max() + margin) * axis.direction,
    ]


def add_step_axes(
    scene: viser.SceneApi, name: str, segments: np.ndarray, colors: np.ndarray, size: float
) -> viser.SceneNodeHandle:
    """The step's axes as arrows, their heads sized to the step's ``size``."""
    return step_arrows(scene, name, segments, colors, size).group


def step_arrows(
    scene: viser.SceneApi, name: str, segments: np.ndarray, colors: np.ndarray, size: float
) -> ArrowSet:
    """Arrows of a step (its axes, the pointer to a far frame): STEP_SHAFT_PX shafts,
    heads of STEP_HEAD_RADIUS of the step's ``size``."""
    head = STEP_HEAD_RADIUS * size
    return ArrowSet(
        scene,
        name,
        segments,
        colors,
        shaft_px=STEP_SHAFT_PX,
        head_radius=head,
        head_length=3 * head,
    )


def add_faded_frames(
    scene: viser.SceneApi, name: str, poses: Sequence[np.ndarray], length: float
) -> viser.SceneNodeHandle:
    """Frames drawn pale (:data:`FADED_AXES`): those already built, or the goal."""
    segs = np.concatenate([pale_frame_segments(p, length) for p in poses])
    colors = np.array([FADED_AXES[c] for _ in poses for c in range(3)], np.uint8)
    return scene.add_line_segments(
        name,
        points=segs,
        colors=np.repeat(colors[:, None, :], 2, axis=1),
        thickness=FADED_THICKNESS_PX,
        thickness_units=LINE_UNITS,
    )


class ConstructionScene:
    """The scene nodes of one construction under ``root``: the step's static nodes
    (``_static``, built by the subclass), the moving frame and the labels.

    Subclasses say what a step is about and build its nodes; this class keeps the
    handles alive, sizes the moving frame, moves and labels it, and lays the labels
    out for the camera.
    """

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        self._scene = scene
        self._root_name = "/" + root.strip("/")
        self._root: viser.FrameHandle | None = None
        self._moving: viser.FrameHandle | None = None
        self._static: dict[str, viser.SceneNodeHandle] = {}
        self._shown: tuple[Identification, int] | None = None
        self._scales = ScaleCache()
        self._board = LabelBoard(scene, f"{self._root_name}/labels")
        self._specs: list[LabelSpec] = []
        self.view: CameraView | None = None
        """The camera view labels are laid out for (None: labels at their points)."""
        self.moving_pose: np.ndarray | None = None
        """(4, 4) pose of the animated frame as last shown (float64)."""

    @property
    def root(self) -> str:
        """Name of the root node."""
        return self._root_name

    @property
    def labels(self) -> LabelBoard:
        """The step's labels."""
        return self._board

    @property
    def handles(self) -> dict[str, viser.SceneNodeHandle]:
        """Live handles by key: the step's static nodes, plus ``moving``."""
        out = dict(self._static)
        if self._moving is not None:
            out["moving"] = self._moving
        return out

    @property
    def label_texts(self) -> dict[str, str]:
        """Label key -> text as drawn (merged labels under their first key)."""
        return {p.keys[0]: p.text for p in self._board.placed}

    def _alive(self, handle: Node | None, name: str) -> TypeGuard[Node]:
        """Whether ``handle`` is the live node ``name`` (not removed behind our back)."""
        return handle is not None and self._scene.get_handle_by_name(name) is handle

    def _ensure_root(self) -> bool:
        """Make the root node if it is gone (True: made, everything under it forgotten)."""
        if self._alive(self._root, self._root_name):
            return False
        self._root = self._scene.add_frame(self._root_name, show_axes=False)
        self._moving = None
        self._static.clear()
        self._shown = None
        self._board.remove()
        return True

    def _near(self, ident: Identification, point: np.ndarray) -> bool:
        return self._scales.get(ident).contains(point, FAR_FRAME_FACTOR)

    @staticmethod
    def _focus_size(points: np.ndarray) -> float:
        return max(float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))), MIN_FOCUS)

    def _moving_length(self, ident: Identification, size: float) -> float:
        robot = self._scales.get(ident).size(FRAME_AXES_LENGTH)
        return min(max(MOVING_FRACTION * size, MOVING_MIN * robot), MOVING_MAX * robot)

    def _frame(self, name: str, pose: np.ndarray, length: float, origin: RGB) -> viser.FrameHandle:
        return self._scene.add_frame(
            name,
            axes_length=length,
            axes_radius=length * FRAME_AXES_RADIUS,
            origin_radius=length * FRAME_AXES_RADIUS * 2.5,
            origin_color=origin,
            wxyz=rotation_wxyz(pose[:3, :3]),
            position=pose[:3, 3],
        )

    def _show_moving(
        self,
        ident: Identification,
        pose: np.ndarray,
        length: float,
        *,
        rebuilt: bool,
        label: Callable[[], tuple[str, str]],
        view: CameraView | None,
    ) -> None:
        """Put the moving frame at ``pose`` (made afresh when the step was ``rebuilt``),
        label it with ``label()`` (text, widest text) when it is near, lay out labels."""
        wxyz, pos = rotation_wxyz(pose[:3, :3]), pose[:3, 3]
        moving_name = f"{self._root_name}/moving"
        if not self._alive(self._moving, moving_name) or rebuilt:
            if self._alive(self._moving, moving_name):
                self._moving.remove()
            self._moving = self._frame(moving_name, pose, length, MOVING_ORIGIN_COLOR)
        else:
            place(self._moving, pos, wxyz)
        self.moving_pose = pose
        specs = [s for s in self._specs if s.key != "moving"]
        if self._near(ident, pos):
            text, reserve = label()
            specs.append(LabelSpec("moving", text, pos.copy(), 0, reserve))
        self._specs = specs
        if view is not None:
            self.view = view
        self._board.set(self._specs, self.view)

    def set_text_scale(self, scale: float) -> None:
        """Label text ``scale`` times viser's 12 px (the Step tab's text size)."""
        self._board.scale = scale

    def relayout(self, view: CameraView) -> None:
        """Lay the labels out for ``view`` (the camera moved)."""
        self.view = view
        if self._shown is not None:
            self._board.set(self._specs, view)

    def remove(self) -> None:
        """Remove every node (a later ``show`` draws afresh)."""
        if self._alive(self._root, self._root_name):
            self._root.remove()
        self._root = self._moving = None
        self._board.remove()
        self._static.clear()
        self._specs = []
        self._shown = None
        self.moving_pose = None


__all__ = [
    "FADED_AXES",
    "FADED_THICKNESS_PX",
    "FOCUS_MARGIN",
    "MIN_FOCUS",
    "MOVING_FRACTION",
    "MOVING_MAX",
    "MOVING_MIN",
    "MOVING_ORIGIN_COLOR",
    "STEP_HEAD_RADIUS",
    "STEP_SHAFT_PX",
    "ConstructionScene",
    "add_faded_frames",
    "add_step_axes",
    "axis_span",
    "pale_frame_segments",
]
