"""Label placement: one readable label per object, never two at one place.

viser draws a label as a screen-space text box (a 12 px font in a white box)
at a world point; two labels at nearby points print over each other ("other
fxsign1"). A :class:`LabelBoard` owns a set of labels (key, text, the world
point they describe) and lays them out for a :class:`~app.viewer.camera.CameraView`:

* labels of one place (points within :data:`MERGE_DISTANCE`) are merged into
  one ("frame 0 / θ1 (1 of 4)..."), a text another contains said once;
* each label, most important first, takes the first free place among its
  point's corner and rings of candidates around it, inside the part of the
  canvas left of the panel; a label set off its point gets a thin leader line
  back to it.

Box sizes are estimated from the text (:func:`label_box`, a little wider than
the browser's DejaVu/system sans at 12 px), so that estimated boxes apart
means drawn boxes apart. SI inside; pixels are canvas CSS pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeGuard, TypeVar

import numpy as np
import viser

from dhscope.app.viewer.camera import CameraView
from dhscope.app.viewer.scene_style import LINE_UNITS

CHAR_PX = 7.6
"""Estimated advance of one character at viser's 12 px label font (DejaVu Sans
averages ~6.9 px, digits 7.6 px): an over-estimate keeps boxes apart."""

BOX_PAD_PX = 6.0
"""Padding of a label's white box around the text (viser: 0.2 line heights), plus slack."""

LINE_PX = 17.0
"""Height of one line of label text with its box (px)."""

GAP_PX = 3.0
"""Least gap between two label boxes (px)."""

CORNER_PX = 6.0
"""A label at its point sits this far up-right of it (px), as a tag does."""

MERGE_DISTANCE = 1e-6
"""Labels of points closer than this (m) describe one place (frame i-1 and the moving
frame before it moves) and become one label; labels of different places that only
look close from this side are set apart instead."""

RING_RADII_PX: tuple[float, ...] = (34.0, 60.0, 90.0, 125.0, 165.0, 210.0)
"""Distances (px) of the candidate places around a label's point, nearest first."""

RING_DIRECTIONS = 16
"""Candidate places per ring."""

EDGE_PX = 6.0
"""Labels keep this far from the canvas's edges and the panel (px)."""

LEADER_COLOR = (90, 90, 90)
"""Leader lines from a label set off its point back to the point."""

LEADER_THICKNESS_PX = 1.5
"""Leader line thickness (screen px)."""

_Node = TypeVar("_Node", bound=viser.SceneNodeHandle)
"""One kind of viser scene node."""


def label_box(text: str, scale: float = 1.0) -> tuple[float, float]:
    """Estimated (width, height) in px of viser's box around ``text`` at ``scale`` times
    the 12 px font (the Step tab's text size)."""
    lines = text.split("\n")
    width = max(len(line) for line in lines) * CHAR_PX + BOX_PAD_PX
    return width * scale, LINE_PX * len(lines) * scale


@dataclass(frozen=True)
class LabelSpec:
    """A label to place."""

    key: str
    """Name of the label under the board's root (unique)."""
    text: str
    """What it says."""
    point: np.ndarray
    """(3,) the world point it describes (m)."""
    priority: int = 0
    """Lower is placed first (gets the place nearest its point)."""
    reserve: str = ""
    """Text as wide as the label can get (e.g. a motion's full value), to size its box."""


@dataclass(frozen=True)
class Placed:
    """Where a label went."""

    keys: tuple[str, ...]
    """The specs merged into it (first: the node's key)."""
    text: str
    """Its text."""
    position: np.ndarray
    """(3,) world position of the box's centre (m)."""
    point: np.ndarray
    """(3,) the point it describes (m)."""
    rect: tuple[float, float, float, float]
    """(x0, y0, x1, y1) estimated box on the canvas (px)."""
    leader: bool
    """The box was set off its point: a leader line joins them."""


_ANGLES = 2 * np.pi * np.arange(RING_DIRECTIONS) / RING_DIRECTIONS - np.pi / 4
_RING_R = np.repeat(np.array(RING_RADII_PX), RING_DIRECTIONS)
_RING_C = np.tile(np.cos(_ANGLES), len(RING_RADII_PX))
_RING_S = np.tile(np.sin(_ANGLES), len(RING_RADII_PX))
# The ring candidates (radius, cos, sin): the box's near edge at distance r from the
# point, in RING_DIRECTIONS directions, nearest ring first.


