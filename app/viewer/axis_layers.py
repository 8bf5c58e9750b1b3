"""The joint axes as arrows and the common normals between consecutive axes."""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.arrows import ArrowSet
from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layer_base import Layer, SceneScale, assign_changed, place
from dhscope.app.viewer.scene_style import (
    ARROW_HEAD_LENGTH,
    ARROW_HEAD_RADIUS,
    AXIS_MARGIN,
    AXIS_SHAFT_PX,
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

    _arrows: ArrowSet | None = None

    @property
    def arrows(self) -> ArrowSet | None:
        """The axes' arrows as last drawn (None before the first update)."""
        return self._arrows

    def _forget(self) -> None:
        self._arrows = None

    def node_names(self) -> tuple[str, ...]:
        """Names of every node the layer owns, the arrows' shafts and heads included."""
        inner = () if self._arrows is None else self._arrows.node_names()[1:]
        return (*super().node_names(), *inner)

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the joint axes."""
        self._ensure_root()
        scale = self._scale_for(ident)
        segs = axis_segments(ident, scale)
        colors = np.array([joint_color(j) for j in range(1, len(ident.axes) + 1)], np.uint8)
        head_radius = scale.size(ARROW_HEAD_RADIUS)
        head_length = scale.size(ARROW_HEAD_LENGTH)
        arrows = self._arrows
        if arrows is None or self._get("arrows") is not arrows.group:
            arrows = ArrowSet(
                self._scene,
                self._name("arrows"),
                segs,
                colors,
                shaft_px=AXIS_SHAFT_PX,
                head_radius=head_radius,
                head_length=head_length,
            )
            self._keep("arrows", arrows.group)
            self._arrows = arrows
        else:  # another joint count re-adds the heads (ArrowSet.update)
            arrows.update(segs, colors, head_radius=head_radius, head_length=head_length)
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
