"""Choreography of one tab's scene: where the camera goes, and labels that follow it.

The controller draws; this decides how the drawing is looked at:

* teach mode: when the step changes, the camera moves smoothly to frame the
  step's objects (:meth:`FrameStepper.focus_points`) left of the panel, and the
  step's labels are laid out for the view the camera is going to;
* the user orbits: the labels are laid out again for the new view (throttled);
* outside teach mode, the axes' and frames' labels go through one label board
  too (the layers do not draw their own), laid out after every redraw (frames ride
  on the joint sliders) and when the camera moves;
* after any redraw, if the robot's box left the view (a new source, a
  reclassified pair), the view is fitted again; ``fit_view`` is the button.

It owns a :class:`~app.viewer.camera.CameraDirector` and calls the stepper; it
never recomputes the identification. Its stepper calls are serialised by a lock:
camera reports arrive on viser's thread pool while the controller draws.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser

from dhscope.app.viewer.camera import CameraDirector, CameraView, frame_points
from dhscope.app.viewer.labels import LabelBoard, LabelSpec
from dhscope.app.viewer.layers import SceneLayers, SceneScale
from dhscope.app.viewer.step_model import NormalShift
from dhscope.identify.identification import Identification

RELAYOUT_SECONDS = 0.1
"""Labels are laid out again at most this often while the user orbits (and once more
when the camera comes to rest)."""

AIM_DIRECTION = np.array([-0.6, 0.9, -0.5])
"""Direction of view of a new tab: from the front-right, above (z up)."""


class StepConstruction(Protocol):
    """What the director drives: the standard construction (:class:`FrameStepper`) or
    Craig's (:class:`~app.viewer.modified_step_scene.ModifiedStepper`)."""

    view: CameraView | None
    """The camera view its labels were last laid out for (None: labels at their points)."""

    def focus_points(self, ident: Identification, step: int) -> np.ndarray:
        """The points the camera frames for ``step``."""
        ...

    def show(
        self, ident: Identification, step: int, phase: float, view: CameraView | None = None
    ) -> None:
        """Draw ``step`` at ``phase``."""
        ...

    def set_normal_offset(
        self, ident: Identification, step: int, offset: float
    ) -> NormalShift | None:
        """Slide a parallel pair's common normal (None: the construction has none)."""
        ...

    def relayout(self, view: CameraView) -> None:
        """Lay the labels out for ``view``."""
        ...

    def set_text_scale(self, scale: float) -> None:
        """Labels ``scale`` times viser's 12 px."""
        ...

    def remove(self) -> None:
        """Remove every node."""
        ...