def _outside_many(rects: np.ndarray, view: CameraView) -> np.ndarray:
    """Area (px^2) of each (x0, y0, x1, y1) rect outside the visible canvas."""
    x0, y0 = EDGE_PX, EDGE_PX
    x1, y1 = view.visible_width - EDGE_PX, view.height - EDGE_PX
    w, h = rects[:, 2] - rects[:, 0], rects[:, 3] - rects[:, 1]
    iw = np.clip(np.minimum(rects[:, 2], x1) - np.maximum(rects[:, 0], x0), 0, None)
    ih = np.clip(np.minimum(rects[:, 3], y1) - np.maximum(rects[:, 1], y0), 0, None)
    return w * h - iw * ih


def layout_labels(specs: Sequence[LabelSpec], view: CameraView, scale: float = 1.0) -> list[Placed]:
    """Merge labels of coinciding points and give each a free place (see the module);
    boxes are ``scale`` times the 12 px font's."""
    if not specs:
        return []
    order = sorted(range(len(specs)), key=lambda k: (specs[k].priority, k))
    points = np.array([s.point for s in specs], dtype=float)
    px, depth = view.project(points)
    groups: list[list[int]] = []
    for k in order:
        for g in groups:
            if float(np.linalg.norm(points[g[0]] - points[k])) < MERGE_DISTANCE:
                g.append(k)
                break
        else:
            groups.append([k])
    placed: list[Placed] = []
    rects: list[tuple[float, float, float, float]] = []
    for g in groups:
        head = specs[g[0]]
        parts: list[str] = []
        for k in g:  # "frame 2" and "frame 2 (goal)" at one place: say it once
            t = specs[k].text
            if any(t in p for p in parts):
                continue
            parts = [p for p in parts if p not in t] + [t]
        text = " / ".join(parts)
        wide = " / ".join(specs[k].reserve or specs[k].text for k in g)
        w, h = label_box(max(text, wide, key=len), scale)
        ax, ay = px[g[0]]
        d = float(depth[g[0]])
        if d <= 0:  # behind the eye: leave it at its point (viser hides it)
            placed.append(
                Placed(
                    tuple(specs[k].key for k in g),
                    text,
                    head.point,
                    head.point,
                    (0.0, 0.0, 0.0, 0.0),
                    False,
                )
            )
            continue
        # Candidates: the tag corner, then rings around the point, nearest first.
        centres = np.empty((1 + len(_RING_R), 2))
        centres[0] = (ax + CORNER_PX + w / 2, ay - CORNER_PX - h / 2)
        centres[1:, 0] = ax + _RING_C * (_RING_R + w / 2 * np.abs(_RING_C))
        centres[1:, 1] = ay - _RING_S * (_RING_R + h / 2 * np.abs(_RING_S))
        rect_c = np.stack(
            [
                centres[:, 0] - w / 2,
                centres[:, 1] - h / 2,
                centres[:, 0] + w / 2,
                centres[:, 1] + h / 2,
            ],
            axis=1,
        )
        cost = 100.0 * _outside_many(rect_c, view)
        if rects:
            placed_r = np.array(rects)
            ow = (
                np.minimum(rect_c[:, None, 2], placed_r[None, :, 2])
                - np.maximum(rect_c[:, None, 0], placed_r[None, :, 0])
                + GAP_PX
            )
            oh = (
                np.minimum(rect_c[:, None, 3], placed_r[None, :, 3])
                - np.maximum(rect_c[:, None, 1], placed_r[None, :, 1])
                + GAP_PX
            )
            cost = cost + 10.0 * (np.clip(ow, 0, None) * np.clip(oh, 0, None)).sum(axis=1)
        free = np.flatnonzero(cost == 0.0)
        pick = int(free[0]) if len(free) else int(np.argmin(cost))
        best = (float(centres[pick, 0]), float(centres[pick, 1]))
        cands = [(float(centres[0, 0]), float(centres[0, 1]))]
        cx, cy = best
        rect = (cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2)
        rects.append(rect)
        leader = (cx, cy) != cands[0]
        position = view.unproject(np.array([cx, cy]), d)
        placed.append(
            Placed(tuple(specs[k].key for k in g), text, position, head.point, rect, leader)
        )
    return placed


