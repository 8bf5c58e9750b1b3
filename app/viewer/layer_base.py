"""What every scene layer builds on: the :class:`Layer` base (a root node and its handles
by key), the scene's scale, and exact placement of viser nodes.

Positions are SI (m); millimetres and degrees appear only in labels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

import numpy as np
import viser

from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.scene_style import (
    CIRCLE_SAMPLES,
    FAR_FRAME_FACTOR,
    FRAME_AXES_RADIUS,
    FRAME_ORIGIN_COLOR,
    RGB,
)
from dhscope.identify.identification import Identification

Node = TypeVar("Node", bound=viser.SceneNodeHandle)
"""One kind of viser scene node (a point cloud, a frame...)."""

MIN_EXTENT = 0.05
"""Smallest extent used for sizes (m): a degenerate recording (one joint, points
nearly coincident) still gets markers a few millimetres across."""


POSE_NUDGE = 1.0
"""Shift (m) of the throw-away position that forces a sub-tolerance move past viser's
change filter (see :func:`place`); anything well beyond its 1e-8 + 1e-5 |p| does."""


def rotation_wxyz(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w >= 0, of a frame's 3x3 rotation.

    The frame is re-orthonormalised first, keeping z (the joint axis) and the
    plane of z and x: the paper's rules may leave x a hair off normal to z.
    Plain float arithmetic (Shepperd's method): ~10x faster than numpy on one
    3x3 matrix, and this runs for every frame of every redraw.
    """
    (x0, x1, x2), (z0, z1, z2) = rotation[:, 0].tolist(), rotation[:, 2].tolist()
    zn = math.sqrt(z0 * z0 + z1 * z1 + z2 * z2)
    z0, z1, z2 = z0 / zn, z1 / zn, z2 / zn
    dot = x0 * z0 + x1 * z1 + x2 * z2
    x0, x1, x2 = x0 - dot * z0, x1 - dot * z1, x2 - dot * z2
    xn = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    x0, x1, x2 = x0 / xn, x1 / xn, x2 / xn
    y0, y1, y2 = z1 * x2 - z2 * x1, z2 * x0 - z0 * x2, z0 * x1 - z1 * x0
    # m[r][c]: columns x, y, z.
    m00, m01, m02 = x0, y0, z0
    m10, m11, m12 = x1, y1, z1
    m20, m21, m22 = x2, y2, z2
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    out = np.array(q)
    out /= np.linalg.norm(out)
    return -out if out[0] < 0 else out


def assign_changed(handle: viser.SceneNodeHandle, **props: object) -> None:
    """Assign handle properties, skipping scalars and strings that did not change.

    Every viser assignment costs ~35-120 us even when it sends nothing; reading a
    property back is ~1 us. Arrays are left to viser's own comparison.
    """
    for name, value in props.items():
        if not isinstance(value, np.ndarray) and getattr(handle, name) == value:
            continue
        setattr(handle, name, value)


def place(
    handle: viser.SceneNodeHandle, position: np.ndarray, wxyz: np.ndarray | None = None
) -> None:
    """Move a node exactly, sending only what changed.

    viser's pose setters drop any change within ``np.allclose`` of the current
    value (rtol 1e-5, atol 1e-8: ~5 um at 0.5 m, ~1e-5 rad), which would leave
    the node, and every late-joining tab, a few microns off. Such a change is
    forced through by assigning a different value first: -q for the orientation
    (the same rotation, so nothing flickers), a shifted position for the
    position (inside ``server.atomic()`` clients apply both at once).
    """
    if not np.array_equal(handle.position, position):
        if np.allclose(position, handle.position):
            handle.position = np.asarray(position, dtype=float) + POSE_NUDGE
        handle.position = position
    if wxyz is not None and not np.array_equal(handle.wxyz, wxyz):
        if np.allclose(wxyz, handle.wxyz):
            handle.wxyz = -np.asarray(wxyz, dtype=float)
        handle.wxyz = wxyz


def plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def circle_points(
    centre: np.ndarray, normal: np.ndarray, radius: float, samples: int = CIRCLE_SAMPLES
) -> np.ndarray:
    """(samples, 3) points of a circle (m), evenly spaced, not repeating the first."""
    u, v = plane_basis(normal / np.linalg.norm(normal))
    t = np.linspace(0.0, 2.0 * math.pi, samples, endpoint=False)
    return centre + radius * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))


