"""The refinement's residual plots (issue 8): one uPlot chart per joint, residual
against sample, so that outliers (spikes) and drift (a slow trend) can be seen.

Each sample of a revolute joint leaves two residuals at the refined chain
(:func:`identify.refine.residuals`): radial (off the circle's radius) and axial
(off its plane); a prismatic joint's, the two normal to its axis. Both are plotted
in mm, against the sample's index in the joint's recording. Charts are created for
the joint count and updated in place; nothing is shown without a refinement.
"""

from __future__ import annotations

import numpy as np
import viser

from dhscope.app.viewer.layers import joint_color
from dhscope.identify.pipeline import Identification
from dhscope.identify.refine import residuals

MM_PER_M = 1e3

COMPONENTS = {"R": ("radial", "axial"), "P": ("normal 1", "normal 2")}
"""The two residual components' names by joint type."""

CHART_HEIGHT = 140
"""Pixels per chart: six fit in the panel's height with the summary."""


def joint_residuals_mm(ident: Identification) -> list[np.ndarray] | None:
    """(N_j, 2) residuals per joint at the refined chain (mm); None when not refined."""
    ref = ident.refinement
    if ref is None:
        return None
    sol = ref.solution
    return [r * MM_PER_M for r in residuals(sol.state, sol.layout, ref.problem)]


def _rgb(j: int, dim: bool = False) -> str:
    r, g, b = joint_color(j)
    return f"rgba({r},{g},{b},{0.45 if dim else 1.0})"


class ResidualPlots:
    """One chart per joint, inside ``folder``.

    Args:
        gui: The tab's GUI.
        folder: The folder the note and charts go in.
    """

    def __init__(self, gui: viser.GuiApi, folder: viser.GuiFolderHandle) -> None:
        self._gui = gui
        self._folder = folder
        with folder:
            self.note = gui.add_markdown("_Not refined._")
        self.charts: list[viser.GuiUplotHandle] = []
        """One per joint, in joint order."""
        self._shown: object = None

    def update(self, ident: Identification) -> None:
        """Show ``ident``'s residuals (recomputed only when the identification changed)."""
        if ident is self._shown:
            return
        self._shown = ident
        data = joint_residuals_mm(ident)
        if data is None:
            self.note.content = "_Not refined._"
            for chart in self.charts:
                chart.visible = False
            return
        self.note.content = (
            "Residual of each sample at the refined chain (mm): spikes are outliers, "
            "a slow trend is drift."
        )
        while len(self.charts) > len(data):
            self.charts.pop().remove()
        types = ident.table.joint_types
        for j, r in enumerate(data, start=1):
            names = COMPONENTS[types[j - 1]]
            x = np.arange(len(r), dtype=float)
            series = (
                {"label": "sample"},
                {"label": f"{names[0]} (mm)", "stroke": _rgb(j), "width": 1},
                {"label": f"{names[1]} (mm)", "stroke": _rgb(j, dim=True), "width": 1},
            )
            columns = (x, r[:, 0].copy(), r[:, 1].copy())
            # RMS over the 3 coordinates of each sample, as the report's residual_rms.
            title = f"Joint {j}: RMS {float(np.sqrt(np.sum(r * r) / (3 * len(r)))):.4f} mm"
            if j <= len(self.charts):
                chart = self.charts[j - 1]
                chart.data, chart.series, chart.title, chart.visible = columns, series, title, True
            else:
                with self._folder:
                    chart = self._gui.add_uplot(
                        columns,
                        series,  # type: ignore[arg-type]
                        title=title,
                        scales={"x": {"time": False}},
                        height=CHART_HEIGHT,
                        aspect=2.0,
                    )
                self.charts.append(chart)

    def remove(self) -> None:
        """Remove the charts and the note."""
        for chart in self.charts:
            chart.remove()
        self.charts.clear()
        self.note.remove()


__all__ = ["COMPONENTS", "ResidualPlots", "joint_residuals_mm"]
