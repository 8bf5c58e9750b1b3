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
from dhscope.app.viewer.step_text import StepBlocks
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.app.viewer.tabs.tables import add_dh_switch
from dhscope.identify.conventions import DHConvention
from dhscope.identify.numbers import fmt_length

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
        self.prev_step = gui.add_button("Previous", icon=viser.Icon.PLAYER_TRACK_PREV)
        self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
        self.next_step = gui.add_button("Next", icon=viser.Icon.PLAYER_TRACK_NEXT)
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
        self.row = gui.add_markdown("")
        self.text = gui.add_markdown("")
        self.normal_folder = gui.add_folder("Where the normal sits", visible=False)
        with self.normal_folder:
            self.normal = gui.add_slider(
                "Offset (mm)",
                min=-500.0,
                max=500.0,
                step=NORMAL_STEP_MM,
                initial_value=0.0,
                hint="Move the common normal of the parallel pair along the axes: d changes, "
                "the robot does not.",
            )
            self.normal_text = gui.add_markdown("")
        self.why_folder = gui.add_folder("Why", expand_by_default=False, visible=False)
        with self.why_folder:
            self.why = gui.add_markdown("")
        self.careful_folder = gui.add_folder("Careful", expand_by_default=False, visible=False)
        with self.careful_folder:
            self.careful = gui.add_markdown("")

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

        def move(delta: int) -> Callable[[Any], None]:
            def fn(_: Any) -> None:
                with w.state.lock:
                    view = w.state.view
                    view.stepping, view.playing = True, False
                    view.step = max(0, min(int(self.step.max), view.step + delta))
                    view.phase = 0.0  # at frame i-1: Play or the Motion slider moves it

            return fn

        w.wire(self.prev_step.on_click)(move(-1))
        w.wire(self.next_step.on_click)(move(+1))

        @w.wire(self.play.on_click)
        def _(_: Any) -> None:
            with w.state.lock:
                view = w.state.view
                view.stepping, view.playing = True, not view.playing
                if view.playing and view.phase >= PHASE_MAX and view.step >= int(self.step.max):
                    view.step, view.phase = 0, 0.0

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
        """Show the stepper's position and explanation."""
        with self._w.syncing():
            self.stepping.value = stepping
            self.step.max = max(count - 1, 1)
            self.step.disabled = count <= 1
            self.step.value = step
            self.phase.value = round(phase / PHASE_STEP) * PHASE_STEP
            label = "Pause" if playing else "Play"
            if self.play.label != label:
                self.play.label = label
                self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
            if text:
                set_content(self.text, text)

    def show_convention(self, convention: DHConvention) -> None:
        """The Motion slider's marks and hint in ``convention``'s order of motions."""
        if convention == self._convention:
            return
        self._convention = convention
        self.phase._marks = CRAIG_MARKS if convention == "modified" else STANDARD_MARKS  # type: ignore[attr-defined]
        self.phase.hint = MOTION_HINTS[convention]

    def show_blocks(self, blocks: StepBlocks | None, shift: NormalShift | None, step: int) -> None:
        """The step's three blocks, its DH row, and "where the normal sits" (parallel pairs).

        Args:
            blocks: From :func:`~app.viewer.step_text.step_blocks`; None: not stepping.
            shift: What moving the normal does (None: not a parallel pair).
            step: The step shown.
        """
        with self._w.syncing():
            if blocks is None:
                for handle in (self.row, self.text, self.why, self.careful, self.normal_text):
                    set_content(handle, "")
                self.normal_folder.visible = self.why_folder.visible = False
                self.careful_folder.visible = False
                return
            set_content(self.row, blocks.row)
            set_content(self.text, f"**{blocks.title}**\n\n{blocks.what}")
            set_content(self.why, blocks.why)
            set_content(self.careful, blocks.careful)
            self.why_folder.visible = bool(blocks.why)
            self.careful_folder.visible = bool(blocks.careful)
            self.normal_folder.visible = shift is not None
            if shift is not None:
                mm = round(shift.offset * 1e3 / NORMAL_STEP_MM) * NORMAL_STEP_MM
                if self.normal.value != mm:
                    self.normal.value = mm
                set_content(
                    self.normal_text,
                    f"d{step} = {fmt_length(shift.d)}, d{step + 1} = {fmt_length(shift.d_next)}; "
                    f"forward kinematics unchanged: {shift.fk_change * 1e3:.3f} mm",
                )


__all__ = ["PHASE_MAX", "PHASE_STEP", "StepTab"]
