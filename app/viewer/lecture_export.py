"""The step-by-step construction of an identification, recorded as one offline HTML file.

A teacher puts the file on a course page or opens it in a lecture hall without a
server: viser's own scene serializer records the scene nodes the Step tab draws
(:class:`~app.viewer.step_scene.FrameStepper`, or the modified construction's
:class:`~app.viewer.modified_step_scene.ModifiedStepper`), step after step, each
elementary motion in :data:`FRAMES_PER_MOTION` frames of :data:`MOTION_SECONDS`, each
step held before and after its motions so that a lecture can pause on it, and
``as_html()`` wraps the recording in viser's built client with its playback bar. The
serializer records scene nodes, not GUI panels: the step's title, the motion playing,
the DH row and the transform A_i go into the scene as one caption label, at the top
left of the opening view. The file holds everything (client, scene, caption) and
requests nothing from the network.
"""

from __future__ import annotations

import contextlib
import io
import re
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np
import viser

from dhscope.app.viewer.camera import CameraView, frame_points
from dhscope.app.viewer.layers import SceneScale
from dhscope.app.viewer.modified_step_model import modified_motion_sizes, modified_step_count
from dhscope.app.viewer.modified_step_scene import ModifiedStepper
from dhscope.app.viewer.modified_step_text import modified_step_blocks
from dhscope.app.viewer.step_model import PHASE_MAX, ZERO_MOTION, motion_sizes, step_count
from dhscope.app.viewer.step_scene import FrameStepper
from dhscope.app.viewer.step_schedule import MOTION_SECONDS, STEP_HOLD_SECONDS
from dhscope.app.viewer.step_text import StepBlocks, step_blocks
from dhscope.app.viewer.step_transform import (
    Factor,
    modified_factors,
    standard_factors,
    transform_lines,
)
from dhscope.app.viewer.viser_private import move_every_camera
from dhscope.identify.errors import InputError
from dhscope.identify.forms.modified import DHConvention
from dhscope.identify.pipeline import Identification

FRAMES_PER_MOTION = 12
"""Recorded frames per elementary motion: 10 per second at speed 1, smooth enough for
a slow motion, and a few kB each."""

END_HOLD_SECONDS = 2.0
"""Seconds each step stays at frame i once its motions are done."""

MAX_BYTES = 30 * 2**20
"""Largest lecture file written (30 MB): what a course page takes."""

VIEW_SIZE = (1280, 800)
"""The canvas (px) the opening view and the labels are laid out for (a 16:10 screen)."""

CAMERA_FRAMES = 8
"""Frames of the camera's glide to the next step."""

CAMERA_SECONDS = 0.8
"""Seconds the glide takes (before the step's hold)."""

CAPTION_MARGIN_PX = 24.0
"""The caption's top-left corner, this far (px) inside the opening view's corner."""

CAMERA_DISTANCE = (1.6, -1.9, 1.2)
"""Direction (x, y, z) the opening view looks from, towards the robot (front-right,
above: as the viewer's first view)."""

_MARKUP = re.compile(r"\*\*|`|▶ ")
"""Markdown emphasis, code ticks and the current-motion marker: not in a plain label."""

_ESCAPED = re.compile(r"\\(.)")
"""A markdown escape (``\\_``): the character itself in a label."""

_MOTION_LINE = re.compile(r"\d\. ")
"""A line of the step's text that is one of its four motions (``2. slide d ...``)."""


@dataclass(frozen=True)
class LectureFile:
    """One recorded construction."""

    html: str
    """The self-contained HTML document."""
    seconds: float
    """Its playback length (s)."""
    steps: int
    """Steps recorded."""


def _plain(markdown: str) -> str:
    """Markdown as a label shows it: no emphasis, ticks or escapes."""
    return _ESCAPED.sub(r"\1", _MARKUP.sub("", markdown))


def lecture_title(source_label: str, preset: str) -> str:
    """The caption's first line: what was identified (a source's markdown label, made
    plain) and under which conventions."""
    return f"dhscope · {_plain(source_label)} · conventions: {preset}"


def _caption(title: str, blocks: StepBlocks, step: int, factors: tuple[Factor, ...]) -> str:
    """The caption label: the identification, the step, its motions (the one playing
    marked with an arrow), and A_i."""
    lines = [title, blocks.title]
    for line in blocks.what.splitlines():
        if _MOTION_LINE.match(line):
            lines.append(("→ " if "▶" in line else "   ") + _plain(line))
    row = _table_row(blocks.row)
    if row:
        lines.append(row)
    lines += transform_lines(step, factors)
    return "\n".join(lines)


def _table_row(markdown: str) -> str:
    """The step's one-row DH table (markdown) as one line: ``DH row 2: θ2 = ..., d2 = ...``."""
    rows = [line for line in markdown.splitlines() if line.startswith("|")]
    if len(rows) < 3:
        return ""
    names = [c.strip() for c in rows[0].strip("|").split("|")]
    cells = [_plain(c).strip() for c in rows[2].strip("|").split("|")]
    pairs = ", ".join(f"{n} = {c}" for n, c in zip(names[1:], cells[1:], strict=True))
    return f"DH row {cells[0]} (the table's): {pairs}"


@dataclass(frozen=True)
class _Construction:
    """One construction's scene and what its steps are."""

    scene: FrameStepper | ModifiedStepper
    """Draws a step at a phase: ``show(ident, step, phase, view)``."""
    count: int
    """Steps."""
    blocks: Callable[[int, float], StepBlocks]
    """A step's text at a phase."""
    factors: Callable[[int], tuple[Factor, ...]]
    """A step's A_i factors (none for step 0)."""
    sizes: Callable[[int], tuple[float, float, float, float]]
    """A step's motion sizes, in playing order."""


