"""The registry of the identification's scene layers: every layer under one root, as
typed attributes, drawn and toggled together.

Each layer draws one aspect of an :class:`identify.pipeline.Identification` under
its own root node and exposes ``update(ident, q)``, ``set_visible(visible)`` and
``remove()`` (pyroki style). ``update`` re-uses handles by assigning their
properties (tens of microseconds each) and only adds or removes nodes when the
number of joints changes; nothing here recomputes the identification. The
controller calls these inside ``server.atomic()``.

The layers live in modules of their own (:mod:`.fit_layers`, :mod:`.axis_layers`,
:mod:`.frame_layers`, :mod:`.robot_layers`, :mod:`.uncertainty_layer`), on
:mod:`.layer_base`; their colours and sizes are in :mod:`.scene_style`, the names and
presets in :mod:`.layer_presets`. This module also re-exports what those define, so
``from dhscope.app.viewer.layers import ...`` keeps working.

All sizes are fractions of the robot's extent (:class:`SceneScale`), computed
once per recording geometry, so a 0.3 m SCARA and a 1.2 m arm look alike.
Positions are SI (m); millimetres and degrees appear only in labels.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import viser

from dhscope.app.viewer.axis_layers import AxesLayer, NormalsLayer, axis_segments
from dhscope.app.viewer.fit_layers import FitsLayer, PointsLayer
from dhscope.app.viewer.frame_layers import FramesLayer, riding_poses
from dhscope.app.viewer.labels import LabelSpec
from dhscope.app.viewer.layer_base import (
    Layer,
    ScaleCache,
    SceneScale,
    circle_points,
    place,
    rotation_wxyz,
)
from dhscope.app.viewer.layer_presets import (
    DEFAULT_LAYER_PRESET,
    LAYER_NAMES,
    LAYER_PRESETS,
    LayerName,
    LayerPreset,
    legend_markdown,
    preset_layers,
)
from dhscope.app.viewer.robot_layers import (
    NominalRobotLayer,
    StickRobotLayer,
    chain_points,
    clip_segments,
)
from dhscope.app.viewer.scene_style import (
    BASE_FRAME_SCALE,
    CENTRE_RADIUS,
    FAR_FRAME_FACTOR,
    FRAME_AXES_LENGTH,
    FRAME_AXES_RADIUS,
    JOINT_COLOR_NAMES,
    JOINT_COLORS,
    LINE_PX,
    LINE_UNITS,
    NORMAL_COLOR,
    POINT_SIZE,
    RGB,
    joint_color,
)
from dhscope.app.viewer.uncertainty_layer import UncertaintyConesLayer
from dhscope.identify.identification import Identification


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
        self.points = PointsLayer(scene, self._child("points"))
        """Each joint's recorded points."""
        self.fits = FitsLayer(scene, self._child("fits"))
        """The circles (lines) fitted to them."""
        self.axes = AxesLayer(scene, self._child("axes"))
        """The joint axes."""
        self.uncertainty = UncertaintyConesLayer(scene, self._child("uncertainty"))
        """The axes' direction uncertainty, as cones."""
        self.normals = NormalsLayer(scene, self._child("normals"))
        """The common normals."""
        self.frames = FramesLayer(scene, self._child("frames"))
        """The DH frames."""
        self.stick = StickRobotLayer(scene, self._child("stick"))
        """The identified chain."""
        self.nominal = NominalRobotLayer(scene, self._child("nominal"))
        """The nominal chain."""
        self._layers: dict[LayerName, Layer] = {
            "points": self.points,
            "fits": self.fits,
            "axes": self.axes,
            "uncertainty": self.uncertainty,
            "normals": self.normals,
            "frames": self.frames,
            "stick": self.stick,
            "nominal": self.nominal,
        }
        """The same layers by name, in drawing order (:data:`LAYER_NAMES`)."""
        self._stale: set[LayerName] = set()
        self._ident: Identification | None = None
        self._q: np.ndarray | None = None
        if visibility:
            self.set_visibility(visibility)

    def _child(self, name: LayerName) -> str:
        return f"{self._root}/{name}"

    @property
    def root(self) -> str:
        """Name of the parent of every layer."""
        return self._root

    @property
    def layers(self) -> Mapping[LayerName, Layer]:
        """The layers by name."""
        return dict(self._layers)

    def __getitem__(self, name: LayerName) -> Layer:
        """The layer called ``name`` (the typed attributes are the same objects)."""
        return self._layers[name]

    @property
    def scale(self) -> SceneScale | None:
        """The sizes in use (None before the first update)."""
        return self.points.scale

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
        for name, layer in self._layers.items():
            if name not in visibility:
                continue
            on = visibility[name]
            if on and name in self._stale and self._ident is not None:
                layer.update(self._ident, self._q)
                self._stale.discard(name)
            layer.set_visible(on)

    def label_specs(self) -> list[LabelSpec]:
        """Labels of the visible layers (axes, frames) for a label board."""
        out: list[LabelSpec] = []
        for layer in (self.axes, self.frames):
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
    "BASE_FRAME_SCALE",
    "CENTRE_RADIUS",
    "DEFAULT_LAYER_PRESET",
    "FAR_FRAME_FACTOR",
    "FRAME_AXES_LENGTH",
    "FRAME_AXES_RADIUS",
    "JOINT_COLORS",
    "JOINT_COLOR_NAMES",
    "LAYER_NAMES",
    "LAYER_PRESETS",
    "LINE_PX",
    "LINE_UNITS",
    "NORMAL_COLOR",
    "POINT_SIZE",
    "RGB",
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
    "UncertaintyConesLayer",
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
