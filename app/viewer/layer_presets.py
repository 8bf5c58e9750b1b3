"""Which layers there are, the named sets of them the View tab offers, and the colour
legend of what is shown."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal, get_args

from dhscope.app.viewer.scene_style import (
    BASE_ORIGIN_COLOR,
    FRAME_ORIGIN_COLOR,
    NOMINAL_COLOR,
    NORMAL_COLOR,
    RGB,
    STICK_COLOR,
    joint_color,
)

LayerName = Literal[
    "points", "fits", "axes", "uncertainty", "normals", "frames", "stick", "nominal"
]
"""The layers :class:`SceneLayers` holds (the app's own ``urdf`` layer is not one)."""


LAYER_NAMES: tuple[LayerName, ...] = get_args(LayerName)
"""Every layer, in drawing order."""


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
