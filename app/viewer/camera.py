"""The camera of one tab: what it sees, framing a set of points, smooth moves.

:class:`CameraView` is a pinhole camera (position, look-at, world up, vertical
field of view, canvas size) with the part of the canvas the GUI panel covers:
it projects world points to canvas pixels and back, for label placement
(:mod:`app.viewer.labels`) and for framing. :func:`frame_points` computes the
view that shows points in the *visible* part of the canvas (left of the panel),
keeping the current direction of view. :class:`CameraDirector` moves a client's
camera there smoothly (a short eased animation on its own thread) and says when
points are out of view (then the caller fits the view).

SI (m, rad) inside; pixels are CSS pixels of the canvas.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
import viser

PANEL_FRACTION = 0.3
"""Fraction of the canvas width under the GUI panel (docked right, "large"): at
1400x900 it starts at x = 1001 px (measured in Chromium), 28.5 % of the canvas; 0.3
keeps a margin. Framing and labels keep off it."""

FRAME_MARGIN = 0.15
"""Framed points fill the visible part of the canvas but this fraction of it."""

MOVE_SECONDS = 0.6
"""A camera move takes this long: quick, yet the eye can follow where it goes."""

MOVE_FPS = 30
"""Frames per second of a camera move."""

MIN_RADIUS = 0.02
"""Smallest radius (m) a framing zooms to: one point alone is shown 4 cm wide."""

DEFAULT_FOV = math.radians(75.0)
"""viser's (three.js's) default vertical field of view, before a client reports its own."""

DEFAULT_SIZE = (1400, 900)
"""Canvas size (px) assumed before a client reports its own."""


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class CameraView:
    """A perspective camera and the canvas it draws on."""

    position: np.ndarray
    """(3,) eye (m)."""
    look_at: np.ndarray
    """(3,) point looked at (m)."""
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    """(3,) world up (the viewer uses z up)."""
    fov: float = DEFAULT_FOV
    """Vertical field of view (rad)."""
    width: int = DEFAULT_SIZE[0]
    """Canvas width (px)."""
    height: int = DEFAULT_SIZE[1]
    """Canvas height (px)."""
    panel_fraction: float = PANEL_FRACTION
    """Fraction of the width at the right covered by the GUI panel."""

    @classmethod
    def of(cls, camera: viser.CameraHandle, panel_fraction: float = PANEL_FRACTION) -> CameraView:
        """The view of a client's camera as last reported (defaults before the first report)."""
        w, h = int(camera.image_width), int(camera.image_height)
        position = np.asarray(camera.position, dtype=float).copy()
        look_at = np.asarray(camera.look_at, dtype=float).copy()
        if np.allclose(position, look_at):  # nothing reported yet: viser's default eye
            position = look_at + np.array([3.0, 3.0, 3.0])
        fov = float(camera.fov)
        up = np.asarray(camera.up_direction, dtype=float)
        return cls(
            position=position,
            look_at=look_at,
            up=up if np.linalg.norm(up) > 0 else np.array([0.0, 0.0, 1.0]),
            fov=fov if fov > 0 else DEFAULT_FOV,
            width=w if w > 0 else DEFAULT_SIZE[0],
            height=h if h > 0 else DEFAULT_SIZE[1],
            panel_fraction=panel_fraction,
        )

    # -- basis ----------------------------------------------------------------------

    @property
    def forward(self) -> np.ndarray:
        """Unit direction of view."""
        return _unit(self.look_at - self.position)

    @property
    def right(self) -> np.ndarray:
        """Unit direction of the canvas's +x."""
        f = self.forward
        r = np.cross(f, self.up)
        if np.linalg.norm(r) < 1e-9:  # looking straight along up: any right will do
            r = np.cross(f, np.array([1.0, 0.0, 0.0]))
        return _unit(r)

    @property
    def screen_up(self) -> np.ndarray:
        """Unit direction of the canvas's -y (up on screen)."""
        return np.cross(self.right, self.forward)

    @property
    def visible_width(self) -> float:
        """Width (px) of the canvas left of the panel."""
        return self.width * (1.0 - self.panel_fraction)

    def pixels_per_metre(self, depth: float) -> float:
        """Pixels a metre spans at ``depth`` (m) in front of the eye."""
        return self.height / (2.0 * max(depth, 1e-9) * math.tan(self.fov / 2))

    # -- projection -----------------------------------------------------------------

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Canvas pixels (N, 2; x right, y down) and depths (N,) of world points (N, 3)."""
        p = np.asarray(points, dtype=float).reshape(-1, 3) - self.position
        depth = p @ self.forward
        scale = self.height / (2.0 * math.tan(self.fov / 2)) / np.maximum(depth, 1e-9)
        x = self.width / 2 + (p @ self.right) * scale
        y = self.height / 2 - (p @ self.screen_up) * scale
        return np.stack([x, y], axis=1), depth

    def unproject(self, pixel: np.ndarray, depth: float) -> np.ndarray:
        """The world point at canvas ``pixel`` (x, y) and ``depth`` (m) in front of the eye."""
        k = 1.0 / self.pixels_per_metre(depth)
        dx, dy = pixel[0] - self.width / 2, pixel[1] - self.height / 2
        return self.position + depth * self.forward + dx * k * self.right - dy * k * self.screen_up

    def in_view(self, points: np.ndarray, margin_px: float = 0.0) -> np.ndarray:
        """(N,) whether each point is in front of the eye and in the visible part."""
        px, depth = self.project(points)
        return (
            (depth > 0)
            & (px[:, 0] >= margin_px)
            & (px[:, 0] <= self.visible_width - margin_px)
            & (px[:, 1] >= margin_px)
            & (px[:, 1] <= self.height - margin_px)
        )


def frame_points(points: np.ndarray, view: CameraView, margin: float = FRAME_MARGIN) -> CameraView:
    """The view, looking the same way as ``view``, that shows ``points`` left of the panel.

    The points' bounding sphere fills the visible part of the canvas but ``margin``
    of it; the look-at point is shifted right by half the panel, so that the
    sphere's centre lands at the centre of the visible part, not under the panel.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, MIN_RADIUS)
    half_v = view.fov / 2
    half_h = math.atan(math.tan(half_v) * view.visible_width / view.height)
    distance = radius / math.sin(min(half_v, half_h)) / (1.0 - margin)
    forward = view.forward
    eye = centre - forward * distance
    aimed = replace(view, position=eye, look_at=centre)
    shift = (view.width / 2 - view.visible_width / 2) / aimed.pixels_per_metre(distance)
    return replace(aimed, position=eye + shift * aimed.right, look_at=centre + shift * aimed.right)


