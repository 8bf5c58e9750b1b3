"""The recorded points of each joint and the circles (or lines) fitted to them."""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.layer_base import Layer, assign_changed, circle_points, place
from dhscope.app.viewer.scene_style import (
    CENTRE_RADIUS,
    LINE_PX,
    LINE_UNITS,
    POINT_SIZE,
    joint_color,
    rgb_array,
)
from dhscope.identify.geometry.fits import AxisFit
from dhscope.identify.identification import Identification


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
            handle = self._get_as(key, viser.PointCloudHandle)
            color = rgb_array(joint_color(j))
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
                    handle.points = np.asarray(fit.points, dtype=np.float32)
                assign_changed(handle, point_size=size)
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
        keep: set[str] = set()
        for j, fit in enumerate(ident.fits or (), start=1):
            color = joint_color(j)
            axis = fit.axis
            if axis.joint_type == "R":
                pts = circle_points(axis.point, axis.direction, fit.radius)
                key = f"circle{j}"
                keep.add(key)
                spline = self._get_as(key, viser.SplineCatmullRomHandle)
                if spline is None:
                    self._keep(
                        key,
                        self._scene.add_spline_catmull_rom(
                            self._name(key),
                            points=pts,
                            closed=True,
                            thickness=LINE_PX,
                            thickness_units=LINE_UNITS,
                            color=color,
                        ),
                    )
                else:
                    spline.points = pts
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
                    assign_changed(sphere, radius=radius)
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
                line = self._get_as(key, viser.LineSegmentsHandle)
                if line is None:
                    self._keep(
                        key,
                        self._scene.add_line_segments(
                            self._name(key),
                            points=seg,
                            colors=rgb_array(color),
                            thickness=LINE_PX,
                            thickness_units=LINE_UNITS,
                        ),
                    )
                else:
                    line.points = seg
        self._prune(keep)
