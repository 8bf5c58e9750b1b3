"""The Take tab: the timeline of a continuous take and its editable sweep boundaries.

Speed of the tracked point against time (viser's uPlot chart, which renders in
headless Chromium), the samples of each joint's sweep coloured by joint
(:data:`~app.viewer.layers.JOINT_COLORS`), the moving threshold as a dashed line;
below it each sweep's start and end, and one pair of number inputs (s) per sweep.

Boundaries are number inputs, not dragged handles: viser 1.1.1's uPlot element
sends nothing back to Python (no cursor or selection events), so a drag in the
chart could not reach the server. An edit records the spans in
:attr:`~app.viewer.state.Inputs.take_spans`; the controller re-cuts the take with
:func:`identify.segment.split_at` and re-identifies on its one recompute path.

Above the timeline, always (a take refused for its order has no timeline yet): the
take order (the joint each sweep belongs to, in time order; typed before the upload is
applied, or after) and the acceptance of axis signs nothing settles, both the library's
inputs (:class:`identify.inputs.StatedInputs`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import viser
import viser.uplot as uplot

from dhscope.app.viewer.layers import joint_color
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.app.viewer.viser_private import gui_uuid
from dhscope.identify.inputs import parse_take_order
from dhscope.identify.io.segment import TakeSplit

MAX_PLOT_POINTS = 3000
"""Samples drawn in the chart (strided): a 1400 px wide panel shows no more, and a
million-sample take must not be sent to the browser whole."""

BOUNDARY_STEP_S = 0.01
"""Step of the boundary inputs (s): a tracker samples at 100-360 Hz, and viser
rounds typed values to the step."""

CHART_HEIGHT_PX = 260
"""Height of the timeline chart: readable axes in the 400 px wide side panel."""

THRESHOLD_COLOR = "#888888"
"""The moving threshold's dashed line."""

SPEED_COLOR = "#b0b0b0"
"""The speed outside every sweep (still periods, the joint-less bumps)."""


FILL_ALPHA = 0.35
"""Opacity of a sweep's area: the speed line stays visible through it."""

HEADROOM = 1.08
"""The speed axis runs to this much over the fastest sample (the peak is not clipped)."""


def _hex(rgb: tuple[int, int, int]) -> str:
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _rgba(rgb: tuple[int, int, int], alpha: float) -> str:
    return f"rgba({rgb[0]}, {rgb[1]}, {rgb[2]}, {alpha})"


