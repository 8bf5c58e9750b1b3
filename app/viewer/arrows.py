"""Arrows of the scene (joint axes, the step's axes, pointers to far frames), drawn with
the two kinds of node every page draws anyway: a screen-pixel line for each shaft (see
:data:`~app.viewer.scene_style.LINE_UNITS`) and a shaded cone mesh for each head.

viser's own arrows (``add_arrows``) are instanced meshes with a shader program of their
own, which a page compiles on first use (60-90 ms in software WebGL, timed per program
in headless Chromium) before it draws anything beside it; lines and opaque meshes (the
URDF model, the circle centres) compile theirs for the first screen regardless. Each
shaft is a line node of its own, in one colour: a line node of several colours is
another program again (per-vertex colours).
"""

from __future__ import annotations

import math

import numpy as np
import viser

from dhscope.app.viewer.layer_base import plane_basis
from dhscope.app.viewer.scene_style import LINE_UNITS

HEAD_SEGMENTS = 16
"""Sides of a head's cone: round at any size an arrow head is drawn."""


def cone_head(
    tip: np.ndarray, direction: np.ndarray, length: float, radius: float
) -> tuple[np.ndarray, np.ndarray]:
    """A closed cone with its apex at ``tip``, pointing along ``direction`` (unit).

    The side has one apex vertex per side face, so that the shading's normals follow
    each face rather than averaging at a shared apex.

    Returns:
        (vertices (3 * HEAD_SEGMENTS + 1, 3) float32, faces (2 * HEAD_SEGMENTS, 3) uint32).
    """
    d = np.asarray(direction, float)
    u, v = plane_basis(d)
    angles = np.linspace(0.0, 2.0 * math.pi, HEAD_SEGMENTS, endpoint=False)
    base = np.asarray(tip, float) - length * d
    rim = base + radius * (np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v)
    k = np.arange(HEAD_SEGMENTS)
    nxt = (k + 1) % HEAD_SEGMENTS
    apexes = np.broadcast_to(np.asarray(tip, float), (HEAD_SEGMENTS, 3))
    # Vertices: rim 0..S-1, apex copies S..2S-1, rim again 2S..3S-1 (the base's own,
    # so that the side's and the base's normals stay apart), the base centre 3S.
    vertices = np.concatenate([rim, apexes, rim, base[None]]).astype(np.float32)
    s = HEAD_SEGMENTS
    side = np.stack([k, nxt, s + k], axis=1)
    bottom = np.stack([2 * s + nxt, 2 * s + k, np.full(s, 3 * s)], axis=1)
    return vertices, np.concatenate([side, bottom]).astype(np.uint32)


class ArrowSet:
    """Arrows under one group node ``name``: arrow k is a line ``shaft{k}`` and a cone
    mesh ``head{k}``.

    Args:
        scene: Where to draw.
        name: The group node's name.
        points: (N, 2, 3) tail and tip of each arrow (m).
        colors: (N, 3) or (3,) RGB, 0-255.
        shaft_px: The shafts' width (screen px).
        head_radius: The heads' base radius (m).
        head_length: The heads' length (m), taken from the tip end.
        visible: The group's visibility.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        name: str,
        points: np.ndarray,
        colors: np.ndarray,
        *,
        shaft_px: float,
        head_radius: float,
        head_length: float,
        visible: bool = True,
    ) -> None:
        self._scene = scene
        self._name = name
        self.group = scene.add_frame(name, show_axes=False, visible=visible)
        """The group node: remove or hide it to remove or hide every arrow."""
        self._shaft_px = shaft_px
        self._points = np.zeros((0, 2, 3))
        self._colors = np.zeros((0, 3), np.uint8)
        self._head = (head_radius, head_length)
        self._shafts: list[viser.LineSegmentsHandle] = []
        self._heads: list[viser.MeshHandle] = []
        self.update(points, colors, head_radius=head_radius, head_length=head_length)

    @property
    def points(self) -> np.ndarray:
        """(N, 2, 3) tail and tip of each arrow as last drawn (m)."""
        return self._points.copy()

    @property
    def colors(self) -> np.ndarray:
        """(N, 3) colour of each arrow as last drawn."""
        return self._colors.copy()

    def node_names(self) -> tuple[str, ...]:
        """The group's name and its children's (each shaft, then each head)."""
        return (self._name, *(n.name for n in (*self._shafts, *self._heads)))

    def update(
        self,
        points: np.ndarray,
        colors: np.ndarray,
        *,
        head_radius: float | None = None,
        head_length: float | None = None,
    ) -> None:
        """Move, recolour or resize the arrows in place; another count re-adds them."""
        pts = np.asarray(points, float).reshape(-1, 2, 3)
        cols = np.broadcast_to(np.asarray(colors, np.uint8).reshape(-1, 3), (len(pts), 3))
        radius = self._head[0] if head_radius is None else head_radius
        length = self._head[1] if head_length is None else head_length
        if (
            np.array_equal(pts, self._points)
            and np.array_equal(cols, self._colors)
            and (radius, length) == self._head
        ):
            return
        along = pts[:, 1] - pts[:, 0]
        span = np.linalg.norm(along, axis=1)
        unit = along / np.maximum(span, 1e-300)[:, None]
        # Each head at most half its arrow: a short pointer stays an arrow, not a cone.
        lengths = np.minimum(length, 0.5 * span)
        radii = radius * lengths / length if length > 0 else np.full(len(pts), radius)
        shafts = np.stack([pts[:, 0], pts[:, 1] - lengths[:, None] * unit], axis=1)
        if len(self._points) != len(pts):
            for node in (*self._shafts, *self._heads):
                node.remove()
            self._shafts, self._heads = [], []
        for k in range(len(pts)):
            vertices, faces = cone_head(pts[k, 1], unit[k], float(lengths[k]), float(radii[k]))
            r, g, b = (int(c) for c in cols[k])
            color = (r, g, b)
            if k < len(self._heads):
                shaft, head = self._shafts[k], self._heads[k]
                shaft.points = shafts[k : k + 1]
                head.vertices = vertices
                if tuple(head.color) != color:
                    shaft.colors = np.array(color, np.uint8)
                    head.color = color
                continue
            self._shafts.append(
                self._scene.add_line_segments(
                    f"{self._name}/shaft{k}",
                    points=shafts[k : k + 1],
                    colors=np.array(color, np.uint8),
                    thickness=self._shaft_px,
                    thickness_units=LINE_UNITS,
                )
            )
            self._heads.append(
                self._scene.add_mesh_simple(
                    f"{self._name}/head{k}", vertices=vertices, faces=faces, color=color
                )
            )
        self._points, self._colors, self._head = pts.copy(), cols.copy(), (radius, length)
