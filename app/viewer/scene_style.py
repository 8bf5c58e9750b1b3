"""How the identification's scene looks: colours per joint and per kind of line, line
widths in screen pixels, and marker sizes as fractions of the robot's extent
(:class:`~app.viewer.layer_base.SceneScale`)."""

from __future__ import annotations

from typing import Final, Literal

import numpy as np

RGB = tuple[int, int, int]
"""A colour, 0-255 per channel."""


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


NORMAL_COLOR: RGB = (150, 95, 45)
"""Common normals: brown, distinct from every joint colour, and mid-dark so that it
reads on the light and the dark panel and scene alike (near-black, as the chain and
the base were, made three legend squares nobody could tell apart)."""


STICK_COLOR: RGB = (120, 120, 120)
"""The identified chain's stick robot: mid grey (readable on light and dark)."""


NOMINAL_COLOR: RGB = (0, 190, 210)
"""The nominal chain's stick robot: cyan, so that it reads apart from the identified one."""


BASE_ORIGIN_COLOR: RGB = (150, 70, 230)
"""Origin sphere of frame 0, to tell the base apart from the other frames: violet,
apart from the frames' yellow, the joints' colours and teach mode's magenta."""


FRAME_ORIGIN_COLOR: RGB = (236, 236, 0)
"""Origin sphere of frames 1..n (viser's default yellow)."""


POINT_SIZE = 0.003
"""Raw points: 0.3 % of the extent (~4.5 mm for the UR3 recording's 1.5 m box
diagonal), visible but thin enough for the fitted circle to show through."""


LINE_UNITS: Final[Literal["screen"]] = "screen"
"""Every line of the scene (circles, axes' lines, normals, sticks, rims, leaders) has
its width in screen pixels: one kind of line, one shader program. viser draws a
world-unit line twice (an opaque core and an alpha-blended antialiasing fringe), each
with a shader program of its own beside the one screen-unit lines use; a page compiles
each program on first use (50-110 ms apiece in software WebGL) and the fringe doubles
every line's draw. All lines in pixels measured the demo's first table 2.6 -> 1.7 s in
headless Chromium (tests/benchmarks/bench_viewer_browser.py), and a line keeps its
width however far the camera is: a circle at the back is as readable as one in front."""


LINE_PX = 2.5
"""Fitted circles, lines and common normals (screen px)."""


CENTRE_RADIUS = 0.006
"""Circle-centre spheres, as a fraction of the extent."""


CIRCLE_SAMPLES = 48
"""Control points of a fitted circle's closed spline: 7.5 deg apart, which
Catmull-Rom interpolation makes indistinguishable from a circle."""


AXIS_MARGIN = 0.15
"""Joint-axis arrows reach this fraction of the extent beyond the robot's bounds
(projected on the axis), so that where two axes meet is always on screen."""


AXIS_SHAFT_PX = 3.0
"""Joint axis arrows' shafts (screen px), a little heavier than the fitted lines."""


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


STICK_PX = 3.5
"""Stick-robot links (screen px): a little heavier than the fitted lines."""


STICK_FRAME_LENGTH = 0.025
"""Stick-robot frame axes (fraction of the extent): half the DH frames'."""


FAR_FRAME_FACTOR = 2.0
"""Frame origins farther than this many robot extents from the robot's points are
not part of the scene's size (see :meth:`SceneScale.of`), nor of the axes' span."""


LABEL_OFFSET = 0.25
"""Frame labels sit this fraction of the axes' length off the origin (along x+y)."""


def joint_color(j: int) -> RGB:
    """Colour of joint ``j`` (1-based)."""
    return JOINT_COLORS[(j - 1) % len(JOINT_COLORS)]


def rgb_array(color: RGB) -> np.ndarray:
    return np.array(color, dtype=np.uint8)