@dataclass(frozen=True)
class SceneScale:
    """Sizes of markers, from the robot's extent."""

    extent: float
    """Diagonal of the bounding box of the points, axis points and frame origins (m)."""
    lo: np.ndarray
    """(3,) lower corner of that box (m)."""
    hi: np.ndarray
    """(3,) upper corner of that box (m)."""

    @classmethod
    def of(cls, ident: Identification) -> SceneScale:
        """The scale of an identification's robot: its points and axis points, and the
        frame origins near them.

        A frame origin farther than :data:`FAR_FRAME_FACTOR` extents from the box of
        the rest is left out: a nearly parallel pair classified skew puts its frame at
        the strict common normal, kilometres away, and sizing the markers (and the
        view) by it would draw kilometre-long frame axes around an invisible robot.
        """
        parts = [np.array([ax.point for ax in ident.axes])]
        for fit in ident.fits or ():
            parts.append(np.array([fit.points.min(axis=0), fit.points.max(axis=0)]))
        core = cls.of_points(np.concatenate(parts))
        origins = np.array([f.origin for f in ident.frames])
        near = [o for o in origins if core.distance_to(o) <= FAR_FRAME_FACTOR * core.extent]
        return cls.of_points(np.concatenate([*parts, np.array(near).reshape(-1, 3)]))

    def distance_to(self, point: np.ndarray) -> float:
        """Distance (m) from ``point`` to the box (0 inside)."""
        gap = np.maximum(np.maximum(self.lo - point, point - self.hi), 0.0)
        return float(np.linalg.norm(gap))

    def contains(self, point: np.ndarray, margin: float = 0.0) -> bool:
        """Whether ``point`` is within ``margin`` extents of the box."""
        return self.distance_to(point) <= margin * self.extent

    @property
    def centre(self) -> np.ndarray:
        """(3,) centre of the box (m)."""
        return (self.lo + self.hi) / 2

    @classmethod
    def of_points(cls, points: np.ndarray) -> SceneScale:
        """The scale of a cloud of (N, 3) points (m)."""
        lo, hi = points.min(axis=0), points.max(axis=0)
        return cls(max(float(np.linalg.norm(hi - lo)), MIN_EXTENT), lo, hi)

    def size(self, fraction: float) -> float:
        """``fraction`` of the extent (m)."""
        return fraction * self.extent

    @property
    def corners(self) -> np.ndarray:
        """(8, 3) corners of the bounding box (m)."""
        return np.array(
            [
                [x, y, z]
                for x in (self.lo[0], self.hi[0])
                for y in (self.lo[1], self.hi[1])
                for z in (self.lo[2], self.hi[2])
            ]
        )


def geometry_key(ident: Identification) -> bytes:
    """What the scale depends on: the axes (they change exactly when points are refitted)."""
    parts = [ax.point.tobytes() + ax.direction.tobytes() for ax in ident.axes]
    counts = [len(f.points) for f in ident.fits or ()]
    return b"".join(parts) + np.array(counts, dtype=np.int64).tobytes()


class ScaleCache:
    """The :class:`SceneScale` of the last geometry seen (recomputed on a new recording only)."""

    def __init__(self) -> None:
        self._key: bytes | None = None
        self._scale: SceneScale | None = None

    def get(self, ident: Identification) -> SceneScale:
        """The scale for ``ident``, computed when its axes differ from the last call's."""
        key = geometry_key(ident)
        if self._scale is None or key != self._key:
            self._key, self._scale = key, SceneScale.of(ident)
        return self._scale


