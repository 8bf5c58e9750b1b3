"""Scene layers of the identification: small classes that own their viser handles.

Each layer draws one aspect of an :class:`identify.pipeline.Identification` under
its own root node and exposes ``update(ident, q)``, ``set_visible(visible)`` and
``remove()`` (pyroki style). ``update`` re-uses handles by assigning their
properties (tens of microseconds each) and only adds or removes nodes when the
number of joints changes; nothing here recomputes the identification. The
controller calls these inside ``server.atomic()``.

All sizes are fractions of the robot's extent (:class:`SceneScale`), computed
once per recording geometry, so a 0.3 m SCARA and a 1.2 m arm look alike.
Positions are SI (m); millimetres and degrees appear only in labels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import viser

from dhscope.app.viewer.labels import LabelSpec
from dhscope.identify.dh import DHTable
from dhscope.identify.fits import AxisFit
from dhscope.identify.identification import Identification
from dhscope.identify.kinematics import frame_poses

RGB = tuple[int, int, int]
"""A colour, 0-255 per channel."""

LayerName = Literal[
    "points", "fits", "axes", "uncertainty", "normals", "frames", "stick", "nominal"
]
"""The layers :class:`SceneLayers` holds (the app's own ``urdf`` layer is not one)."""

LAYER_NAMES: tuple[LayerName, ...] = get_args(LayerName)
"""Every layer, in drawing order."""

JOINT_COLORS: tuple[RGB, ...] = (
    (230, 159, 0),
    (51, 34, 136),
    (68, 170, 153),
    (204, 121, 167),
    (153, 153, 51),
    (136, 34, 85),
    (86, 180, 233),
    (221, 204, 119),
)
"""One colour per joint, colour-blind safe (Okabe-Ito orange, sky blue and reddish
purple; Paul Tol's muted indigo, teal, olive, wine and sand) and kept apart from the
frames' pure x/y/z red, green and blue: no joint is ever read as an axis direction.
Joint j (1-based) takes ``JOINT_COLORS[(j - 1) % 8]``, in every layer and panel."""

JOINT_COLOR_NAMES: tuple[str, ...] = (
    "orange",
    "indigo",
    "teal",
    "pink",
    "olive",
    "wine",
    "sky blue",
    "sand",
)
"""Words for :data:`JOINT_COLORS`, for the legend."""

NORMAL_COLOR: RGB = (30, 30, 30)
"""Common normals: near-black, distinct from every joint colour."""

STICK_COLOR: RGB = (60, 60, 60)
"""The identified chain's stick robot."""

NOMINAL_COLOR: RGB = (0, 190, 210)
"""The nominal chain's stick robot: cyan, so that it reads apart from the identified one."""

BASE_ORIGIN_COLOR: RGB = (20, 20, 20)
"""Origin sphere of frame 0, to tell the base apart from the other frames."""

FRAME_ORIGIN_COLOR: RGB = (236, 236, 0)
"""Origin sphere of frames 1..n (viser's default yellow)."""

MIN_EXTENT = 0.05
"""Smallest extent used for sizes (m): a degenerate recording (one joint, points
nearly coincident) still gets markers a few millimetres across."""

POINT_SIZE = 0.003
"""Raw points: 0.3 % of the extent (~4.5 mm for the UR3 recording's 1.5 m box
diagonal), visible but thin enough for the fitted circle to show through."""

LINE_THICKNESS = 0.002
"""Fitted circles, lines and common normals (world units, fraction of the extent)."""

CENTRE_RADIUS = 0.006
"""Circle-centre spheres, as a fraction of the extent."""

CIRCLE_SAMPLES = 48
"""Control points of a fitted circle's closed spline: 7.5 deg apart, which
Catmull-Rom interpolation makes indistinguishable from a circle."""

AXIS_MARGIN = 0.15
"""Joint-axis arrows reach this fraction of the extent beyond the robot's bounds
(projected on the axis), so that where two axes meet is always on screen."""

ARROW_SHAFT = 0.002
"""Arrow shaft radius (fraction of the extent)."""

ARROW_HEAD_RADIUS = 0.006
"""Arrow head radius (fraction of the extent)."""

ARROW_HEAD_LENGTH = 0.02
"""Arrow head length (fraction of the extent)."""

FRAME_AXES_LENGTH = 0.05
"""DH frame axes length (fraction of the extent): ~8 cm for the UR3 (1.5 m box
diagonal), a third of its shortest link between parallel axes."""

FRAME_AXES_RADIUS = 0.05
"""DH frame axes radius, as a fraction of their length."""

BASE_FRAME_SCALE = 1.5
"""Frame 0 is drawn this much larger than the others."""

STICK_THICKNESS = 0.004
"""Stick-robot links (world units, fraction of the extent)."""

STICK_FRAME_LENGTH = 0.025
"""Stick-robot frame axes (fraction of the extent): half the DH frames'."""

POSE_NUDGE = 1.0
"""Shift (m) of the throw-away position that forces a sub-tolerance move past viser's
change filter (see :func:`place`); anything well beyond its 1e-8 + 1e-5 |p| does."""

FAR_FRAME_FACTOR = 2.0
"""Frame origins farther than this many robot extents from the robot's points are
not part of the scene's size (see :meth:`SceneScale.of`), nor of the axes' span."""

LABEL_OFFSET = 0.25
"""Frame labels sit this fraction of the axes' length off the origin (along x+y)."""


LayerPreset = Literal["Teach", "Inspect", "Everything"]
"""Named sets of visible layers (the View tab's preset buttons)."""

LAYER_PRESETS: dict[LayerPreset, dict[str, bool]] = {
    # The stepper draws what a step is about itself; only the mesh stays, translucent.
    "Teach": {
        "points": False,
        "fits": False,
        "axes": False,
        "uncertainty": False,
        "normals": False,
        "frames": False,
        "stick": False,
        "nominal": False,
        "diagnosis": False,
        "urdf": True,
    },
    # The identification and the model, without the loud far-away strict normals.
    "Inspect": {
        "points": True,
        "fits": True,
        "axes": True,
        "uncertainty": False,  # exaggerated cones: asked for, not shown unasked
        "normals": True,
        "frames": True,
        "stick": True,
        "nominal": False,
        "diagnosis": False,
        "urdf": True,
    },
    "Everything": {
        "points": True,
        "fits": True,
        "axes": True,
        "uncertainty": True,
        "normals": True,
        "frames": True,
        "stick": True,
        "nominal": True,
        "diagnosis": True,
        "urdf": True,
    },
}
"""Visibility per layer key (:data:`LAYER_NAMES` plus the app's ``diagnosis`` and
``urdf``) for each preset. The first view is ``Inspect``: strict normals are off
by default (they point kilometres away and were the loudest labels)."""

DEFAULT_LAYER_PRESET: LayerPreset = "Inspect"
"""The preset of a new tab."""


def preset_layers(preset: LayerPreset = DEFAULT_LAYER_PRESET) -> dict[str, bool]:
    """A copy of the visibility of ``preset`` (every layer key)."""
    return dict(LAYER_PRESETS[preset])


def _swatch(color: RGB, text: str) -> str:
    r, g, b = color
    return f'<span style="color:rgb({r},{g},{b})">&#9632;</span>&nbsp;{text}'


def legend_markdown(
    n_joints: int, visible: Mapping[str, bool] | None = None, *, nominal: bool = False
) -> str:
    """The colour legend (markdown with inline HTML swatches), for the panel.

    Args:
        n_joints: Joints of the identification (one swatch each).
        visible: Layer visibility; lines of hidden layers are left out (None: all).
        nominal: The identification has a nominal chain.
    """
    shown = (lambda k: True) if visible is None else (lambda k: bool(visible.get(k, False)))
    joints = " ".join(_swatch(joint_color(j), f"joint {j}") for j in range(1, n_joints + 1))
    lines = [joints + " (points, circles, axes)"]
    lines.append(
        _swatch((230, 0, 0), "x")
        + " "
        + _swatch((0, 200, 0), "y")
        + " "
        + _swatch((0, 0, 230), "z")
        + " frame axes; "
        + _swatch(FRAME_ORIGIN_COLOR, "frame origin")
        + " "
        + _swatch(BASE_ORIGIN_COLOR, "base")
    )
    extra = [_swatch(NORMAL_COLOR, "common normal")]
    if shown("stick"):
        extra.append(_swatch(STICK_COLOR, "identified chain"))
    if nominal and shown("nominal"):
        extra.append(_swatch(NOMINAL_COLOR, "nominal chain"))
    if shown("diagnosis"):
        extra.append(_swatch((255, 140, 0), "strict normal (near-parallel pair)"))
    lines.append(" ".join(extra))
    return "<br/>".join(lines)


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


def _assign(handle: viser.SceneNodeHandle, **props: object) -> None:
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


def joint_color(j: int) -> RGB:
    """Colour of joint ``j`` (1-based)."""
    return JOINT_COLORS[(j - 1) % len(JOINT_COLORS)]


def _rgb(color: RGB) -> np.ndarray:
    return np.array(color, dtype=np.uint8)


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def circle_points(
    centre: np.ndarray, normal: np.ndarray, radius: float, samples: int = CIRCLE_SAMPLES
) -> np.ndarray:
    """(samples, 3) points of a circle (m), evenly spaced, not repeating the first."""
    u, v = _plane_basis(normal / np.linalg.norm(normal))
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

    def _name(self, key: str) -> str:
        return f"{self._root_name}/{key}"

    def _keep(self, key: str, handle: viser.SceneNodeHandle) -> viser.SceneNodeHandle:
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


class PointsLayer(Layer):
    """The raw points of each joint's recording, one colour per joint (float32)."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self._drawn: dict[str, np.ndarray] = {}

    def _forget(self) -> None:
        self._drawn.clear()

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the fitted points (nothing for exact axes, e.g. from a URDF)."""
        self._ensure_root()
        scale = self._scale_for(ident)
        size = scale.size(POINT_SIZE)
        keep: set[str] = set()
        for j, fit in enumerate(ident.fits or (), start=1):
            key = f"joint{j}"
            keep.add(key)
            handle = self._get(key)
            color = _rgb(joint_color(j))
            if handle is None:
                handle = self._keep(
                    key,
                    self._scene.add_point_cloud(
                        self._name(key),
                        points=np.asarray(fit.points, dtype=np.float32),
                        colors=color,
                        point_size=size,
                        point_shape="circle",
                        precision="float32",
                    ),
                )
            else:
                # Same array as last time (a convention change keeps the fits): skip
                # the copy and the comparison of N points.
                if self._drawn.get(key) is not fit.points:
                    handle.points = np.asarray(fit.points, dtype=np.float32)  # type: ignore[attr-defined]
                _assign(handle, point_size=size)
            self._drawn[key] = fit.points
        self._prune(keep)
        for key in set(self._drawn) - keep:
            del self._drawn[key]


class FitsLayer(Layer):
    """Fitted circles (closed splines) with their centres, and fitted lines of prismatic joints."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self._drawn: tuple[tuple[AxisFit, ...], float] | None = None

    def _forget(self) -> None:
        self._drawn = None

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw each fit (nothing for exact axes)."""
        self._ensure_root()
        scale = self._scale_for(ident)
        fits = ident.fits or ()
        drawn = self._drawn
        if (
            drawn is not None
            and drawn[1] == scale.extent
            and len(drawn[0]) == len(fits)
            and all(a is b for a, b in zip(drawn[0], fits, strict=True))
        ):
            return  # the same fits (a convention change): nothing moved
        self._drawn = (tuple(fits), scale.extent)
        thickness = scale.size(LINE_THICKNESS)
        keep: set[str] = set()
        for j, fit in enumerate(ident.fits or (), start=1):
            color = joint_color(j)
            axis = fit.axis
            if axis.joint_type == "R":
                pts = circle_points(axis.point, axis.direction, fit.radius)
                key = f"circle{j}"
                keep.add(key)
                spline = self._get(key)
                if spline is None:
                    self._keep(
                        key,
                        self._scene.add_spline_catmull_rom(
                            self._name(key),
                            points=pts,
                            closed=True,
                            thickness=thickness,
                            color=color,
                        ),
                    )
                else:
                    spline.points = pts  # type: ignore[attr-defined]
                    _assign(spline, thickness=thickness)
                key = f"centre{j}"
                keep.add(key)
                sphere = self._get(key)
                radius = scale.size(CENTRE_RADIUS)
                if sphere is None:
                    self._keep(
                        key,
                        self._scene.add_icosphere(
                            self._name(key),
                            radius=radius,
                            color=color,
                            subdivisions=2,
                            position=axis.point,
                        ),
                    )
                else:
                    place(sphere, axis.point)
                    _assign(sphere, radius=radius)
            else:
                along = (fit.points - axis.point) @ axis.direction
                seg = np.array(
                    [
                        [
                            axis.point + along.min() * axis.direction,
                            axis.point + along.max() * axis.direction,
                        ]
                    ]
                )
                key = f"line{j}"
                keep.add(key)
                line = self._get(key)
                if line is None:
                    self._keep(
                        key,
                        self._scene.add_line_segments(
                            self._name(key), points=seg, colors=_rgb(color), thickness=thickness
                        ),
                    )
                else:
                    line.points = seg  # type: ignore[attr-defined]
                    _assign(line, thickness=thickness)
        self._prune(keep)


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
        arrows = self._get("arrows")
        if arrows is not None and arrows.points.shape != segs.shape:  # type: ignore[attr-defined]
            # Another joint count: re-add, so that no client ever sees points and
            # colours of different lengths between two assignments.
            self._drop("arrows")
            arrows = None
        if arrows is None:
            self._keep(
                "arrows",
                self._scene.add_arrows(self._name("arrows"), points=segs, colors=colors, **radii),
            )
        else:
            arrows.points = segs  # type: ignore[attr-defined]
            arrows.colors = colors  # type: ignore[attr-defined]
            _assign(arrows, **radii)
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
                _assign(label, text=text)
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
        color = _rgb(NORMAL_COLOR)
        thickness = scale.size(LINE_THICKNESS)
        seg_handle = self._get("segments")
        if seg_handle is None:
            self._keep(
                "segments",
                self._scene.add_line_segments(
                    self._name("segments"), points=segs, colors=color, thickness=thickness
                ),
            )
        else:
            seg_handle.points = segs  # type: ignore[attr-defined]
            _assign(seg_handle, thickness=thickness)
        feet_handle = self._get("feet")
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
            feet_handle.points = pts.astype(np.float32)  # type: ignore[attr-defined]
            _assign(feet_handle, point_size=size)


def _put_frame(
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
    handle = layer._get(key)
    if handle is None:
        return layer._keep(  # type: ignore[return-value]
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
    _assign(handle, axes_length=axes_length, axes_radius=radius, origin_radius=2 * radius)
    return handle  # type: ignore[return-value]


def _put_label(layer: Layer, key: str, text: str, position: np.ndarray) -> None:
    label = layer._get(key)
    if label is None:
        layer._keep(
            key,
            layer._scene.add_label(layer._name(key), text, position=position, anchor="bottom-left"),
        )
    else:
        place(label, position)
        _assign(label, text=text)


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
            _put_frame(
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
                _put_label(self, f"{key}/label", text, offset)
            else:
                self._drop(f"{key}/label")
        self._prune(keep)
        self.poses = poses

    def frame_handle(self, i: int) -> viser.FrameHandle | None:
        """The handle of frame ``i`` (None if not drawn)."""
        return self._get(f"frame{i}")  # type: ignore[return-value]


def chain_points(table: DHTable, poses: np.ndarray) -> np.ndarray:
    """(2n, 2, 3) stick-robot links: along d on z_{i-1}, then along a on x_i (m).

    Args:
        table: The chain.
        poses: (n+1, 4, 4) its frame poses at some joint values.
    """
    segs = np.empty((2 * table.n, 2, 3))
    for i in range(1, table.n + 1):
        o_prev, o, x = poses[i - 1, :3, 3], poses[i, :3, 3], poses[i, :3, 0]
        knee = o - table.rows[i - 1].a * x  # where the common normal leaves axis i
        segs[2 * i - 2] = (o_prev, knee)
        segs[2 * i - 1] = (knee, o)
    return segs


def clip_segments(segs: np.ndarray, scale: SceneScale, margin: float) -> np.ndarray:
    """(N, 2, 3) segments clipped to the robot's box grown by ``margin`` extents.

    A chain through a frame kilometres away (a near-parallel pair taken as skew)
    would draw links leaving the scene for a kilometre and back: each segment is cut
    where it leaves the box (Liang-Barsky), and one wholly outside shrinks to a point
    on the box's nearest corner side, so the array keeps its shape.
    """
    lo = scale.lo - margin * scale.extent
    hi = scale.hi + margin * scale.extent
    out = segs.copy()
    for k, (a, b) in enumerate(segs):
        d = b - a
        t0, t1 = 0.0, 1.0
        for axis in range(3):
            if abs(d[axis]) < 1e-15:
                if not lo[axis] <= a[axis] <= hi[axis]:
                    t0, t1 = 1.0, 0.0
                continue
            ta, tb = (lo[axis] - a[axis]) / d[axis], (hi[axis] - a[axis]) / d[axis]
            t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:  # wholly outside: a point on the box
            p = np.clip(a, lo, hi)
            out[k] = (p, p)
        else:
            out[k] = (a + t0 * d, a + t1 * d)
    return out


class StickRobotLayer(Layer):
    """The identified chain as a stick robot at joint values q, with small frames."""

    color: RGB = STICK_COLOR
    """Colour of the links."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self.poses: np.ndarray | None = None
        """(n+1, 4, 4) the frame poses last drawn (m), float64."""
        self._drawn: tuple[DHTable, tuple[float, ...], float] | None = None

    def _forget(self) -> None:
        self._drawn = None
        self.poses = None

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw ``ident.table`` at ``q`` (None: the recording pose, overlaying the frames)."""
        self._draw_table(ident.table, ident.home if q is None else q, self._scale_for(ident))

    def _draw_table(self, table: DHTable, q: np.ndarray, scale: SceneScale) -> None:
        self._ensure_root()
        q_arr = np.asarray(q, dtype=float).reshape(table.n)
        stamp = (table, tuple(q_arr.tolist()), scale.extent)
        drawn = self._drawn
        if (
            drawn is not None
            and drawn[0] is table
            and drawn[1:] == stamp[1:]
            and self._get("links") is not None
        ):
            return
        poses = frame_poses(table, q_arr)
        segs = clip_segments(chain_points(table, poses), scale, FAR_FRAME_FACTOR)
        color = _rgb(self.color)
        thickness = scale.size(STICK_THICKNESS)
        links = self._get("links")
        if links is None:
            self._keep(
                "links",
                self._scene.add_line_segments(
                    self._name("links"), points=segs, colors=color, thickness=thickness
                ),
            )
        else:
            links.points = segs  # type: ignore[attr-defined]
            _assign(links, thickness=thickness)
        wxyzs = np.array([rotation_wxyz(p[:3, :3]) for p in poses])
        positions = poses[:, :3, 3]
        length = scale.size(STICK_FRAME_LENGTH)
        frames = self._get("frames")
        if frames is not None and len(frames.batched_positions) != len(positions):  # type: ignore[attr-defined]
            self._drop("frames")  # another joint count: re-add (see AxesLayer)
            frames = None
        if frames is None:
            self._keep(
                "frames",
                self._scene.add_batched_axes(
                    self._name("frames"),
                    batched_wxyzs=wxyzs,
                    batched_positions=positions,
                    axes_length=length,
                    axes_radius=length * FRAME_AXES_RADIUS,
                ),
            )
        else:
            frames.batched_wxyzs = wxyzs  # type: ignore[attr-defined]
            frames.batched_positions = positions  # type: ignore[attr-defined]
            _assign(frames, axes_length=length, axes_radius=length * FRAME_AXES_RADIUS)
        self.poses = poses
        self._drawn = stamp

    @property
    def end_pose(self) -> np.ndarray | None:
        """(4, 4) pose of frame n as last drawn."""
        return None if self.poses is None else self.poses[-1]


class NominalRobotLayer(StickRobotLayer):
    """A nominal DH table as a stick robot, in its own colour, optionally shifted aside."""

    color: RGB = NOMINAL_COLOR

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self._offset = np.zeros(3)

    @property
    def offset(self) -> np.ndarray:
        """Translation of the whole drawing (m): zero overlays the identified chain."""
        return self._offset.copy()

    @offset.setter
    def offset(self, offset: np.ndarray) -> None:
        self._offset = np.asarray(offset, dtype=float).reshape(3)
        self._ensure_root().position = self._offset

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the identification's nominal table (nothing without one) at ``q``."""
        if ident.comparison is None:
            self._ensure_root()
            self._prune(set())
            self._forget()
            return
        self.update_table(
            ident.comparison.nominal, ident.home if q is None else q, self._scale_for(ident)
        )

    def update_table(
        self, table: DHTable, q: np.ndarray | None = None, scale: SceneScale | None = None
    ) -> None:
        """Draw ``table`` at ``q`` (None: zeros).

        Args:
            table: The nominal chain (its ``base`` places it).
            q: Joint values (rad, m).
            scale: Sizes; default :attr:`scale`, else from the chain's own frame origins.
        """
        q_arr = np.zeros(table.n) if q is None else np.asarray(q, dtype=float)
        if scale is None:
            scale = self.scale or SceneScale.of_points(frame_poses(table, q_arr)[:, :3, 3])
        self._draw_table(table, q_arr, scale)
        self._ensure_root().position = self._offset


class SceneLayers:
    """Every layer of the identification under one root, drawn and toggled together.

    Hidden layers are not redrawn: they are marked stale and drawn from the last
    identification when shown again, so toggling costs nothing while hidden.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        root: str = "/dh",
        visibility: Mapping[str, bool] | None = None,
    ) -> None:
        """Create the (empty) layers under ``root``: ``{root}/points``, ``{root}/fits``...

        Args:
            scene: ``server.scene`` or a client's ``client.scene``.
            root: Parent node name of every layer.
            visibility: Initial visibility per layer (default: all shown).
        """
        self._scene = scene
        self._root = "/" + root.strip("/")
        self._root_handle = scene.add_frame(self._root, show_axes=False)
        self._scale_cache = ScaleCache()
        # Imported here: the cones' module builds on this one's Layer.
        from dhscope.app.viewer.uncertainty_layer import UncertaintyConesLayer

        kinds: dict[LayerName, type[Layer]] = {
            "points": PointsLayer,
            "fits": FitsLayer,
            "axes": AxesLayer,
            "uncertainty": UncertaintyConesLayer,
            "normals": NormalsLayer,
            "frames": FramesLayer,
            "stick": StickRobotLayer,
            "nominal": NominalRobotLayer,
        }
        self._layers: dict[LayerName, Layer] = {
            name: kind(scene, f"{self._root}/{name}") for name, kind in kinds.items()
        }
        self._stale: set[LayerName] = set()
        self._ident: Identification | None = None
        self._q: np.ndarray | None = None
        if visibility:
            self.set_visibility(visibility)

    @property
    def root(self) -> str:
        """Name of the parent of every layer."""
        return self._root

    @property
    def layers(self) -> Mapping[LayerName, Layer]:
        """The layers by name."""
        return dict(self._layers)

    def __getitem__(self, name: LayerName) -> Layer:
        return self._layers[name]

    @property
    def scale(self) -> SceneScale | None:
        """The sizes in use (None before the first update)."""
        return self._layers["points"].scale

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw ``ident`` in every visible layer (chains at ``q``; None: recording pose)."""
        if self._scene.get_handle_by_name(self._root) is not self._root_handle:
            self._root_handle = self._scene.add_frame(self._root, show_axes=False)
        scale = self._scale_cache.get(ident)
        self._ident, self._q = ident, None if q is None else np.asarray(q, dtype=float)
        for name, layer in self._layers.items():
            layer.scale = scale
            if layer.visible:
                layer.update(ident, self._q)
                self._stale.discard(name)
            else:
                self._stale.add(name)

    def set_visibility(self, visibility: Mapping[str, bool]) -> None:
        """Show or hide layers by name; names of other layers (e.g. ``urdf``) are ignored.

        A layer shown again is first redrawn if it missed updates while hidden.
        """
        for name, on in visibility.items():
            if name not in self._layers:
                continue
            layer = self._layers[name]  # type: ignore[index]
            if on and name in self._stale and self._ident is not None:
                layer.update(self._ident, self._q)
                self._stale.discard(name)  # type: ignore[arg-type]
            layer.set_visible(on)

    def label_specs(self) -> list[LabelSpec]:
        """Labels of the visible layers (axes, frames) for a label board."""
        out: list[LabelSpec] = []
        for name in ("axes", "frames"):
            layer = self._layers[name]  # type: ignore[index]
            if layer.visible:
                out += layer.label_specs()
        return out

    def set_draw_labels(self, on: bool) -> None:
        """Let the layers draw their own labels (True), or leave them to a board."""
        for layer in self._layers.values():
            layer.draw_labels = bool(on)

    def visibility(self) -> dict[LayerName, bool]:
        """Current visibility per layer."""
        return {name: layer.visible for name, layer in self._layers.items()}

    def available(self) -> tuple[LayerName, ...]:
        """Layers with something to draw for the last identification (for the toggles)."""
        ident = self._ident
        if ident is None:
            return ()
        out: list[LayerName] = []
        for name in self._layers:
            if name in ("points", "fits") and not ident.fits:
                continue
            if name == "nominal" and ident.comparison is None:
                continue
            if name == "uncertainty" and ident.refinement is None:
                continue
            if name == "normals" and not any(f.feet is not None for f in ident.frames):
                continue
            out.append(name)
        return tuple(out)

    def remove(self) -> None:
        """Remove every node, the common root too (``update`` draws everything afresh)."""
        for layer in self._layers.values():
            layer.remove()
        if self._scene.get_handle_by_name(self._root) is self._root_handle:
            self._root_handle.remove()
        self._stale = set(self._layers)


__all__ = [
    "DEFAULT_LAYER_PRESET",
    "JOINT_COLORS",
    "JOINT_COLOR_NAMES",
    "LAYER_NAMES",
    "LAYER_PRESETS",
    "AxesLayer",
    "FitsLayer",
    "FramesLayer",
    "Layer",
    "LayerName",
    "LayerPreset",
    "NominalRobotLayer",
    "NormalsLayer",
    "PointsLayer",
    "ScaleCache",
    "SceneLayers",
    "SceneScale",
    "StickRobotLayer",
    "axis_segments",
    "chain_points",
    "circle_points",
    "clip_segments",
    "joint_color",
    "legend_markdown",
    "place",
    "preset_layers",
    "riding_poses",
    "rotation_wxyz",
]
