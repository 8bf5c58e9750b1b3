"""The Tables tab: the DH table, the comparison with the nominal, fit quality, pair
relations, warnings. Contents are markdown computed by the controller
(:mod:`app.viewer.tables`), already escaped."""

from __future__ import annotations

from dataclasses import dataclass

import viser

from dhscope.app.viewer.residual_plots import ResidualPlots
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.identify.pipeline import Identification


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


class TablesTab:
    """The Tables tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._w = wiring
        self.dh_table = gui.add_markdown("")
        with gui.add_folder("Comparison"):
            self.comparison_table = gui.add_markdown("")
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

    def show_dh_table(self, dh: str) -> None:
        """Replace the DH table alone (the stepper's highlighted row moved)."""
        set_content(self.dh_table, dh)


__all__ = ["TablesTab", "TablesText"]