class Layer:
    """Base of the layers: a root node, a registry of handles by key, visibility, removal.

    Subclasses implement ``update(ident, q)``; every node lives at ``{root}/{key}``.
    """

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        self._scene = scene
        self._root_name = "/" + root.strip("/")
        self._handles: dict[str, viser.SceneNodeHandle] = {}
        self._visible = True
        self._root: viser.FrameHandle | None = None
        self._scales = ScaleCache()
        self.scale: SceneScale | None = None
        """Sizes to use; None: computed from each identification (SceneLayers sets it)."""
        self.draw_labels = True
        """Draw the layer's own labels; False: :meth:`label_specs` gives them to a
        :class:`~app.viewer.labels.LabelBoard`, which keeps them apart."""
        self._label_specs: list[LabelSpec] = []
        self._ensure_root()

    # -- bookkeeping ---------------------------------------------------------------

    @property
    def root(self) -> str:
        """Name of the layer's root node."""
        return self._root_name

    @property
    def visible(self) -> bool:
        """Whether the layer is shown."""
        return self._visible

    @property
    def handles(self) -> Mapping[str, viser.SceneNodeHandle]:
        """The live handles by key (names are ``{root}/{key}``), as a copy."""
        return dict(self._handles)

    @property
    def has_content(self) -> bool:
        """Whether the last update drew anything."""
        return bool(self._handles)

    def node_names(self) -> tuple[str, ...]:
        """Names of every node the layer owns, root first."""
        names = [self._root_name] if self._root is not None else []
        return (*names, *(f"{self._root_name}/{k}" for k in self._handles))

    def _ensure_root(self) -> viser.FrameHandle:
        root = self._root
        if root is None or self._scene.get_handle_by_name(self._root_name) is not root:
            if root is not None:  # removed behind our back (e.g. scene.reset()): redraw all
                self._forget()
            self._handles.clear()
            root = self._scene.add_frame(self._root_name, show_axes=False, visible=self._visible)
            self._root = root
        return root

    def _get(self, key: str) -> viser.SceneNodeHandle | None:
        """The live handle for ``key``, or None (never drawn, or removed behind our back)."""
        handle = self._handles.get(key)
        if handle is not None and self._scene.get_handle_by_name(self._name(key)) is not handle:
            del self._handles[key]
            return None
        return handle

    def _get_as(self, key: str, kind: type[Node]) -> Node | None:
        """The live handle for ``key`` if it is a ``kind`` node, else None (then re-added)."""
        handle = self._get(key)
        return handle if isinstance(handle, kind) else None

    def _name(self, key: str) -> str:
        return f"{self._root_name}/{key}"

    def _keep(self, key: str, handle: Node) -> Node:
        self._handles[key] = handle
        return handle

    def _drop(self, key: str) -> None:
        """Remove ``key``'s node (and its children) and forget them."""
        handle = self._handles.pop(key, None)
        if handle is not None and self._scene.get_handle_by_name(self._name(key)) is handle:
            handle.remove()
        for child in [k for k in self._handles if k.startswith(key + "/")]:
            del self._handles[child]

    def _prune(self, keep: set[str]) -> None:
        """Remove every node whose key is not in ``keep`` (nor a child of one that is)."""
        for key in sorted(self._handles, key=len):
            if key in self._handles and key not in keep and key.split("/")[0] not in keep:
                self._drop(key)

    def label_specs(self) -> list[LabelSpec]:
        """The labels of the last update: text and the world point each describes."""
        return list(self._label_specs)

    def _scale_for(self, ident: Identification) -> SceneScale:
        return self.scale if self.scale is not None else self._scales.get(ident)

    # -- public API ----------------------------------------------------------------

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole layer (one message: the root's visibility)."""
        self._visible = bool(visible)
        self._ensure_root().visible = self._visible

    def remove(self) -> None:
        """Remove every node of the layer; a later ``update`` draws it afresh."""
        root = self._root
        if root is not None and self._scene.get_handle_by_name(self._root_name) is root:
            root.remove()
        self._root = None
        self._handles.clear()
        self._forget()

    def _forget(self) -> None:
        """Drop caches of what was drawn (subclasses)."""

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw ``ident`` (``q``: joint values, used by the chain layers only)."""
        raise NotImplementedError


def put_frame(
    layer: Layer,
    key: str,
    pose: np.ndarray,
    *,
    axes_length: float,
    origin_color: RGB = FRAME_ORIGIN_COLOR,
) -> viser.FrameHandle:
    """Add or move the frame ``key`` of ``layer`` to ``pose`` (4x4)."""
    wxyz, pos = rotation_wxyz(pose[:3, :3]), pose[:3, 3]
    radius = axes_length * FRAME_AXES_RADIUS
    handle = layer._get_as(key, viser.FrameHandle)
    if handle is None:
        return layer._keep(
            key,
            layer._scene.add_frame(
                layer._name(key),
                axes_length=axes_length,
                axes_radius=radius,
                origin_color=origin_color,
                wxyz=wxyz,
                position=pos,
            ),
        )
    place(handle, pos, wxyz)
    assign_changed(handle, axes_length=axes_length, axes_radius=radius, origin_radius=2 * radius)
    return handle


def put_label(layer: Layer, key: str, text: str, position: np.ndarray) -> None:
    label = layer._get(key)
    if label is None:
        layer._keep(
            key,
            layer._scene.add_label(layer._name(key), text, position=position, anchor="bottom-left"),
        )
    else:
        place(label, position)
        assign_changed(label, text=text)