class SceneDirector:
    """The camera and label choreography of one tab.

    Args:
        client: The tab.
        stepper: Its step-by-step construction.
        layers: Its scene layers (their scale is the robot's box).
    """

    def __init__(
        self, client: viser.ClientHandle, stepper: StepConstruction, layers: SceneLayers
    ) -> None:
        self._client = client
        self._stepper: StepConstruction = stepper
        self._layers = layers
        self.camera = CameraDirector(client)
        """Moves the camera."""
        self.camera.on_view = self._arrived
        self._lock = threading.RLock()
        self._framed: tuple[int, int] | None = None
        self._robot_key: tuple[float, ...] | None = None
        self._moving_until = 0.0
        self._last_layout = 0.0
        self._trailing: threading.Timer | None = None
        self.labels = LabelBoard(client.scene, "/dhscope/labels")
        """The axes' and frames' labels outside teach mode."""
        self.extra_labels: Callable[[], list[LabelSpec]] = list
        """More labels for that board (the side-by-side view's frames): one board, so
        that no two labels overlap."""
        layers.set_draw_labels(False)
        client.camera.on_update(self._camera_moved)

    # -- teach mode ----------------------------------------------------------------

    def draw_step(
        self,
        ident: Identification,
        step: int,
        phase: float,
        normal_offset: float | None = None,
    ) -> NormalShift | None:
        """Show ``step`` at ``phase``; frame it when it is a new step (or identification).

        Args:
            ident: The identification.
            step: 0..n.
            phase: Animation phase in [0, 4].
            normal_offset: For a parallel pair, where the normal sits (m along the
                axes from the chosen origin); None: where the convention put it.

        Returns:
            What moving the normal did (d_i, d_i+1, FK change), for a parallel step.
        """
        with self._lock:
            self.labels.remove()  # teach mode labels its own objects
            key = (id(ident), step)
            view = None
            if key != self._framed:
                self._framed = key
                view = frame_points(self._stepper.focus_points(ident, step), self.camera.view)
                self._moving_until = time.monotonic() + 1.0
                self.camera.move_to(view)
            self._stepper.show(ident, step, phase, view)
            if not 0 < step < len(ident.axes):  # the modified construction has step n+1
                return None
            rel = ident.frames[step].relation
            if rel is not None and rel.kind == "parallel":
                return self._stepper.set_normal_offset(ident, step, normal_offset or 0.0)
            return None

    def set_text_scale(self, scale: float) -> None:
        """Labels ``scale`` times viser's 12 px, in teach mode and out of it."""
        with self._lock:
            self._stepper.set_text_scale(scale)
            self.labels.scale = scale

    def use_stepper(self, stepper: StepConstruction) -> None:
        """Drive ``stepper`` from now on (the Standard / Modified switch: either
        construction, :mod:`app.viewer.modified_step_scene`); the other one's drawing goes
        and the next step shown is framed afresh."""
        with self._lock:
            if stepper is self._stepper:
                return
            self._stepper.remove()
            self._stepper = stepper
            self._framed = None

    def leave_step(self) -> None:
        """Teach mode off: the construction goes; the robot is framed again."""
        with self._lock:
            was = self._framed is not None
            self._stepper.remove()
            self._framed = None
        if was:
            self.fit_view()

    # -- views ---------------------------------------------------------------------

    def _robot_points(self) -> np.ndarray | None:
        scale: SceneScale | None = self._layers.scale
        return None if scale is None else scale.corners

    def aim(self) -> None:
        """First view of a tab: the robot from the front-right, above, left of the panel."""
        points = self._robot_points()
        if points is None:
            return
        centre = points.mean(axis=0)
        start = CameraView(position=centre - AIM_DIRECTION, look_at=centre)
        base = CameraView.of(self._client.camera)
        start = CameraView(
            position=start.position,
            look_at=start.look_at,
            fov=base.fov,
            width=base.width,
            height=base.height,
        )
        target = frame_points(points, start)
        self.camera.move_to(target, animate=False)
        self._robot_key = tuple(np.round(points.ravel(), 6))

    def fit_view(self, *, animate: bool = True) -> None:
        """The Fit view button: the whole robot, from the current direction."""
        points = self._robot_points()
        if points is not None:
            self.camera.fit(points, animate=animate)

    def after_draw(self) -> None:
        """After a redraw: refit when the robot changed and left the view (not while
        stepping: the step is framed)."""
        points = self._robot_points()
        if points is None:
            return
        key = tuple(np.round(points.ravel(), 6))
        with self._lock:
            if self._framed is None:
                specs = [*self._layers.label_specs(), *self.extra_labels()]
                self.labels.set(specs, self.camera.view)
            if key == self._robot_key:
                return
            self._robot_key = key
            if self._framed is not None:
                return
        self.camera.ensure_visible(points)

    def close(self) -> None:
        """The tab is gone: no more camera moves or label layouts."""
        self.camera.stop()
        with self._lock:
            self._framed = None
            if self._trailing is not None:
                self._trailing.cancel()

    # -- labels follow the camera -----------------------------------------------------

    @property
    def label_view(self) -> CameraView | None:
        """The camera view the labels on screen were last laid out for (teach mode's or
        inspect mode's), None before a layout: a label layout is only right on a page
        whose camera is this one (the browser tests wait for that before measuring)."""
        with self._lock:
            return self.labels.view if self._framed is None else self._stepper.view

    def _arrived(self, view: CameraView) -> None:
        with self._lock:
            self._moving_until = 0.0
            if self._framed is None:
                self.labels.layout(view)
            else:
                self._stepper.relayout(view)

    def _camera_moved(self, camera: viser.CameraHandle) -> None:
        if time.monotonic() < self._moving_until:
            return  # our own move reporting back: the layout is for where it goes
        now = time.monotonic()
        if now - self._last_layout >= RELAYOUT_SECONDS:
            self._relayout()
        if self._trailing is not None:
            self._trailing.cancel()
        self._trailing = threading.Timer(RELAYOUT_SECONDS, self._relayout)
        self._trailing.daemon = True
        self._trailing.start()

    def _relayout(self) -> None:
        self._last_layout = time.monotonic()
        try:
            view = self.camera.current()
        except Exception:  # the tab is gone
            return
        with self._lock:
            self.camera.forget_target()
            try:
                with self._client.atomic():
                    if self._framed is None:
                        self.labels.layout(view)
                    else:
                        self._stepper.relayout(view)
            except Exception:
                return


__all__ = ["SceneDirector"]
