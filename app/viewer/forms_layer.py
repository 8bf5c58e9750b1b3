"""The side-by-side view of the two DH conventions: where each puts every frame.

One arm, one identification, two ways of writing it: the standard frame i sits on
axis i+1 (its z is joint i+1's axis), Craig's modified frame i sits on axis i.
:class:`FormsLayer` draws both sets of frames at the same joint values, standard
ones with a blue origin and full-size axes, modified ones with an orange origin
and shorter, thinner axes (so that where the two coincide, frame 0 and the last
frame, both stay visible), and a grey link from modified frame i to standard
frame i: the standard frame is the modified one moved by a_i along x_i and
twisted by alpha_i about it (S_i = M_i Tx(a_i) Rx(alpha_i), :mod:`identify.modified`).

Labels ("2 (std)", "2 (mod)", "F (mod)") are not drawn here: :meth:`FormsLayer.label_specs`
gives them to the scene's one label board (:class:`~app.viewer.labels.LabelBoard`
through :class:`~app.viewer.choreography.SceneDirector`), with the axes' labels, so
that no two overlap and coinciding frames share one label ("0 (std) / 0 (mod)").
"""

from __future__ import annotations

from typing import TypeGuard

import numpy as np
import viser

from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layer_base import Node
from dhscope.app.viewer.layers import (
    FAR_FRAME_FACTOR,
    FRAME_AXES_LENGTH,
    FRAME_AXES_RADIUS,
    RGB,
    ScaleCache,
    rotation_wxyz,
)
from dhscope.app.viewer.scene_style import LINE_UNITS
from dhscope.app.viewer.tables import modified_frames
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.identification import Identification

STANDARD_ORIGIN: RGB = (30, 90, 230)
"""Origin sphere of a standard frame: blue."""

MODIFIED_ORIGIN: RGB = (255, 140, 0)
"""Origin sphere of a modified frame: orange (distinct from blue in colour-blind
palettes too)."""

MODIFIED_SCALE = 0.7
"""Modified frames' axes are this fraction of the standard ones' length: where the
two coincide (frame 0, the last frame) the longer standard axes show past them."""

LINK_COLOR: RGB = (110, 110, 110)
"""The grey line from modified frame i to standard frame i (a_i along x_i)."""

LINK_PX = 2.0
"""That line's thickness (screen px)."""

LINK_MIN = 1e-6
"""Modified and standard frame i closer than this (m) are the same place: no link."""


