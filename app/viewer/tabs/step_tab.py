"""The Step tab: the step-by-step construction of the DH frames (controls and text).

The scene side (what is drawn at each step and phase) is :mod:`app.viewer.step_scene`;
this tab records which step and phase the user wants, and shows the step's text.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser

from dhscope.app.viewer.modified_step_text import CRAIG_MARKS
from dhscope.app.viewer.step_model import NormalShift
from dhscope.app.viewer.step_text import StepBlocks, normal_cost_markdown
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.app.viewer.tabs.tables_tab import add_dh_switch
from dhscope.app.viewer.viser_private import HotkeyKey, set_slider_marks
from dhscope.identify.geometry.conventions import DHConvention

PHASE_MAX = 4.0
"""The four elementary motions of a DH row (theta, d, a, alpha) span phase 0..4."""

PHASE_STEP = 0.05
"""Motion slider resolution (a twentieth of one elementary motion)."""

SPEEDS = (0.25, 4.0)
"""Play speed range (x): a quarter to four times the normal pace."""

STANDARD_MARKS: tuple[tuple[float, str], ...] = (
    (0.0, "θ"),
    (1.0, "d"),
    (2.0, "a"),
    (3.0, "α"),
    (4.0, "✓"),
)
"""The Motion slider's marks in standard DH (modified: ``CRAIG_MARKS``)."""

MOTION_HINTS: dict[DHConvention, str] = {
    "standard": "Frame i-1 onto frame i: rotate theta about z, slide d along z, "
    "slide a along x, twist alpha about x.",
    "modified": "Frame i-1 onto frame i (Craig): twist alpha about x, slide a along x, "
    "rotate theta about the new z, slide d along it.",
}
"""The Motion slider's hint per convention."""

NORMAL_STEP_MM = 1.0
"""Resolution of "where the normal sits" (mm)."""

PREVIOUS, PLAY, PAUSE, NEXT = "Previous", "Play", "Pause", "Next"
"""The control row's buttons (Play reads Pause while playing)."""

CONTROL_LABELS = (PREVIOUS, PLAY, NEXT)
"""The control row as it starts."""

TEXT_BOX_RESERVE_PX = 500
"""Height (px) of the page above and around the step's text box: the header, the tab
bar, the DH switch, the checkbox, the control row, the three sliders and the text
size menu (measured at 1400x900 and 1920x1080): the box takes the rest of the
window's height."""

NORMAL_FOLDER_PX = 150
"""Height (px) of the "where the normal sits" folder, when shown above the text."""

TEXT_SIZES: dict[str, float] = {"Normal": 1.0, "Large": 1.3, "Projector": 1.7}
"""The text size menu: the step's text and the scene's labels, times the default."""

KEYS: tuple[tuple[str, HotkeyKey, str], ...] = (
    (PREVIOUS, "arrowleft", "Previous step (←)"),
    (NEXT, "arrowright", "Next step (→)"),
    (PLAY, "space", "Play / pause the construction (space)"),
)
"""Keyboard shortcuts of the control row (viser's public command hotkeys; they also
list in its command palette, Ctrl+K): the button, the key, the palette's label.
viser ignores them while a text field has the focus. Arrow keys also turn viser's
camera while held; a tap turns it by a few degrees before the step's framing."""

TEXT_BOX_MIN_PX = 160
"""The text box is never lower than this (px), even in a short window."""


