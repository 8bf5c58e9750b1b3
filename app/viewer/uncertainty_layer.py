"""Uncertainty cones on the refined joint axes (issue 8): a small scene layer.

Each joint axis gets a cone around it whose half-angle is its direction's 2-sigma
(the refinement's covariance, :func:`identify.uncertainty.axis_direction_std`),
multiplied by :data:`EXAGGERATION` so that hundredths of a degree can be seen; the
factor is in the cone's label. Nothing is drawn for an identification without a
refinement. ``SceneLayers`` creates it beside ``AxesLayer`` (layer ``uncertainty``);
the View tab's checkbox toggles it, off by default, its label stating the factor.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from dhscope.app.viewer.layers import Layer, joint_color
from dhscope.identify.pipeline import Identification
from dhscope.identify.uncertainty import axis_direction_std

EXAGGERATION = 100.0
"""The cones' half-angle is 2 sigma x this: 0.005 deg becomes a visible 1 deg."""

CONE_LENGTH = 0.15
"""Cone length (fraction of the robot's extent)."""

CONE_SEGMENTS = 24
"""Segments of the cone's rim (and as many of its sides)."""

MAX_HALF_ANGLE = math.radians(60.0)
"""Cones wider than this (a barely determined axis) are drawn at this angle."""

LINE_THICKNESS = 0.001
"""Line width of the cones (fraction of the robot's extent)."""


def cone_segments(
    apex: np.ndarray, axis: np.ndarray, length: float, half_angle: float
) -> np.ndarray:
    """(2 * CONE_SEGMENTS, 2, 3) segments of a cone: its rim and lines from the apex."""
    axis = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    w = np.cross(axis, u)
    phi = np.linspace(0.0, 2 * math.pi, CONE_SEGMENTS + 1)
    radius = length * math.tan(min(half_angle, MAX_HALF_ANGLE))
    rim = apex + length * axis + radius * (np.outer(np.cos(phi), u) + np.outer(np.sin(phi), w))
    ring = np.stack([rim[:-1], rim[1:]], axis=1)
    sides = np.stack([np.broadcast_to(apex, rim[:-1].shape), rim[:-1]], axis=1)
    return np.concatenate([ring, sides])


class UncertaintyConesLayer(Layer):
    """A 2-sigma cone (x EXAGGERATION) about each refined joint axis."""

    def __init__(self, scene: viser.SceneApi, root: str) -> None:
        super().__init__(scene, root)

    def update(self, ident: Identification, q: np.ndarray | None = None) -> None:
        """Draw the cones of ``ident``'s refinement (or nothing)."""
        self._ensure_root()
        ref = ident.refinement
        if ref is None:
            self._prune(set())
            return
        std = axis_direction_std(ref.solution, ident.table.joint_types, ref.uncertainty.noise)
        scale = self._scale_for(ident)
        length, thickness = scale.size(CONE_LENGTH), scale.size(LINE_THICKNESS)
        keep = set()
        for j, sigma in enumerate(std, start=1):
            frame = ident.frames[j - 1].pose
            segs = cone_segments(frame[:3, 3], frame[:3, 2], length, 2 * sigma * EXAGGERATION)
            key = f"cone{j}"
            keep |= {key, f"label{j}"}
            self._drop(key)  # a cone's shape changes with every refinement: re-add
            color = np.array(joint_color(j), np.uint8)
            self._keep(
                key,
                self._scene.add_line_segments(
                    self._name(key), points=segs, colors=color, thickness=thickness
                ),
            )
            self._drop(f"label{j}")
            self._keep(
                f"label{j}",
                self._scene.add_label(
                    self._name(f"label{j}"),
                    f"axis {j}: ±{math.degrees(2 * sigma):.4f} deg (2σ, cone x{EXAGGERATION:g})",
                    position=frame[:3, 3] + length * frame[:3, 2],
                ),
            )
        self._prune(keep)


__all__ = ["CONE_LENGTH", "EXAGGERATION", "UncertaintyConesLayer", "cone_segments"]
