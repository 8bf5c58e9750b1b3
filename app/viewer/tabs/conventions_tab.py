"""The Conventions tab: the preset, every convention field, and what the last change did.

Each field's widget follows the one definition of the conventions
(:mod:`identify.conventions`): a dropdown for enumerated fields (``choices()``), a
checkbox for flags, a number for tolerances (typed in degrees and millimetres).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

import viser

from dhscope.app.viewer.state import ConventionChoice
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.app.viewer.typed import MM_PER_M, format_number, parse_positive
from dhscope.app.viewer.viser_private import gui_uuid
from dhscope.identify.geometry.conventions import PRESETS, Conventions, Preset, choices

CONVENTION_LABELS: dict[str, str] = {
    "sign_rule": "Sign rule",
    "parallel_origin": "Parallel origin",
    "circle_fit": "Circle fit",
    "direction_rule": "Axis direction",
    "tolerance_mode": "Tolerance mode",
    "intersection": "Intersection",
    "base_frame": "Base frame",
    "prismatic_axis": "Prismatic axis",
    "raw_tolerance": "Raw tolerance",
    "angle_tolerance": "Angle tol. (deg)",
    "distance_tolerance": "Distance tol. (mm)",
    "copy_previous_x": "Copy previous x",
    "orthonormal_frames": "Orthonormal frames",
    "refine": "Refine (all samples)",
    "robust_loss": "Robust loss",
}
"""Panel label per convention field (unknown fields get their name)."""

CONVENTION_HINTS: dict[str, str] = {
    "sign_rule": "Sign of a common normal x where both signs are valid.",
    "parallel_origin": "Where a parallel pair's common normal sits: it sets that row's d.",
    "circle_fit": "algebraic: the paper's least squares; geometric: orthogonal distances.",
    "direction_rule": "Orientation of revolute axes.",
    "tolerance_mode": "raw: the paper's 1e-3 on dual numbers; metric: an angle and a distance.",
    "intersection": "Origin of intersecting axes that do not quite meet (noise).",
    "base_frame": "Frame 0: the base frame, or computed from axis 1.",
    "raw_tolerance": "Raw mode: tolerance on both dual-number parts.",
    "angle_tolerance": "Metric mode: axes within this angle are parallel.",
    "distance_tolerance": "Metric mode: axes closer than this meet.",
    "copy_previous_x": "Paper: an x aligned with the previous one within tolerance is copied.",
    "prismatic_axis": "Where a prismatic axis line sits: its position is not measurable.",
    "orthonormal_frames": "Frames exactly orthonormal and on their axes (the paper's are not).",
    "refine": "Fit the whole chain to every sample at once (maximum likelihood), with ± std.",
    "robust_loss": "linear: least squares; soft_l1 / huber down-weight outlying samples.",
}
"""Hover hint per convention field."""

NUMBER_SCALES: dict[str, tuple[float, float]] = {
    "angle_tolerance": (180.0 / math.pi, 0.01),
    "distance_tolerance": (MM_PER_M, 0.001),
    "raw_tolerance": (1.0, 1e-5),
}
"""Numeric convention fields: (shown per SI unit, typical step). They are text fields:
viser's number input rounds what is typed to its step (0.003 deg became 0.0)."""

APPLIES_IN_MODE: dict[str, str] = {
    "raw_tolerance": "raw",
    "angle_tolerance": "metric",
    "distance_tolerance": "metric",
}
"""Fields that only apply in one tolerance mode: disabled in the other."""


def convention_label(name: str) -> str:
    """The panel's label of a convention field."""
    return CONVENTION_LABELS.get(name, name.replace("_", " "))


class ConventionsTab:
    """The Conventions tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._w = wiring
        self._has_nominal = False
        self._typed: dict[str, str] = {}
        self.inputs: dict[str, Any] = {}
        """Widget per convention field."""
        w = wiring
        self.preset = gui.add_dropdown(
            "Preset",
            tuple(PRESETS),
            initial_value="recommended",
            hint="paper: the paper's public code (Table II); recommended: for new work.",
        )

        @w.wire(self.preset.on_update)
        def _(event: Any) -> None:
            preset: Preset = event.target.value
            w.forget_refused(self.inputs.values())  # the preset's values replace them
            w.edit(lambda s: setattr(s, "conventions", s.conventions.with_preset(preset)))

        defaults = Conventions()
        for f in dataclasses.fields(Conventions):
            if f.name == "preset":
                continue
            label = convention_label(f.name)
            hint = CONVENTION_HINTS.get(f.name)
            value = getattr(defaults, f.name)
            options = choices(f.name)
            if options:
                handle: Any = gui.add_dropdown(label, options, initial_value=value, hint=hint)
            elif isinstance(value, bool):
                handle = gui.add_checkbox(label, value, hint=hint)
            elif isinstance(value, float):
                scale = NUMBER_SCALES.get(f.name, (1.0, 1e-4))[0]
                handle = gui.add_text(label, format_number(value * scale), hint=hint)
            else:
                continue
            self.inputs[f.name] = handle
            w.wire(handle.on_update)(self._callback(f.name))
        self.refused_note = gui.add_markdown("")
        """Typed values not applied, and why (the fields keep what was typed)."""
        self.change_info = gui.add_markdown("")

    def _callback(self, name: str) -> Callable[[Any], None]:
        scale = NUMBER_SCALES.get(name, (1.0, 0.0))[0]
        w = self._w

        def fn(event: Any) -> None:
            value = event.target.value
            if name in NUMBER_SCALES:
                typed = str(value).strip()
                value = parse_positive(typed, convention_label(name)) / scale
                self._typed[name] = typed
            with w.state.lock:
                w.state.conventions = w.state.conventions.with_override(
                    name, value, has_nominal=self._has_nominal
                )

        return fn

    def show(self, choice: ConventionChoice, conv: Conventions, has_nominal: bool) -> None:
        """Show the preset and every resolved convention."""
        self._has_nominal = has_nominal
        self._w.has_nominal = has_nominal
        self._w.set(self.preset, choice.preset)
        for name, handle in self.inputs.items():
            value = getattr(conv, name)
            if name in NUMBER_SCALES:
                typed = self._typed.get(name)
                shown = value * NUMBER_SCALES[name][0]
                # Keep the text as typed when it means the value in use ("0.0030").
                if typed is None or not math.isclose(float(typed), shown, rel_tol=1e-9):
                    typed = format_number(shown)
                value = typed
            self._w.set(handle, value)
            mode = APPLIES_IN_MODE.get(name)
            disabled = mode is not None and conv.tolerance_mode != mode
            if handle.disabled != disabled:
                handle.disabled = disabled

    def show_refused(self) -> None:
        """Say which typed values are not applied (next to the fields)."""
        labels = {gui_uuid(h): convention_label(n) for n, h in self.inputs.items()}
        with self._w.syncing():
            set_content(self.refused_note, self._w.refused_markdown(labels))

    def show_change(self, text: str) -> None:
        """What the last change did (kinematics, table)."""
        with self._w.syncing():
            set_content(self.change_info, text)


__all__ = [
    "CONVENTION_HINTS",
    "CONVENTION_LABELS",
    "NUMBER_SCALES",
    "ConventionsTab",
    "convention_label",
]