def _construction(
    scene_api: viser.SceneApi, ident: Identification, dh: DHConvention
) -> _Construction:
    if dh == "modified":
        return _Construction(
            ModifiedStepper(scene_api, "/construction"),
            modified_step_count(ident),
            partial(modified_step_blocks, ident),
            lambda s: modified_factors(ident, s) if s > 0 else (),
            partial(modified_motion_sizes, ident),
        )
    return _Construction(
        FrameStepper(scene_api, "/construction"),
        step_count(ident),
        partial(step_blocks, ident),
        lambda s: standard_factors(ident, s) if s > 0 else (),
        partial(motion_sizes, ident),
    )


def _ease(t: float) -> float:
    """Smoothstep: a camera glide that starts and ends at rest."""
    return t * t * (3.0 - 2.0 * t)


def _caption_point(view: CameraView) -> np.ndarray:
    """The world point at the top left of ``view``, at the depth of what it looks at."""
    depth = float(np.linalg.norm(view.look_at - view.position))
    return view.unproject(np.array([CAPTION_MARGIN_PX, CAPTION_MARGIN_PX]), depth)


def _move_camera(server: viser.ViserServer, view: CameraView) -> None:
    """Record a camera move to ``view``. viser 1.1.1 moves cameras per client only (no
    client is connected here) and its initial camera only sets where "reset view"
    goes; the recording takes the same messages a client's camera handle sends."""
    move_every_camera(server, view.look_at, view.position)


def _opening_view(ident: Identification) -> CameraView:
    """The view that frames the whole robot, from the front-right and above."""
    scale = SceneScale.of(ident)
    centre = (scale.lo + scale.hi) / 2
    eye = centre + np.array(CAMERA_DISTANCE) * max(scale.extent, 0.1)
    start = CameraView(
        position=eye, look_at=centre, width=VIEW_SIZE[0], height=VIEW_SIZE[1], panel_fraction=0.0
    )
    return frame_points(np.array([scale.lo, scale.hi]), start)


def record_lecture(
    ident: Identification, *, title: str, dh: DHConvention = "standard"
) -> LectureFile:
    """Record the step-by-step construction of ``ident`` as one offline HTML file.

    Args:
        ident: The identification (as the viewer computed it).
        title: The first line of the caption (what was identified, plain text).
        dh: Which construction: standard DH, or Craig's modified DH.

    Raises:
        InputError: The recording would be over :data:`MAX_BYTES`.
    """
    # A server on the loopback interface only: nothing connects to it; the serializer
    # records what it would send. Its start and stop banners are no news to a user of
    # the command, and would mix with what the command prints.
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        return _record(server, ident, title, dh)
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def _record(
    server: viser.ViserServer, ident: Identification, title: str, dh: DHConvention
) -> LectureFile:
    view = _opening_view(ident)
    server.initial_camera.position = tuple(view.position)
    server.initial_camera.look_at = tuple(view.look_at)
    server.initial_camera.up = (0.0, 0.0, 1.0)
    scale = SceneScale.of(ident)
    server.scene.add_grid(
        "/grid",
        width=3 * scale.extent,
        height=3 * scale.extent,
        cell_size=0.1,
        section_size=0.5,
        position=np.array([*((scale.lo[:2] + scale.hi[:2]) / 2), min(float(scale.lo[2]), 0.0)]),
    )
    build = _construction(server.scene, ident, dh)
    caption = server.scene.add_label(
        "/caption", title, position=_caption_point(view), anchor="top-left"
    )
    recorder = server.get_scene_serializer()
    seconds = 0.0
    shown = view

    def frame(step: int, phase: float, hold: float, camera: CameraView | None = None) -> None:
        nonlocal seconds, shown
        if camera is not None:
            shown = camera
            _move_camera(server, camera)
            caption.position = _caption_point(camera)
        build.scene.show(ident, step, phase, shown)
        caption.text = _caption(title, build.blocks(step, phase), step, build.factors(step))
        recorder.insert_sleep(hold)
        seconds += hold

    for step in range(build.count):
        # The camera glides to what the step is about (a wrist step of a few cm fills
        # the view), then the step is held before its motions play.
        goal = frame_points(build.scene.focus_points(ident, step), view)
        start = shown
        for f in range(1, CAMERA_FRAMES + 1):
            t = _ease(f / CAMERA_FRAMES)
            between = replace(
                goal,
                position=(1 - t) * start.position + t * goal.position,
                look_at=(1 - t) * start.look_at + t * goal.look_at,
            )
            frame(step, 0.0, CAMERA_SECONDS / CAMERA_FRAMES, between)
        frame(step, 0.0, STEP_HOLD_SECONDS)
        sizes = build.sizes(step)
        for k in range(4):
            if sizes[k] <= ZERO_MOTION:
                continue
            for f in range(1, FRAMES_PER_MOTION + 1):
                frame(step, k + f / FRAMES_PER_MOTION, MOTION_SECONDS / FRAMES_PER_MOTION)
        if step > 0:
            frame(step, PHASE_MAX, END_HOLD_SECONDS)
    html = recorder.as_html()
    size = len(html.encode("utf-8"))
    if size > MAX_BYTES:
        raise InputError(
            f"the lecture file would be {size / 2**20:.1f} MB, over {MAX_BYTES / 2**20:.0f} MB",
            "export-html",
        )
    return LectureFile(html=html, seconds=seconds, steps=build.count)


__all__ = [
    "END_HOLD_SECONDS",
    "FRAMES_PER_MOTION",
    "MAX_BYTES",
    "LectureFile",
    "lecture_title",
    "record_lecture",
]