def timeline_series(split: TakeSplit) -> tuple[np.ndarray, ...]:
    """The chart's data: times (s), the speed (mm/s), the threshold (mm/s) and, per
    joint, the speed inside its sweep and 0 elsewhere (filled: the sweep is an area in
    the joint's colour). Not NaN outside: uPlot takes only null for a gap, and a NaN
    spoils its axis range."""
    stride = max(1, len(split.times) // MAX_PLOT_POINTS)
    index = np.arange(0, len(split.times), stride)
    speed = split.speed[index] * 1e3  # mm/s: people read tracker speeds in mm/s
    data = [split.times[index].astype(float), speed.astype(float)]
    data.append(np.full(len(index), split.threshold * 1e3))
    for sweep in split.sweeps:
        inside = (index >= sweep.start) & (index < sweep.end)
        data.append(np.where(inside, speed, 0.0))
    return tuple(data)


def sweeps_markdown(split: TakeSplit) -> str:
    """Each sweep's start, end and samples, as a table."""
    rows = [
        f"| j{s.joint} | {s.t_start:.2f} | {s.t_end:.2f} | {s.end - s.start} |"
        for s in split.sweeps
    ]
    head = (
        f"Take {split.source}: {len(split.segments)} moving segments, "
        f"{len(split.sweeps)} sweeps; threshold {split.threshold * 1e3:.1f} mm/s, "
        f"noise {split.noise * 1e3:.3f} mm."
    )
    return "\n".join(
        [head, "", "| joint | start (s) | end (s) | samples |", "|---|---|---|---|", *rows]
    )


class TakeTab:
    """The Take tab's handles; rebuilt when another take (or sweep count) is shown.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._gui = gui
        self._w = wiring
        self.order = gui.add_text(
            "Take order",
            initial_value="",
            hint="The joint each sweep belongs to, in time order, e.g. 6,5,4,3,2,1 (type it "
            "before applying the upload, or after); empty: sweep k is joint k",
        )
        """The take order (joint numbers, commas between)."""
        self.accept_unsigned = gui.add_checkbox(
            "Accept unsigned axes",
            initial_value=False,
            hint="Keep the guessed sign of axes nothing settles (sweeps out and back by "
            "equal amounts, no nominal): the table then warns that they may be reversed",
        )
        """Accept axis signs that neither the positions nor a nominal settle."""
        self.refused_note = gui.add_markdown("")
        """A typed take order that is not applied, and why."""
        self._w.wire(self.order.on_update)(self._record_order)
        self._w.wire(self.accept_unsigned.on_update)(self._record_accept)
        self.info = gui.add_markdown("_No continuous take loaded._")
        """What the split found, and the sweeps' table."""
        self._box = gui.add_folder("Timeline")
        self.chart: viser.GuiUplotHandle | None = None
        """Speed against time (None: no take)."""
        self.bounds: list[tuple[viser.GuiNumberHandle, viser.GuiNumberHandle]] = []
        """Per sweep, its start and end inputs (s)."""
        self._shown: TakeSplit | None = None

    def update(self, split: TakeSplit | None) -> None:
        """Show ``split`` (None: no take loaded). The chart is redrawn only for another
        split; the boundary inputs are always set back to the cut in use (a refused
        edit must not stay in its field)."""
        inputs = self._w.state.inputs
        self._w.set(self.order, ",".join(str(j) for j in inputs.take_order or ()))
        self._w.set(self.accept_unsigned, inputs.accept_unsigned_axes)
        with self._w.syncing():
            if split is None:
                self._shown = None
                set_content(self.info, "_No continuous take loaded._")
                self._clear()
                return
            if split is not self._shown:
                self._shown = split
                set_content(self.info, sweeps_markdown(split))
                self._draw_chart(split)
                if len(self.bounds) != len(split.sweeps):
                    self._build_bounds(len(split.sweeps))
                span = (float(split.times[0]), float(split.times[-1]))
                for lo, hi in self.bounds:
                    for handle in (lo, hi):
                        handle.min, handle.max = span
            for (lo, hi), sweep in zip(self.bounds, split.sweeps, strict=True):
                self._w.set(lo, round(sweep.t_start, 2))
                self._w.set(hi, round(sweep.t_end, 2))

    def remove(self) -> None:
        """Remove every handle of the tab."""
        self._clear()
        for handle in (self.order, self.accept_unsigned, self.refused_note, self.info):
            handle.remove()
        self._box.remove()

    def show_refused(self) -> None:
        """Say whether the typed take order is not applied (next to the field)."""
        with self._w.syncing():
            labels = {gui_uuid(self.order): "Take order"}
            set_content(self.refused_note, self._w.refused_markdown(labels))

    def _record_order(self, _event: object) -> None:
        """A typed take order: to the state (the edited boundaries belong to the old one)."""
        order = parse_take_order(self.order.value, "take order")
        self._w.edit_inputs(take_order=order, take_spans=None)

    def _record_accept(self, _event: object) -> None:
        self._w.edit_inputs(accept_unsigned_axes=bool(self.accept_unsigned.value))

    def _clear(self) -> None:
        if self.chart is not None:
            self.chart.remove()
            self.chart = None
        for lo, hi in self.bounds:
            lo.remove()
            hi.remove()
        self.bounds = []

    def _draw_chart(self, split: TakeSplit) -> None:
        data = timeline_series(split)
        top = float(HEADROOM * max(np.max(data[1]), np.max(data[2]), 1e-3))
        series: list[uplot.Series] = [
            uplot.Series(label="time (s)"),
            uplot.Series(label="speed (mm/s)", stroke=SPEED_COLOR, width=1),
            uplot.Series(label="threshold", stroke=THRESHOLD_COLOR, width=1, dash=(6, 4)),
        ]
        series += [
            uplot.Series(
                label=f"j{s.joint}",
                stroke=_hex(joint_color(s.joint)),
                fill=_rgba(joint_color(s.joint), FILL_ALPHA),
                width=2,
            )
            for s in split.sweeps
        ]
        if self.chart is not None:
            self.chart.remove()
        with self._box:
            self.chart = self._gui.add_uplot(
                data,
                tuple(series),
                scales={
                    "x": uplot.Scale(time=False),
                    "y": uplot.Scale(auto=False, range=(0.0, top)),
                },
                axes=(
                    uplot.Axis(label="time (s)"),
                    uplot.Axis(label="speed (mm/s)"),
                ),
                height=CHART_HEIGHT_PX,
                order=0,
            )

    def _build_bounds(self, count: int) -> None:
        for lo, hi in self.bounds:
            lo.remove()
            hi.remove()
        self.bounds = []
        with self._box:
            for j in range(1, count + 1):
                lo = self._gui.add_number(f"j{j} start (s)", 0.0, step=BOUNDARY_STEP_S, order=j)
                hi = self._gui.add_number(f"j{j} end (s)", 0.0, step=BOUNDARY_STEP_S, order=j)
                self._w.wire(lo.on_update)(self._record)
                self._w.wire(hi.on_update)(self._record)
                self.bounds.append((lo, hi))

    def _record(self, _event: object) -> None:
        """An edited boundary: every sweep's span, as the inputs hold them, to the state."""
        spans = tuple((float(lo.value), float(hi.value)) for lo, hi in self.bounds)
        self._w.edit_inputs(take_spans=spans)

    def spans(self) -> Sequence[tuple[float, float]]:
        """The spans the inputs hold (s)."""
        return [(float(lo.value), float(hi.value)) for lo, hi in self.bounds]


__all__ = ["TakeTab", "sweeps_markdown", "timeline_series"]
