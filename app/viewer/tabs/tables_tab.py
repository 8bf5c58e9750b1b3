"""The Tables tab: the DH table, the comparison with the nominal, the Compare panel
(the repeat test: this identification against the nominal, a second recording of the
arm or the previous identification), fit quality, pair relations, warnings. Contents
are markdown computed by the controller (:mod:`app.viewer.tables`,
:mod:`app.viewer.compare_panel`), already escaped; the Compare panel's callbacks only
record :class:`CompareRequest`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import viser

from dhscope.app.viewer.residual_plots import ResidualPlots
from dhscope.app.viewer.state import UploadedBytes
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.app.viewer.tabs.source_tab import MIME_RECORDINGS
from dhscope.identify.geometry.conventions import DH_CONVENTIONS, DHConvention
from dhscope.identify.identification import Identification

DH_SWITCH_LABELS: dict[DHConvention, str] = {"standard": "Standard", "modified": "Modified"}
"""The Standard / Modified switch's labels (Tables and Step tabs)."""


def add_dh_switch(gui: viser.GuiApi, wiring: Wiring) -> viser.GuiInputHandle[str]:
    """The Standard / Modified switch: records ``view.dh`` (the same field on every tab
    that has one; :func:`show_dh_switch` keeps the others showing it). A dropdown, not
    a button group: it shows which convention is in use."""
    switch = gui.add_dropdown(
        "DH convention",
        tuple(DH_SWITCH_LABELS[c] for c in DH_CONVENTIONS),
        initial_value=DH_SWITCH_LABELS["standard"],
        hint="Standard DH (frame i on axis i+1) or Craig's modified DH (frame i on axis i): "
        "the same robot, written two ways.",
    )
    by_label = {label: conv for conv, label in DH_SWITCH_LABELS.items()}

    @wiring.wire(switch.on_update)
    def _(event: Any) -> None:
        convention = by_label.get(str(event.target.value))
        if convention is not None:
            wiring.edit(lambda s: setattr(s.view, "dh", convention))

    return switch


def show_dh_switch(switch: viser.GuiInputHandle[str], convention: DHConvention) -> None:
    """Show ``convention`` on a switch (call inside ``Wiring.syncing()``)."""
    label = DH_SWITCH_LABELS[convention]
    if switch.value != label:
        switch.value = label  # type: ignore[misc]  # viser's value setter is apart from its getter: mypy sees none


@dataclass(frozen=True)
class TablesText:
    """Markdown of the Tables and Diagnostics tabs (already escaped)."""

    dh: str
    """The DH table, highlighted row and warnings included."""
    comparison: str
    """Against the nominal or URDF model (empty: none)."""
    fits: str
    """Per-joint fit quality."""
    relations: str
    """Pair relations."""
    diagnosis: str
    """Parallel-axis diagnostics."""
    warnings: str
    """Warnings and notes."""
    refinement: str = ""
    """The maximum-likelihood refinement's summary (empty: not refined)."""


CompareTarget = Literal["nominal", "recording", "previous"]
"""What the Compare panel compares the identification shown with: the robot's nominal
(or the URDF's model DH), a second recording of the arm identified the same way, or
the previous identification of this tab (before the last convention or input change)."""

COMPARE_LABELS: dict[CompareTarget, str] = {
    "nominal": "The nominal",
    "recording": "A second recording",
    "previous": "The previous identification",
}
"""The Compare panel's "Compare with" menu."""

NO_SECOND = "(upload one)"
"""The second-recording menu when there is none to offer."""


@dataclass(frozen=True)
class CompareRequest:
    """What the user asked the Compare panel for (recorded by its callbacks)."""

    target: CompareTarget = "nominal"
    """What to compare with."""
    source: str = ""
    """The second recording picked in its menu (an option label; "": the first offered)."""
    upload: UploadedBytes | None = None
    """The second recording uploaded last (a file holding every joint, or a zip)."""


@dataclass(frozen=True)
class CompareText:
    """What the Compare panel shows (markdown already escaped)."""

    markdown: str
    """The comparison, or why there is none."""
    target: CompareTarget
    """The target in use."""
    sources: tuple[str, ...] = ()
    """The second recordings offered (menu options)."""
    source: str = ""
    """The one in use ("" when none)."""


