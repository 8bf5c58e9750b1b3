"""Uncertainty cones on the refined joint axes: a small scene layer.

Each joint axis gets a translucent cone about it, its apex at the joint's centre (the
fitted circle's centre, or the line's point, moved onto the refined axis), whose
half-angle is the axis direction's 2-sigma (the refinement's covariance,
:func:`identify.uncertainty.axis_direction_std`) times an exaggeration factor.
Real recordings give 2-sigma of thousandths of a degree (the paper's UR3:
0.0006-0.003 deg), invisible at any fixed factor that also suits a noisier
tracker, so the factor adapts (:func:`cone_factor`): it makes the median axis's cone
about :data:`TARGET_HALF_ANGLE` wide, rounded down to a 1-2-5 step so that it reads
as a stated number. A barely determined axis would then be a flat disc: its cone is
drawn at :data:`MAX_HALF_ANGLE` and marked "capped".

One legend label below the robot states the factor and every axis's 2-sigma
("cones: 2σ × 5000"); there are no per-cone labels, which would sit on the axes'
own labels. Nothing is drawn for an identification without a refinement.
``SceneLayers`` creates it beside ``AxesLayer`` (layer ``uncertainty``); the View
tab's checkbox toggles it, off by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser

from dhscope.app.viewer.layer_base import Layer, plane_basis
from dhscope.app.viewer.scene_style import LINE_UNITS, joint_color
from dhscope.identify.calibrate.uncertainty import axis_direction_std
from dhscope.identify.identification import Identification

TARGET_HALF_ANGLE = math.radians(6.0)
"""The median axis's cone is at most this wide (half-angle), at least 2.5x narrower
(the factor is rounded down to a 1-2-5 step): a few degrees reads as a cone at the
default view without hiding the axis arrow inside it."""

MAX_HALF_ANGLE = math.radians(30.0)
"""Cones wider than this (an axis the data barely determine, next to well determined
ones) are drawn at this half-angle and marked capped: wider, a cone stops reading as
a direction and covers the robot."""

MIN_FACTOR = 1.0
"""The factor never shrinks a cone: a 2-sigma already several degrees wide is drawn as is."""

MAX_FACTOR = 1e6
"""Upper bound of the factor: a (near) noise-free refinement has 2-sigma of 1e-9 deg and
would otherwise ask for a factor of 1e10 that says nothing."""

NEGLIGIBLE_ANGLE = 1e-12
"""A 2-sigma below this (rad) is exact data (zero noise): no factor is derived from it."""

FACTOR_STEPS = (1.0, 2.0, 5.0)
"""Mantissas of the factor: 1-2-5 per decade, numbers people read at a glance."""

CONE_LENGTH = 0.22
"""Cone length (fraction of the robot's extent): longer than a link's circle radius
on the bundled robots, so that a few degrees make a rim of ~1-2 % of the extent."""

CONE_SEGMENTS = 32
"""Segments of the cone's rim (and triangles of its surface)."""

CONE_OPACITY = 0.35
"""Opacity of the cone's surface: the axis arrow inside stays visible."""

RIM_PX = 1.5
"""Width of the cone's rim and outline (screen px): lighter than the fitted lines."""

OUTLINE_LINES = 4
"""Lines from the apex to the rim drawn with the rim: the silhouette at any view."""

LEGEND_DROP = 0.08
"""The legend sits this fraction of the extent below the robot's lowest point, where
no axis label is (those are at the arrow heads, beyond the robot)."""


@dataclass(frozen=True)
class ConeSpec:
    """What the cones of one identification show."""

    sigma: np.ndarray
    """(n,) each axis direction's standard deviation (rad)."""
    factor: float
    """Exaggeration: drawn half-angle = 2 sigma x factor (below the cap)."""
    half_angles: np.ndarray
    """(n,) the drawn half-angles (rad), capped at :data:`MAX_HALF_ANGLE`."""
    capped: np.ndarray
    """(n,) bool: the axis's 2-sigma x factor exceeds the cap."""

    def legend(self) -> str:
        """The legend label's text: the factor, then each axis's 2-sigma (deg)."""
        cells = [
            f"{j}: {math.degrees(2 * s):.2g}°" + (" (capped)" if c else "")
            for j, (s, c) in enumerate(zip(self.sigma, self.capped, strict=True), start=1)
        ]
        head = f"cones: 2σ × {self.factor:g} (axis direction uncertainty, exaggerated)"
        return head + "\n2σ of axis " + " · ".join(cells)


def nice_floor(x: float) -> float:
    """The largest 1-2-5 number (:data:`FACTOR_STEPS` x 10^k) not above ``x`` (> 0)."""
    decade = 10.0 ** math.floor(math.log10(x))
    return max(m * decade for m in FACTOR_STEPS if m * decade <= x * (1 + 1e-12))


def cone_factor(sigma: np.ndarray) -> float:
    """The exaggeration for axis direction std ``sigma`` (rad): the 1-2-5 step at or
    below the one that makes the median axis's 2-sigma :data:`TARGET_HALF_ANGLE`,
    within [:data:`MIN_FACTOR`, :data:`MAX_FACTOR`]."""
    median = float(np.median(sigma)) if len(sigma) else 0.0
    if 2 * median < NEGLIGIBLE_ANGLE:
        return MIN_FACTOR
    raw = TARGET_HALF_ANGLE / (2 * median)
    return float(min(max(nice_floor(raw), MIN_FACTOR), MAX_FACTOR))


def cone_spec(sigma: np.ndarray, factor: float | None = None) -> ConeSpec:
    """The cones for axis direction std ``sigma`` (rad); ``factor`` None: adaptive."""
    sigma = np.asarray(sigma, dtype=float)
    f = cone_factor(sigma) if factor is None else float(factor)
    wanted = 2 * sigma * f
    return ConeSpec(sigma, f, np.minimum(wanted, MAX_HALF_ANGLE), wanted > MAX_HALF_ANGLE)


def cone_rim(apex: np.ndarray, axis: np.ndarray, length: float, half_angle: float) -> np.ndarray:
    """(CONE_SEGMENTS, 3) the rim of a cone: ``length`` along ``axis`` from ``apex``."""
    axis = axis / np.linalg.norm(axis)
    u, w = plane_basis(axis)
    phi = np.linspace(0.0, 2 * math.pi, CONE_SEGMENTS, endpoint=False)
    radius = length * math.tan(half_angle)
    return apex + length * axis + radius * (np.outer(np.cos(phi), u) + np.outer(np.sin(phi), w))


def cone_mesh(
    apex: np.ndarray, axis: np.ndarray, length: float, half_angle: float
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (apex, rim..., rim centre) and faces of a closed cone's surface."""
    rim = cone_rim(apex, axis, length, half_angle)
    centre = apex + length * axis / np.linalg.norm(axis)
    vertices = np.concatenate([apex[None], rim, centre[None]]).astype(np.float32)
    k = np.arange(CONE_SEGMENTS)
    nxt = (k + 1) % CONE_SEGMENTS
    side = np.stack([np.zeros_like(k), 1 + k, 1 + nxt], axis=1)
    cap = np.stack([np.full_like(k, CONE_SEGMENTS + 1), 1 + nxt, 1 + k], axis=1)
    return vertices, np.concatenate([side, cap]).astype(np.uint32)


def cone_segments(
    apex: np.ndarray, axis: np.ndarray, length: float, half_angle: float
) -> np.ndarray:
    """(CONE_SEGMENTS + OUTLINE_LINES, 2, 3) the cone's outline: its rim, then lines
    from the apex to evenly spaced rim points."""
    rim = cone_rim(apex, axis, length, half_angle)
    ring = np.stack([rim, np.roll(rim, -1, axis=0)], axis=1)
    spokes = rim[:: CONE_SEGMENTS // OUTLINE_LINES][:OUTLINE_LINES]
    sides = np.stack([np.broadcast_to(apex, spokes.shape), spokes], axis=1)
    return np.concatenate([ring, sides])


class UncertaintyConesLayer(Layer):
    """A 2-sigma cone (exaggerated) about each refined joint axis, and one legend label."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)
        self.factor: float | None = None
        """Exaggeration to draw with; None: :func:`cone_factor` of each refinement."""
        self.spec: ConeSpec | None = None
        """What the last update drew (None: nothing, not refined)."""
        self._drawn: tuple[object, object, float | None, float] | None = None

    def _forget(self) -> None:
        self._drawn = None

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the cones of ``ident``'s refinement (or nothing)."""
        self._ensure_root()
        ref = ident.refinement
        if ref is None:
            self.spec = self._drawn = None
            self._prune(set())
            return
        scale = self._scale_for(ident)
        # Every redraw (a joint slider too) comes here; the cones depend on the
        # refinement, the frames and the factor only (the axes do not move with q).
        drawn_for = (ref, ident.frames, self.factor, scale.extent)
        drawn = self._drawn
        if (
            drawn is not None
            and all(a is b for a, b in zip(drawn[:2], drawn_for[:2], strict=True))
            and drawn[2:] == drawn_for[2:]
            and self._get("legend") is not None
        ):
            return
        # The covariance carries the noise model the report states (correlated sweeps).
        sigma = axis_direction_std(
            ref.solution, ident.table.joint_types, ref.uncertainty.noise, ref.uncertainty.covariance
        )
        spec = self.spec = cone_spec(sigma, self.factor)
        length = scale.size(CONE_LENGTH)
        outlines, colors = [], []
        for j, half in enumerate(spec.half_angles, start=1):
            apex, axis = self.apex(ident, j)
            color = np.array(joint_color(j), np.uint8)
            vertices, faces = cone_mesh(apex, axis, length, float(half))
            key = f"cone{j}"
            self._drop(key)  # a cone's shape changes with every refinement: re-add
            self._keep(
                key,
                self._scene.add_mesh_simple(
                    self._name(key),
                    vertices,
                    faces,
                    color=joint_color(j),
                    opacity=CONE_OPACITY,
                    side="double",
                    cast_shadow=False,
                    receive_shadow=False,
                ),
            )
            segs = cone_segments(apex, axis, length, float(half))
            outlines.append(segs)
            colors.append(np.broadcast_to(color, (len(segs), 2, 3)))
        self._drop("outline")
        self._keep(
            "outline",
            self._scene.add_line_segments(
                self._name("outline"),
                points=np.concatenate(outlines).astype(np.float32),
                colors=np.concatenate(colors),
                thickness=RIM_PX,
                thickness_units=LINE_UNITS,
            ),
        )
        centre = scale.centre
        below = np.array([centre[0], centre[1], scale.lo[2] - scale.size(LEGEND_DROP)])
        self._drop("legend")
        self._keep(
            "legend",
            self._scene.add_label(
                self._name("legend"), spec.legend(), position=below, anchor="top-center"
            ),
        )
        keep = {f"cone{j}" for j in range(1, len(sigma) + 1)} | {"outline", "legend"}
        self._prune(keep)
        self._drawn = drawn_for

    @staticmethod
    def apex(ident: Identification, j: int) -> tuple[np.ndarray, np.ndarray]:
        """Joint ``j``'s cone apex and (unit) axis: the refined axis (z of frame j-1),
        through the foot of the geometric centre on it."""
        pose = ident.frames[j - 1].pose
        origin, axis = pose[:3, 3], pose[:3, 2] / np.linalg.norm(pose[:3, 2])
        centre = ident.axes[j - 1].point
        return origin + float((centre - origin) @ axis) * axis, axis


__all__ = [
    "CONE_LENGTH",
    "MAX_HALF_ANGLE",
    "TARGET_HALF_ANGLE",
    "ConeSpec",
    "UncertaintyConesLayer",
    "cone_factor",
    "cone_mesh",
    "cone_segments",
    "cone_spec",
    "nice_floor",
]