class LabelBoard:
    """The labels of one drawing under ``root``, laid out together.

    ``set(specs)`` says what to label; ``layout(view)`` places the labels for a
    camera (call it again when the camera moves). Without a view, labels sit at
    their points. Labels are ``center-center`` anchored nodes ``{root}/{key}``;
    leader lines are one line-segments node ``{root}/leaders``.
    """

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        self._scene = scene
        self._root_name = "/" + root.strip("/")
        self._specs: list[LabelSpec] = []
        self._labels: dict[str, viser.LabelHandle] = {}
        self._leaders: viser.LineSegmentsHandle | None = None
        self.placed: list[Placed] = []
        """The layout last applied."""
        self.view: CameraView | None = None
        """The view last laid out for."""
        self._scale = 1.0

    @property
    def scale(self) -> float:
        """Label text size, times viser's 12 px (a projector wants more)."""
        return self._scale

    @scale.setter
    def scale(self, scale: float) -> None:
        if scale != self._scale:
            self._scale = float(scale)
            for handle in self._labels.values():
                handle.font_screen_scale = self._scale
            self.layout(self.view)

    @property
    def root(self) -> str:
        """Name of the board's root node."""
        return self._root_name

    def _alive(self, handle: _Node | None, name: str) -> TypeGuard[_Node]:
        """Whether ``handle`` is the live node ``name`` (not removed behind our back)."""
        return handle is not None and self._scene.get_handle_by_name(name) is handle

    def set(self, specs: Sequence[LabelSpec], view: CameraView | None = None) -> None:
        """Label ``specs`` (replacing the previous set) and lay them out for ``view``
        (None: the last view)."""
        self._specs = list(specs)
        self.layout(view or self.view)

    def layout(self, view: CameraView | None) -> None:
        """Place the labels for ``view`` (None: each at its point, unmerged)."""
        self.view = view
        if view is None:
            placed = [
                Placed((s.key,), s.text, s.point, s.point, (0.0, 0.0, 0.0, 0.0), False)
                for s in self._specs
            ]
        else:
            placed = layout_labels(self._specs, view, self._scale)
        keep: set[str] = set()
        for p in placed:
            key = p.keys[0]
            keep.add(key)
            name = f"{self._root_name}/{key}"
            handle = self._labels.get(key)
            if not self._alive(handle, name):
                self._labels[key] = self._scene.add_label(
                    name,
                    p.text,
                    position=p.position,
                    anchor="center-center",
                    font_screen_scale=self._scale,
                )
            else:
                assert handle is not None
                if handle.text != p.text:
                    handle.text = p.text
                if not np.allclose(handle.position, p.position, rtol=0.0, atol=1e-9):
                    handle.position = p.position
        for key in [k for k in self._labels if k not in keep]:
            handle = self._labels.pop(key)
            if self._alive(handle, f"{self._root_name}/{key}"):
                handle.remove()
        self._draw_leaders([p for p in placed if p.leader], view)
        self.placed = placed

    def _draw_leaders(self, placed: list[Placed], view: CameraView | None) -> None:
        name = f"{self._root_name}/leaders"
        if not placed or view is None:
            if self._alive(self._leaders, name):
                self._leaders.remove()
            self._leaders = None
            return
        segs = []
        for p in placed:
            # To the nearest point of the box's edge, so the line never crosses the text.
            x0, y0, x1, y1 = p.rect
            apx, depth = view.project(p.point[None])
            ax, ay = apx[0]
            ex, ey = min(max(ax, x0), x1), min(max(ay, y0), y1)
            segs.append([p.point, view.unproject(np.array([ex, ey]), float(depth[0]))])
        points = np.array(segs, dtype=float)
        if self._alive(self._leaders, name):
            self._leaders.points = points
        else:
            self._leaders = self._scene.add_line_segments(
                name,
                points=points,
                colors=np.array(LEADER_COLOR, np.uint8),
                thickness=LEADER_THICKNESS_PX,
                thickness_units=LINE_UNITS,
            )

    def remove(self) -> None:
        """Remove every label and leader (the specs are forgotten)."""
        for key, handle in self._labels.items():
            if self._alive(handle, f"{self._root_name}/{key}"):
                handle.remove()
        self._labels.clear()
        if self._alive(self._leaders, f"{self._root_name}/leaders"):
            self._leaders.remove()
        self._leaders = None
        self._specs = []
        self.placed = []


__all__ = ["LabelBoard", "LabelSpec", "Placed", "label_box", "layout_labels"]