class StepTab:
    """The Step tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._w = wiring
        w = wiring
        self.dh_switch = add_dh_switch(gui, wiring)
        """Standard / Modified: which frames the construction builds."""
        self.stepping = gui.add_checkbox(
            "Show the construction", False, hint="Build the DH frames one at a time."
        )
        self.controls = gui.add_button_group("Steps", CONTROL_LABELS)
        """Previous / Play (Pause while playing) / Next, in one row above the text: the
        text scrolls in its own box, so the row never leaves the view."""
        self.step = gui.add_slider("Step", min=0, max=1, step=1, initial_value=0)
        self.phase = gui.add_slider(
            "Motion",
            min=0.0,
            max=PHASE_MAX,
            step=PHASE_STEP,
            initial_value=0.0,
            marks=STANDARD_MARKS,
            hint=MOTION_HINTS["standard"],
        )
        self._convention: DHConvention = "standard"
        self.speed = gui.add_slider(
            "Speed",
            min=SPEEDS[0],
            max=SPEEDS[1],
            step=0.25,
            initial_value=1.0,
            hint="Play speed: 1 is 1.2 s per motion.",
        )
        self.text_size = gui.add_dropdown(
            "Text size",
            tuple(TEXT_SIZES),
            initial_value="Normal",
            hint="The step's text and the scene's labels, larger for a projector.",
        )
        self.normal_folder = gui.add_folder("Where the normal sits", visible=False)
        with self.normal_folder:
            self.normal = gui.add_slider(
                "Offset (mm)",
                min=-500.0,
                max=500.0,
                step=NORMAL_STEP_MM,
                initial_value=0.0,
                hint="Move the common normal of the parallel pair along the axes: d changes; "
                "the forward kinematics only for exactly parallel axes stays the same.",
            )
            self.normal_text = gui.add_markdown("")
        self.text = gui.add_markdown("")
        """The step's text in a box of its own height (what happens, its DH row, Why and
        Careful folded): a long text scrolls inside it, not the panel."""
        self._blocks: tuple[StepBlocks | None, bool] = (None, False)

        @w.wire(self.text_size.on_update)
        def _(event: Any) -> None:
            scale = TEXT_SIZES.get(str(event.target.value), 1.0)
            w.edit(lambda s: setattr(s.view, "text_scale", scale))

        @w.wire(self.speed.on_update)
        def _(event: Any) -> None:
            speed = float(event.target.value)
            w.edit(lambda s: setattr(s.view, "speed", min(max(speed, SPEEDS[0]), SPEEDS[1])))

        @w.wire(self.normal.on_update)
        def _(event: Any) -> None:
            offset = float(event.target.value) / 1e3
            with w.state.lock:
                view = w.state.view
                view.normal_step, view.normal_offset = view.step, offset

        @w.wire(self.stepping.on_update)
        def _(event: Any) -> None:
            on = bool(event.target.value)
            w.edit(lambda s: setattr(s.view, "stepping", on))

        def move(delta: int) -> None:
            with w.state.lock:
                view = w.state.view
                view.stepping, view.playing = True, False
                view.step = max(0, min(int(self.step.max), view.step + delta))
                view.phase = 0.0  # at frame i-1: Play or the Motion slider moves it

        def play() -> None:
            with w.state.lock:
                view = w.state.view
                view.stepping, view.playing = True, not view.playing
                if view.playing and view.phase >= PHASE_MAX and view.step >= int(self.step.max):
                    view.step, view.phase = 0, 0.0

        actions: dict[str, Callable[[], None]] = {
            PREVIOUS: lambda: move(-1),
            NEXT: lambda: move(+1),
            PLAY: play,
            PAUSE: play,
        }

        @w.wire(self.controls.on_click)
        def _(event: Any) -> None:
            action = actions.get(str(event.target.value))
            if action is not None:
                action()

        self.keys: list[viser.CommandHandle] = []
        """The control row's keyboard shortcuts (:data:`KEYS`)."""
        for button, key, label in KEYS:
            command = gui.add_command(label, hotkey=key, description="Step tab")
            w.wire(command.on_trigger)(lambda _, act=actions[button]: act())
            self.keys.append(command)

        @w.wire(self.step.on_update)
        def _(event: Any) -> None:
            with w.state.lock:
                view = w.state.view
                view.stepping, view.playing = True, False
                view.step, view.phase = int(event.target.value), 0.0

        @w.wire(self.phase.on_update)
        def _(event: Any) -> None:
            with w.state.lock:
                view = w.state.view
                view.stepping, view.playing = True, False
                view.phase = float(event.target.value)

    def show(
        self, *, count: int, step: int, phase: float, stepping: bool, playing: bool, text: str
    ) -> None:
        """Show the stepper's position (``text``: replaces the step's text when given)."""
        with self._w.syncing():
            assign(self.stepping, stepping)
            self.step.max = max(count - 1, 1)
            self.step.disabled = count <= 1
            assign(self.step, step)
            assign(self.phase, round(phase / PHASE_STEP) * PHASE_STEP)
            options = (PREVIOUS, PAUSE if playing else PLAY, NEXT)
            if tuple(self.controls.options) != options:
                self.controls.options = options
            if text:
                set_content(self.text, text)

    def show_convention(self, convention: DHConvention) -> None:
        """The Motion slider's marks and hint in ``convention``'s order of motions."""
        if convention == self._convention:
            return
        self._convention = convention
        set_slider_marks(self.phase, CRAIG_MARKS if convention == "modified" else STANDARD_MARKS)
        self.phase.hint = MOTION_HINTS[convention]

    def show_blocks(self, blocks: StepBlocks | None, shift: NormalShift | None, step: int) -> None:
        """The step's text, its DH row, and "where the normal sits" (parallel pairs).

        Args:
            blocks: From :func:`~app.viewer.step_text.step_blocks`; None: not stepping.
            shift: What moving the normal does (None: not a parallel pair).
            step: The step shown.
        """
        with self._w.syncing():
            if blocks is None:
                set_content(self.text, "")
                set_content(self.normal_text, "")
                self.normal_folder.visible = False
                return
            self.normal_folder.visible = shift is not None
            scale = TEXT_SIZES.get(str(self.text_size.value), 1.0)
            box = step_text_box(blocks, normal_shown=shift is not None, scale=scale)
            set_content(self.text, box)
            if shift is not None:
                mm = round(shift.offset * 1e3 / NORMAL_STEP_MM) * NORMAL_STEP_MM
                if self.normal.value != mm:
                    assign(self.normal, mm)
                set_content(self.normal_text, normal_cost_markdown(step, shift))


