"""The refinement's residual plots: one uPlot chart per joint, residual
against sample, so that outliers (spikes) and drift (a slow trend) can be seen.

Each sample of a revolute joint leaves two residuals at the refined chain
(:func:`identify.refine.residuals`): radial (off the circle's radius) and axial
(off its plane); a prismatic joint's, the two normal to its axis. Both are plotted
in mm, against the sample's index in the joint's recording. Charts are created for
the joint count and updated in place; nothing is shown without a refinement.

uPlot's own y ticks leave a 140 px chart of noise one "0" tick, so each chart's y
range is set here (:func:`residual_axis`): symmetric about 0 (a residual's sign
is a side, neither is preferred), just covering the joint's largest residual,
with ticks at a few multiples of a 1-2-5 step written in mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import viser
import viser.uplot as uplot

from dhscope.app.viewer.layers import joint_color
from dhscope.identify.calibrate.solver import residuals
from dhscope.identify.identification import Identification

MM_PER_M = 1e3

COMPONENTS = {"R": ("radial", "axial"), "P": ("normal 1", "normal 2")}
"""The two residual components' names by joint type."""

CHART_HEIGHT = 190
"""Pixels per chart, title, x axis and legend included: leaves ~100 px of plot, room
for :data:`MAX_TICKS_PER_SIDE` ticks a side at uPlot's 12 px font."""

MAX_TICKS_PER_SIDE = 3
"""Ticks above 0 (and as many below) at most: the step is the smallest 1-2-5 number
that needs no more. The next smaller step would need more, so the largest residual
is over 1.2 steps and the range (whole steps) is under 5/3 of it (:data:`MAX_OVERSHOOT`)."""

MAX_OVERSHOOT = 5 / 3
"""Bound of half-range / largest residual: 2 steps over a residual of just 1.2 steps
(the 5 step after a 2 step that needed 4 ticks)."""

TICK_STEPS = (1.0, 2.0, 5.0)
"""Mantissas of the tick step: 1-2-5 per decade."""

EMPTY_RANGE_MM = 1e-3
"""Half-range (mm) of a chart whose residuals are all 0 (exact data): a visible 0 line."""

Y_AXIS_SIZE = 56
"""Width (px) of the y axis's tick values: "-0.015" at 12 px, and a gap."""

X_AXIS_SIZE = 28
"""Height (px) of the x axis's tick values (uPlot's 50 leaves a gap above the label)."""

LABEL_SIZE = 18
"""Room (px) for an axis label's line of text."""

PADDING = (10, 16, 0, 0)
"""Chart padding (top, right, bottom, left; px): the top tick's text needs half a line."""


@dataclass(frozen=True)
class ResidualAxis:
    """A residual chart's y axis (mm): symmetric about 0, ticks at multiples of ``step``."""

    half_range: float
    """The axis runs from -half_range to +half_range (mm)."""
    step: float
    """Tick spacing (mm), a 1-2-5 number."""

    @property
    def ticks(self) -> tuple[float, ...]:
        """Tick positions (mm), -half_range to +half_range."""
        k = round(self.half_range / self.step)
        return tuple(i * self.step for i in range(-k, k + 1))

    @property
    def labels(self) -> tuple[str, ...]:
        """Tick texts: as many decimals as the step needs, "0" at 0."""
        decimals = max(0, -math.floor(math.log10(self.step) + 1e-9))
        return tuple("0" if abs(t) < self.step / 2 else f"{t:.{decimals}f}" for t in self.ticks)


def residual_axis(largest_mm: float) -> ResidualAxis:
    """The y axis for residuals up to ``largest_mm`` in size: the smallest 1-2-5 step
    that needs at most :data:`MAX_TICKS_PER_SIDE` ticks a side to reach it."""
    if not math.isfinite(largest_mm) or largest_mm <= 0:
        return ResidualAxis(EMPTY_RANGE_MM, EMPTY_RANGE_MM)
    decade = 10.0 ** math.floor(math.log10(largest_mm / MAX_TICKS_PER_SIDE))
    step = min(
        m * d
        for d in (decade, 10 * decade)
        for m in TICK_STEPS
        if m * d * MAX_TICKS_PER_SIDE >= largest_mm * (1 - 1e-12)
    )
    return ResidualAxis(math.ceil(largest_mm / step - 1e-9) * step, step)


def chart_axes(axis: ResidualAxis) -> tuple[dict[str, uplot.Scale], tuple[uplot.Axis, ...]]:
    """uPlot options of a chart with ``axis``: (scales, axes). The y range is a tuple
    (viser's client locks a y scale given one), the ticks and their texts are static."""
    scales: dict[str, uplot.Scale] = {
        "x": {"time": False},
        "y": {"auto": False, "range": (-axis.half_range, axis.half_range)},
    }
    axes: tuple[uplot.Axis, ...] = (
        {"label": "sample", "labelSize": LABEL_SIZE, "size": X_AXIS_SIZE},
        {
            "label": "residual (mm)",
            "labelSize": LABEL_SIZE,
            "size": Y_AXIS_SIZE,
            "splits": axis.ticks,
            "values": axis.labels,
        },
    )
    return scales, axes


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
            series: tuple[uplot.Series, ...] = (
                {"label": "sample"},
                {"label": f"{names[0]} (mm)", "stroke": _rgb(j), "width": 1},
                {"label": f"{names[1]} (mm)", "stroke": _rgb(j, dim=True), "width": 1},
            )
            columns = (x, r[:, 0].copy(), r[:, 1].copy())
            scales, axes = chart_axes(residual_axis(float(np.abs(r).max(initial=0.0))))
            # RMS over the 3 coordinates of each sample, as the report's residual_rms.
            title = f"Joint {j}: RMS {float(np.sqrt(np.sum(r * r) / (3 * len(r)))):.4f} mm"
            if j <= len(self.charts):
                chart = self.charts[j - 1]
                chart.data, chart.series, chart.title = columns, series, title
                chart.scales, chart.axes, chart.visible = scales, axes, True
            else:
                with self._folder:
                    chart = self._gui.add_uplot(
                        columns,
                        series,
                        title=title,
                        scales=scales,
                        axes=axes,
                        height=CHART_HEIGHT,
                        padding=PADDING,
                        aspect=2.0,
                    )
                self.charts.append(chart)

    def remove(self) -> None:
        """Remove the charts and the note."""
        for chart in self.charts:
            chart.remove()
        self.charts.clear()
        self.note.remove()


__all__ = [
    "COMPONENTS",
    "ResidualAxis",
    "ResidualPlots",
    "chart_axes",
    "joint_residuals_mm",
    "residual_axis",
]
