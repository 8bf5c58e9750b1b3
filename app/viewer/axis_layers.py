"""The joint axes as arrows and the common normals between consecutive axes."""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layer_base import Layer, SceneScale, assign_changed, place
from dhscope.app.viewer.scene_style import (
    ARROW_HEAD_LENGTH,
    ARROW_HEAD_RADIUS,
    ARROW_SHAFT,
    AXIS_MARGIN,
    FAR_FRAME_FACTOR,
    LINE_PX,
    LINE_UNITS,
    NORMAL_COLOR,
    POINT_SIZE,
    joint_color,
    rgb_array,
)
from dhscope.identify.identification import Identification


def axis_segments(ident: Identification, scale: SceneScale) -> np.ndarray:
    """(n, 2, 3) start and end of each joint axis's arrow (m), spanning the robot.

    Each axis runs over the projection of the robot's bounding box and the frame
    origins near it (not a frame kilometres away) onto it, plus :data:`AXIS_MARGIN`
    of the extent at both ends; the head is at the positive end (the joint's
    direction).
    """
    near = [f.origin for f in ident.frames if scale.contains(f.origin, FAR_FRAME_FACTOR)]
    ref = np.concatenate([scale.corners, np.array(near).reshape(-1, 3)])
    margin = scale.size(AXIS_MARGIN)
    out = np.empty((len(ident.axes), 2, 3))
    for k, ax in enumerate(ident.axes):
        t = (ref - ax.point) @ ax.direction
        out[k, 0] = ax.point + (t.min() - margin) * ax.direction
        out[k, 1] = ax.point + (t.max() + margin) * ax.direction
    return out


class AxesLayer(Layer):
    """Each joint axis as a long arrow through its point, labelled ``axis j``."""

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the joint axes."""
        self._ensure_root()
        scale = self._scale_for(ident)
        segs = axis_segments(ident, scale)
        colors = np.array([joint_color(j) for j in range(1, len(ident.axes) + 1)], np.uint8)
        radii = {
            "shaft_radius": scale.size(ARROW_SHAFT),
            "head_radius": scale.size(ARROW_HEAD_RADIUS),
            "head_length": scale.size(ARROW_HEAD_LENGTH),
        }
        arrows = self._get_as("arrows", viser.ArrowsHandle)
        if arrows is not None and arrows.points.shape != segs.shape:
            # Another joint count: re-add, so that no client ever sees points and
            # colours of different lengths between two assignments.
            self._drop("arrows")
            arrows = None
        if arrows is None:
            self._keep(
                "arrows",
                self._scene.add_arrows(
                    self._name("arrows"),
                    points=segs,
                    colors=colors,
                    shaft_radius=radii["shaft_radius"],
                    head_radius=radii["head_radius"],
                    head_length=radii["head_length"],
                ),
            )
        else:
            arrows.points = segs
            arrows.colors = colors
            assign_changed(arrows, **radii)
        keep = {"arrows"}
        self._label_specs = [
            LabelSpec(f"axis{j}", f"axis {j} ({ax.joint_type})", segs[j - 1, 1].copy(), 2)
            for j, ax in enumerate(ident.axes, start=1)
        ]
        for j, ax in enumerate(ident.axes, start=1):
            if not self.draw_labels:
                break
            key = f"label{j}"
            keep.add(key)
            text = f"axis {j} ({ax.joint_type})"
            label = self._get(key)
            if label is None:
                self._keep(
                    key,
                    self._scene.add_label(
                        self._name(key), text, position=segs[j - 1, 1], anchor="bottom-center"
                    ),
                )
            else:
                place(label, segs[j - 1, 1])
                assign_changed(label, text=text)
        self._prune(keep)


class NormalsLayer(Layer):
    """Common normals between consecutive axes: segments between ``FrameStep.feet``.

    Meeting axes have a zero-length normal: the feet are also drawn as points,
    so that the intersection shows.
    """

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the common normals of the identification's frame steps."""
        self._ensure_root()
        scale = self._scale_for(ident)
        feet = [f.feet for f in ident.frames if f.feet is not None]
        if not feet:
            self._prune(set())
            return
        segs = np.array([[f1, f2] for f1, f2 in feet])
        pts = segs.reshape(-1, 3)
        color = rgb_array(NORMAL_COLOR)
        seg_handle = self._get_as("segments", viser.LineSegmentsHandle)
        if seg_handle is None:
            self._keep(
                "segments",
                self._scene.add_line_segments(
                    self._name("segments"),
                    points=segs,
                    colors=color,
                    thickness=LINE_PX,
                    thickness_units=LINE_UNITS,
                ),
            )
        else:
            seg_handle.points = segs
        feet_handle = self._get_as("feet", viser.PointCloudHandle)
        size = scale.size(POINT_SIZE) * 1.5
        if feet_handle is None:
            self._keep(
                "feet",
                self._scene.add_point_cloud(
                    self._name("feet"),
                    points=pts.astype(np.float32),
                    colors=color,
                    point_size=size,
                    point_shape="diamond",
                    precision="float32",
                ),
            )
        else:
            feet_handle.points = pts.astype(np.float32)
            assign_changed(feet_handle, point_size=size)