def assign(handle: Any, value: object) -> None:
    """Set a GUI input's value (``Any``: mypy reads viser 1.1.1's generic ``value``
    setter, which takes ``T | ndarray``, as read-only)."""
    handle.value = value


def step_text_box(blocks: StepBlocks, *, normal_shown: bool, scale: float = 1.0) -> str:
    """The step's text as one markdown in a box of bounded height: the title, what
    happens, the DH row, then *Why* and *Careful* folded (``<details>``). The box's
    height leaves the panel's controls above it in view (:data:`TEXT_BOX_RESERVE_PX`,
    more when the "where the normal sits" folder is shown)."""
    reserve = TEXT_BOX_RESERVE_PX + (NORMAL_FOLDER_PX if normal_shown else 0)
    parts = [
        f'<div class="dhscope-step-text" style="max-height: max({TEXT_BOX_MIN_PX}px, '
        f"calc(100vh - {reserve}px)); overflow-y: auto; padding-right: 4px; "
        f'font-size: {scale:g}em">',
        "",
        f"**{blocks.title}**",
        "",
        blocks.what,
        "",
        blocks.row,
        "",
    ]
    folded = (
        ("Why", blocks.why),
        ("Careful", blocks.careful),
        ("Transform A (factors and product)", blocks.transform),
    )
    for summary, body in folded:
        if body:
            parts += [
                f"<details><summary><b>{summary}</b></summary>",
                "",
                body,
                "",
                "</details>",
                "",
            ]
    parts.append("</div>")
    return "\n".join(parts)


__all__ = [
    "CONTROL_LABELS",
    "NEXT",
    "PAUSE",
    "PHASE_MAX",
    "PHASE_STEP",
    "PLAY",
    "PREVIOUS",
    "StepTab",
    "step_text_box",
]