class TablesTab:
    """The Tables tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._w = wiring
        self.dh_switch = add_dh_switch(gui, wiring)
        """Standard / Modified: how the table, comparison and downloads are written."""
        self.side_by_side = gui.add_checkbox(
            "Both conventions' frames",
            False,
            hint="Draw the standard frames (blue origins, frame i on axis i+1) and the "
            "modified frames (orange origins, frame i on axis i) of the same arm together.",
        )
        """The side-by-side view of the two conventions in the scene."""

        @wiring.wire(self.side_by_side.on_update)
        def _(event: Any) -> None:
            on = bool(event.target.value)
            wiring.edit(lambda s: setattr(s.view, "side_by_side", on))

        self.dh_table = gui.add_markdown("")
        with gui.add_folder("Comparison"):
            self.comparison_table = gui.add_markdown("")
        self.compare_request = CompareRequest()
        """The Compare panel's request (read and written under the state's lock)."""
        with gui.add_folder("Compare (repeat test)"):
            self.compare_with = gui.add_dropdown(
                "Compare with",
                tuple(COMPARE_LABELS.values()),
                initial_value=COMPARE_LABELS["nominal"],
                hint="The repeat test of the uncertainty: two identifications of one arm "
                "should differ by what their reports predict (dhscope compare).",
            )
            self.compare_source = gui.add_dropdown(
                "Second recording",
                (NO_SECOND,),
                initial_value=NO_SECOND,
                hint="Identified as the loaded one: the same robot, joint data and conventions.",
            )
            self.compare_upload = gui.add_upload_button(
                "Upload second recording",
                icon=viser.Icon.FILE_UPLOAD,
                mime_type=MIME_RECORDINGS,
                hint="A zip of one file per joint (as the Load tab takes), or one take.",
            )
            self.compare_table = gui.add_markdown("")
        self._wire_compare()
        with gui.add_folder("Refinement", expand_by_default=False):
            self.refinement_table = gui.add_markdown("")
        self.residuals = ResidualPlots(
            gui, gui.add_folder("Residuals per joint", expand_by_default=False)
        )
        """Residual against sample, per joint (the refinement's)."""
        with gui.add_folder("Fit quality", expand_by_default=False):
            self.fits_table = gui.add_markdown("")
        with gui.add_folder("Pair relations"):
            self.relations_table = gui.add_markdown("")
        with gui.add_folder("Warnings and notes", expand_by_default=False):
            self.warnings = gui.add_markdown("")

    def _wire_compare(self) -> None:
        w = self._w
        by_label = {label: target for target, label in COMPARE_LABELS.items()}

        def record(**changes: Any) -> None:
            with w.state.lock:
                self.compare_request = replace(self.compare_request, **changes)

        @w.wire(self.compare_with.on_update)
        def _(event: Any) -> None:
            target = by_label.get(str(event.target.value))
            if target is not None:
                record(target=target)

        @w.wire(self.compare_source.on_update)
        def _(event: Any) -> None:
            source = str(event.target.value)
            if source != NO_SECOND:
                record(source=source, target="recording")

        @w.wire(self.compare_upload.on_upload)
        def _(event: Any) -> None:
            record(upload=w.uploaded(event.target), source="", target="recording")

    def show_compare(self, text: CompareText) -> None:
        """Show the Compare panel (its menus set to what is in use)."""
        w = self._w
        options = text.sources or (NO_SECOND,)
        with w.syncing():
            if tuple(self.compare_source.options) != options:
                self.compare_source.options = options
            if self.compare_source.disabled != (not text.sources):
                self.compare_source.disabled = not text.sources
        # Set only what differs: the panel is shown at every redraw (a slider's too).
        for handle, value in (
            (self.compare_with, COMPARE_LABELS[text.target]),
            (self.compare_source, text.source or options[0]),
        ):
            if handle.value != value:
                w.set(handle, value)
        with w.syncing():
            set_content(self.compare_table, text.markdown)

    def show(self, text: TablesText) -> None:
        """Replace the tab's contents (unchanged ones send nothing)."""
        with self._w.syncing():
            set_content(self.dh_table, text.dh)
            set_content(self.comparison_table, text.comparison or "_No nominal to compare with._")
            set_content(self.fits_table, text.fits)
            set_content(self.refinement_table, text.refinement or "_Not refined._")
            set_content(self.relations_table, text.relations)
            set_content(self.warnings, text.warnings)

    def show_residuals(self, ident: Identification) -> None:
        """Plot ``ident``'s refinement residuals (nothing new when it is the one shown)."""
        self.residuals.update(ident)

    def show_dh_table(self, dh: str, comparison: str | None = None) -> None:
        """Replace the DH table alone (the stepper's highlighted row moved), and the
        comparison when given (the Standard / Modified switch moved)."""
        set_content(self.dh_table, dh)
        if comparison is not None:
            set_content(self.comparison_table, comparison or "_No nominal to compare with._")


__all__ = [
    "COMPARE_LABELS",
    "DH_SWITCH_LABELS",
    "NO_SECOND",
    "CompareRequest",
    "CompareTarget",
    "CompareText",
    "TablesTab",
    "TablesText",
    "add_dh_switch",
    "show_dh_switch",
]
