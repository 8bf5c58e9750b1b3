"""The scene of Craig's modified construction (the Step tab's "Modified").

:class:`ModifiedStepper` draws what the step is about (the axis the new frame goes
on, the frames built so far faded, the goal frame, the moving frame) with labels
through a :class:`~app.viewer.labels.LabelBoard`; it has the interface the
:class:`~app.viewer.choreography.SceneDirector` drives (``show``, ``focus_points``,
``relayout``, ``remove``). What a step is: :mod:`app.viewer.modified_step_model`.
"""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.camera import CameraView
from dhscope.app.viewer.construction import (
    ConstructionScene,
    add_faded_frames,
    add_step_axes,
    axis_span,
)
from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layers import FRAME_AXES_LENGTH, joint_color
from dhscope.app.viewer.modified_step_model import (
    check_modified_step,
    frame_name,
    modified_of,
    modified_pose,
)
from dhscope.app.viewer.modified_step_text import (
    modified_motion_label,
    modified_motion_label_reserve,
)
from dhscope.app.viewer.step_model import PHASE_MAX
from dhscope.identify.pipeline import Identification


class ModifiedStepper(ConstructionScene):
    """Owns the scene nodes of the modified construction under ``root``.

    The same interface as :class:`~app.viewer.step_scene.FrameStepper` for the director:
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
        check_modified_step(ident, step)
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
        check_modified_step(ident, step)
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


__all__ = ["ModifiedStepper"]
