"""The DH frames, riding the chain at the joint values shown."""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layer_base import Layer, put_frame, put_label
from dhscope.app.viewer.scene_style import (
    BASE_FRAME_SCALE,
    BASE_ORIGIN_COLOR,
    FAR_FRAME_FACTOR,
    FRAME_AXES_LENGTH,
    FRAME_ORIGIN_COLOR,
    LABEL_OFFSET,
)
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.identification import Identification


def riding_poses(ident: Identification, q: np.ndarray | None = None) -> np.ndarray:
    """(n+1, 4, 4) the identified frames carried by the joints to ``q`` (m).

    Frame i rides on link i: it moves by the identified chain's motion of frame i
    from the recording pose to ``q``, T_i(q) T_i(home)^-1 F_i, so that at ``q =
    home`` it is exactly the identified frame (also one of the paper's rules leaves
    a hair off a DH frame) and elsewhere it is where Robotics Toolbox's teach()
    would draw it. None: the recording pose.
    """
    frames = np.array([f.pose for f in ident.frames])
    if q is None:
        return frames
    q_arr = np.asarray(q, dtype=float).reshape(ident.table.n)
    home = np.asarray(ident.home, dtype=float)
    if np.array_equal(q_arr, home):
        return frames
    at_q, at_home = frame_poses(ident.table, q_arr), frame_poses(ident.table, home)
    return at_q @ np.linalg.inv(at_home) @ frames


class FramesLayer(Layer):
    """The DH frames (x red, y green, z blue), labelled, base larger, riding on the joints.

    At joint values q the frames follow the chain (:func:`riding_poses`), labels
    with them (each label is a child of its frame).
    """

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw frames 0..n of ``ident`` at joint values ``q`` (None: the recording pose)."""
        self._ensure_root()
        scale = self._scale_for(ident)
        length = scale.size(FRAME_AXES_LENGTH)
        poses = riding_poses(ident, q)
        keep: set[str] = set()
        self._label_specs = []
        for step in ident.frames:
            i = step.index
            key = f"frame{i}"
            keep.add(key)
            base = i == 0
            frame_len = length * (BASE_FRAME_SCALE if base else 1.0)
            put_frame(
                self,
                key,
                poses[i],
                axes_length=frame_len,
                origin_color=BASE_ORIGIN_COLOR if base else FRAME_ORIGIN_COLOR,
            )
            text = "frame 0 (base)" if base else f"frame {i}"
            if scale.contains(poses[i, :3, 3], FAR_FRAME_FACTOR):
                self._label_specs.append(LabelSpec(key, text, poses[i, :3, 3].copy(), 3))
            if self.draw_labels:
                # The label is a child of the frame: it follows it at no cost.
                offset = np.array([1.0, 1.0, 0.0]) * frame_len * LABEL_OFFSET
                put_label(self, f"{key}/label", text, offset)
            else:
                self._drop(f"{key}/label")
        self._prune(keep)
        self.poses = poses

    def frame_handle(self, i: int) -> viser.FrameHandle | None:
        """The handle of frame ``i`` (None if not drawn)."""
        return self._get_as(f"frame{i}", viser.FrameHandle)
