"""The View tab: which scene layers are drawn, nominal beside or over, joint sliders."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from dhscope.app.viewer.layers import LAYER_PRESETS, preset_layers
from dhscope.app.viewer.state import LAYER_KEYS
from dhscope.app.viewer.tabs.base import Wiring
from dhscope.app.viewer.typed import MM_PER_M
from dhscope.app.viewer.uncertainty_layer import MAX_FACTOR as MAX_CONE_FACTOR
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import escape_markdown

SLIDER_STEP_DEG = 0.5
"""Joint slider resolution for revolute joints (deg)."""

SLIDER_STEP_MM = 1.0
"""Joint slider resolution for prismatic joints (mm)."""

LAYER_LABELS: dict[str, str] = {
    "points": "Raw points",
    "fits": "Fitted circles / lines",
    "axes": "Joint axes and centres",
    "uncertainty": "Axis uncertainty (2σ cones, exaggerated)",
    "normals": "Common normals",
    "frames": "DH frames",
    "stick": "Identified chain",
    "nominal": "Nominal chain",
    "diagnosis": "Strict normals (near-parallel)",
    "urdf": "URDF model",
}
"""Checkbox label per layer key."""

TEACH_NOTE = (
    "**Teach mode is on**: only the step being built is drawn. Its controls (Previous, "
    "Play, Next; keys ← → and space) and its text are on the **Step** tab."
)
"""Under the presets while the construction is shown: where its controls are."""


@dataclass(frozen=True)
class JointSliderSpec:
    """What the joint sliders must look like (rebuilt only when this changes)."""

    joint_types: str
    """R/P per joint."""
    names: tuple[str, ...]
    """Joint names."""
    limits: tuple[tuple[float, float], ...]
    """(lower, upper) per joint (rad, m)."""


class LayersTab:
    """The View tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._gui = gui
        self._w = wiring
        w = wiring
        self._slider_spec: JointSliderSpec | None = None
        self.checkboxes: dict[str, viser.GuiCheckboxHandle] = {}
        """Visibility checkbox per layer key."""
        self.joint_sliders: list[viser.GuiSliderHandle[float]] = []
        """One per joint (deg or mm)."""
        self.presets = gui.add_button_group("Show", options=tuple(LAYER_PRESETS))
        self.teach_note = gui.add_markdown(TEACH_NOTE, visible=False)
        """Where the step controls are, while the construction is shown."""
        self.fit_view = gui.add_button(
            "Fit view", icon=viser.Icon.ZOOM_PAN, hint="Frame the whole robot."
        )
        self.legend = gui.add_markdown("")

        @w.wire(self.presets.on_click)
        def _(event: Any) -> None:
            preset = next(p for p in LAYER_PRESETS if p == event.target.value)  # a button's
            layers = preset_layers(preset)

            def apply(s: Any) -> None:
                s.view.layers = layers
                s.view.stepping = preset == "Teach"  # teach mode is the stepper
                s.view.playing = False

            w.edit(apply)

        @w.wire(self.fit_view.on_click)
        def _(_: Any) -> None:
            w.edit(lambda s: setattr(s.requests, "fit_view", True))

        with gui.add_folder("Layers"):
            for key in LAYER_KEYS:
                box = gui.add_checkbox(LAYER_LABELS.get(key, key), True)
                self.checkboxes[key] = box
                w.wire(box.on_update)(self._layer_callback(key))
            self.beside = gui.add_checkbox(
                "Nominal beside",
                False,
                hint="Draw the nominal chain and the URDF model beside the identified "
                "chain instead of over it.",
            )
            self.cone_factor = gui.add_number(
                "Cone factor (0: auto)",
                0.0,
                min=0.0,
                step=1.0,
                hint="Uncertainty cones: half-angle = 2σ × this; 0: chosen from the data "
                "(the median axis's cone a few degrees wide).",
            )

        @w.wire(self.beside.on_update)
        def _(event: Any) -> None:
            on = bool(event.target.value)
            w.edit(lambda s: setattr(s.view, "beside", on))

        @w.wire(self.cone_factor.on_update)
        def _(event: Any) -> None:
            value = float(event.target.value)
            if not (math.isfinite(value) and 0.0 <= value <= MAX_CONE_FACTOR):
                raise InputError(
                    f"must be 0 (from the data) or a factor up to {MAX_CONE_FACTOR:g}, "
                    f"not {value:g}",
                    "Cone factor (0: auto)",
                )
            w.edit(lambda s: setattr(s.view, "cone_factor", value or None))

        self.joint_folder = gui.add_folder("Joint values")
        with self.joint_folder:
            self.recording_pose = gui.add_button(
                "Recording pose", icon=viser.Icon.HOME, hint="Back to the initial positions."
            )
            self.readout = gui.add_markdown("")

        @w.wire(self.recording_pose.on_click)
        def _(_: Any) -> None:
            w.edit(lambda s: setattr(s.view, "q", None))

    def _layer_callback(self, key: str) -> Callable[[Any], None]:
        def fn(event: Any) -> None:
            on = bool(event.target.value)
            self._w.edit(lambda s: s.view.layers.__setitem__(key, on))

        return fn

    def show_layers(
        self,
        layers: dict[str, bool],
        available: Sequence[str],
        *,
        beside: bool = False,
        stepping: bool = False,
    ) -> None:
        """Layer checkboxes: values, and hidden when the layer has nothing to draw; the
        note pointing to the Step tab while the construction is shown (``stepping``)."""
        if self.teach_note.visible != stepping:
            self.teach_note.visible = stepping
        # Through Wiring.set: a toggle whose callback has not run yet is not undone.
        self._w.set(self.beside, beside)
        for key, box in self.checkboxes.items():
            self._w.set(box, layers.get(key, True))
            box.visible = key in available
        self.cone_factor.visible = "uncertainty" in available  # only with a refinement

    def show_readout(self, legend: str, readout: str) -> None:
        """The colour legend and the end-effector readout (pose, distance to the nominal)."""
        if self.legend.content != legend:
            self.legend.content = legend
        if self.readout.content != readout:
            self.readout.content = readout

    def set_joints(self, spec: JointSliderSpec, q: Sequence[float] | np.ndarray) -> None:
        """Joint sliders: rebuilt when the joints change, else only their values set."""
        if spec != self._slider_spec:
            for slider in self.joint_sliders:
                slider.remove()
            self.joint_sliders = []
            with self.joint_folder:
                for j, (jt, name, (lo, hi)) in enumerate(
                    zip(spec.joint_types, spec.names, spec.limits, strict=True), start=1
                ):
                    revolute = jt == "R"
                    scale = 180.0 / math.pi if revolute else MM_PER_M
                    step = SLIDER_STEP_DEG if revolute else SLIDER_STEP_MM
                    unit = "deg" if revolute else "mm"
                    slider = self._gui.add_slider(
                        f"q{j} ({unit})",
                        min=round(lo * scale, 3),
                        max=round(hi * scale, 3),
                        step=step,
                        initial_value=float(np.clip(q[j - 1] * scale, lo * scale, hi * scale)),
                        hint=escape_markdown(name),
                    )
                    self._w.wire(slider.on_update)(self._joint_callback())
                    self.joint_sliders.append(slider)
            self._slider_spec = spec
        with self._w.syncing():
            for slider, value, jt in zip(self.joint_sliders, q, spec.joint_types, strict=True):
                scale = 180.0 / math.pi if jt == "R" else MM_PER_M
                slider.value = round(float(value) * scale, 6)  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none

    def _joint_callback(self) -> Callable[[Any], None]:
        def fn(_: Any) -> None:
            spec = self._slider_spec
            if spec is None:
                return
            sliders = list(self.joint_sliders)
            if len(sliders) != len(spec.joint_types):
                return  # the sliders are being rebuilt for another chain
            # A typed value is not clamped by viser: keep it inside the joint's limits.
            q = tuple(
                float(np.clip(math.radians(s.value) if jt == "R" else s.value / MM_PER_M, lo, hi))
                for s, jt, (lo, hi) in zip(sliders, spec.joint_types, spec.limits, strict=True)
            )
            self._w.edit(lambda s: setattr(s.view, "q", q))

        return fn


__all__ = ["LAYER_LABELS", "JointSliderSpec", "LayersTab"]