def _ease(t: float) -> float:
    """Smoothstep: starts and ends at rest."""
    t = min(max(t, 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


class CameraDirector:
    """Moves one client's camera: framing, fit view, smooth transitions.

    Args:
        client: The tab.
        panel_fraction: Fraction of the canvas under the panel.
    """

    def __init__(self, client: viser.ClientHandle, panel_fraction: float = PANEL_FRACTION) -> None:
        self._client = client
        self.panel_fraction = panel_fraction
        """Fraction of the canvas width under the panel."""
        self._lock = threading.Lock()
        self._move_id = 0
        self._target: CameraView | None = None
        self._stopped = False
        self.on_view: Callable[[CameraView], None] | None = None
        """Called with the view a move ends on (labels are laid out for it)."""

    @property
    def view(self) -> CameraView:
        """Where the camera is going (the last move's target), else where it is."""
        with self._lock:
            if self._target is not None:
                return self._target
        return CameraView.of(self._client.camera, self.panel_fraction)

    def stop(self) -> None:
        """Cancel any move and make later ones no-ops (the tab is gone)."""
        with self._lock:
            self._move_id += 1
            self._stopped = True

    def forget_target(self) -> None:
        """The user moved the camera: :attr:`view` is where it is, not where a move went."""
        with self._lock:
            self._target = None

    def current(self) -> CameraView:
        """The camera as the client last reported it."""
        return CameraView.of(self._client.camera, self.panel_fraction)

    def frame(self, points: np.ndarray, *, animate: bool = True) -> CameraView:
        """Move the camera to show ``points`` left of the panel (see :func:`frame_points`)."""
        target = frame_points(points, self.view)
        self.move_to(target, animate=animate)
        return target

    def fit(self, points: np.ndarray, *, animate: bool = True) -> CameraView:
        """The fit-view button: frame ``points`` (the robot) from the current direction."""
        return self.frame(points, animate=animate)

    def ensure_visible(self, points: np.ndarray, *, animate: bool = True) -> bool:
        """Frame ``points`` if any of them is out of view; True when the camera moved."""
        if bool(np.all(self.view.in_view(points))):
            return False
        self.frame(points, animate=animate)
        return True

    def move_to(self, target: CameraView, *, animate: bool = True) -> None:
        """Go to ``target``: at once, or eased over :data:`MOVE_SECONDS` on a thread
        (a newer move cancels an older one)."""
        with self._lock:
            if self._stopped:
                return
            self._move_id += 1
            move_id = self._move_id
            start = self._target
            self._target = target
        if start is None:
            start = self.current()
            if np.allclose(start.position, start.look_at):  # no report yet
                start = target
        if not animate:
            self._apply(target)
            self._done(target)
            return
        threading.Thread(
            target=self._animate, args=(start, target, move_id), daemon=True, name="dhscope-camera"
        ).start()

    def _apply(self, view: CameraView) -> None:
        if self._stopped:
            return
        camera = self._client.camera
        try:
            with self._client.atomic():
                camera.up_direction = tuple(view.up)
                # Position first: setting it moves look_at along (viser keeps the orientation).
                camera.position = tuple(view.position)
                camera.look_at = tuple(view.look_at)
        except Exception:  # the tab is gone
            return

    def _done(self, view: CameraView) -> None:
        if self.on_view is not None:
            self.on_view(view)

    def _animate(self, start: CameraView, target: CameraView, move_id: int) -> None:
        frames = max(int(MOVE_SECONDS * MOVE_FPS), 1)
        for k in range(1, frames + 1):
            with self._lock:
                if self._move_id != move_id:
                    return
            s = _ease(k / frames)
            view = replace(
                target,
                position=start.position + s * (target.position - start.position),
                look_at=start.look_at + s * (target.look_at - start.look_at),
            )
            self._apply(view)
            time.sleep(1.0 / MOVE_FPS)
        self._done(target)


__all__ = [
    "PANEL_FRACTION",
    "CameraDirector",
    "CameraView",
    "frame_points",
]