class FormsLayer:
    """Owns the side-by-side frames under ``root``.

    Args:
        scene: Where to draw.
        root: Name of the layer's root node.
    """

    def __init__(self, scene: viser.SceneApi, root: str = "/forms") -> None:
        self._scene = scene
        self._root_name = "/" + root.strip("/")
        self._root: viser.FrameHandle | None = None
        self._frames: dict[str, viser.FrameHandle] = {}
        self._links: viser.LineSegmentsHandle | None = None
        self._specs: list[LabelSpec] = []
        self._scales = ScaleCache()
        self.standard_poses: np.ndarray | None = None
        """(n+1, 4, 4) standard frames 0..n as last drawn (None: not drawn)."""
        self.modified_poses: np.ndarray | None = None
        """(n+2, 4, 4) modified frames 0..n and the last frame F as last drawn."""

    @property
    def root(self) -> str:
        """Name of the layer's root node."""
        return self._root_name

    @property
    def has_content(self) -> bool:
        """Something is drawn."""
        return bool(self._frames)

    def _alive(self, handle: Node | None, name: str) -> TypeGuard[Node]:
        """Whether ``handle`` is the live node ``name`` (not removed behind our back)."""
        return handle is not None and self._scene.get_handle_by_name(name) is handle

    def label_specs(self) -> list[LabelSpec]:
        """The frames' labels for the scene's label board (none when not drawn)."""
        return list(self._specs)

    def _frame(self, key: str, pose: np.ndarray, length: float, radius: float, origin: RGB) -> None:
        name = f"{self._root_name}/{key}"
        handle = self._frames.get(key)
        wxyz, pos = rotation_wxyz(pose[:3, :3]), pose[:3, 3]
        if self._alive(handle, name) and np.isclose(handle.axes_length, length):
            # A fresh value each time: viser skips pose changes within allclose.
            handle.wxyz, handle.position = wxyz, pos
            return
        self._frames[key] = self._scene.add_frame(
            name,
            axes_length=length,
            axes_radius=radius,
            origin_radius=radius * 2.5,
            origin_color=origin,
            wxyz=wxyz,
            position=pos,
        )

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw both conventions' frames of ``ident``'s table at ``q`` (None: the
        recording pose).

        Frames kilometres away (a near-parallel pair taken as skew) are left out, as
        the frames layer does.
        """
        if not self._alive(self._root, self._root_name):
            self._root = self._scene.add_frame(self._root_name, show_axes=False)
            self._frames.clear()
            self._links = None
        scale = self._scales.get(ident)
        n = ident.table.n
        # Both from the table (one written robot, two ways): frames the paper's rules
        # left a few um off a DH frame would otherwise not meet where they coincide.
        q_arr = np.asarray(ident.home if q is None else q, dtype=float)
        std = frame_poses(ident.table, q_arr)
        mod = modified_frames(ident, q_arr)
        length = scale.size(FRAME_AXES_LENGTH)
        radius = length * FRAME_AXES_RADIUS
        keep: set[str] = set()
        specs: list[LabelSpec] = []
        for i, pose in enumerate(std):
            if not scale.contains(pose[:3, 3], FAR_FRAME_FACTOR):
                continue
            self._frame(f"std{i}", pose, length, radius, STANDARD_ORIGIN)
            keep.add(f"std{i}")
            specs.append(LabelSpec(f"forms_std{i}", f"{i} (std)", pose[:3, 3].copy(), 3))
        links = []
        for i, pose in enumerate(mod):
            if not scale.contains(pose[:3, 3], FAR_FRAME_FACTOR):
                continue
            tag = "F" if i == n + 1 else str(i)
            short = MODIFIED_SCALE * length
            self._frame(f"mod{i}", pose, short, MODIFIED_SCALE * radius, MODIFIED_ORIGIN)
            keep.add(f"mod{i}")
            specs.append(LabelSpec(f"forms_mod{i}", f"{tag} (mod)", pose[:3, 3].copy(), 3))
            near = i <= n and scale.contains(std[i][:3, 3], FAR_FRAME_FACTOR)
            if near and np.linalg.norm(std[i][:3, 3] - pose[:3, 3]) > LINK_MIN:
                links.append([pose[:3, 3], std[i][:3, 3]])
        for key in [k for k in self._frames if k not in keep]:
            handle = self._frames.pop(key)
            if self._alive(handle, f"{self._root_name}/{key}"):
                handle.remove()
        self._draw_links(np.array(links, dtype=float).reshape(-1, 2, 3))
        self._specs = specs
        self.standard_poses, self.modified_poses = std, mod

    def _draw_links(self, segs: np.ndarray) -> None:
        name = f"{self._root_name}/links"
        if len(segs) == 0:
            if self._alive(self._links, name):
                self._links.remove()
            self._links = None
            return
        if self._alive(self._links, name):
            self._links.points = segs
            return
        self._links = self._scene.add_line_segments(
            name,
            points=segs,
            colors=np.array(LINK_COLOR, np.uint8),
            thickness=LINK_PX,
            thickness_units=LINE_UNITS,
        )

    def remove(self) -> None:
        """Remove every node (a later ``update`` draws afresh); no labels."""
        if self._alive(self._root, self._root_name):
            self._root.remove()
        self._root = self._links = None
        self._frames.clear()
        self._specs = []
        self.standard_poses = self.modified_poses = None


__all__ = ["MODIFIED_ORIGIN", "MODIFIED_SCALE", "STANDARD_ORIGIN", "FormsLayer"]
