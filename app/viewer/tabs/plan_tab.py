"""The Plan tab: how long to sweep, how good a tracker, before it is booked.

For the robot loaded, two uPlot charts of the tracked point's predicted FK error (RMS
and 95th percentile, mm): against the sweep length, as a percentage of the current
protocol's sweeps (every joint's sweep scaled about its middle: a percentage reads
the same for every joint, revolute or prismatic, where degrees would not), and
against the samples per joint (log x axis; y linear from 0 on both, to read off). The
current protocol's point is marked on both; below, its predicted error and which
joint's sweep to lengthen first.

Nothing is computed until **Predict** is pressed for a source (a curve takes ~1 s
for six joints, more with many samples); after that, edits recompute on
:class:`~app.viewer.plan_plot.PlanWorker`'s thread and the controller redraws when
it is done. The noise only scales the curves: changing it redraws at once, except
where the protocol shows a parameter only at second order (its std grows as
sqrt(noise)): those curves are computed again at the tracker's noise.
Callbacks only record the request here (under the tab's state lock); the controller
calls :meth:`PlanTab.update` inside ``client.atomic()``.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import viser
import viser.uplot as uplot

from dhscope.app.viewer.plan_plot import (
    DEFAULT_NOISE_MM,
    DEFAULT_SAMPLES_RANGE,
    DEFAULT_SWEEP_PERCENT,
    MM,
    PlanAxes,
    PlanCurves,
    PlanFailure,
    PlanTarget,
    PlanWorker,
    advice_markdown,
    chart_data,
    plan_target,
)
from dhscope.app.viewer.tabs.base import Wiring, set_content
from dhscope.identify.errors import InputError
from dhscope.identify.forms.export import escape_markdown
from dhscope.identify.simulate.recordings import MAX_NOISE

if TYPE_CHECKING:
    from dhscope.app.viewer.compute import Computed

NOISE_STEP_MM = 0.001
"""Step of the noise input (mm): 1 µm, finer than any tracker's noise is known."""

CHART_HEIGHT_PX = 210
"""Height of each chart: readable axes in the side panel, both visible together."""

RMS_COLOR = "#1f77b4"
P95_COLOR = "#d62728"
MARK_COLOR = "#222222"
"""Line colours: RMS blue, 95th percentile red (dashed), the protocol's point black."""

HEADROOM = 1.08
"""The error axis runs to this much over the largest value (the top point is not clipped)."""

MARK_SIZE_PX = 11
"""Diameter of the current protocol's marker."""

INTRO = (
    "Predicted forward-kinematics error of the tracked point for a recording of the "
    "loaded robot, without data: the protocol simulated, identified, refined, and the "
    "covariance propagated (`dhscope plan`). Set the tracker's noise and the axes, then "
    "press **Predict**."
)


@dataclass(frozen=True)
class PlanRequest:
    """What the user asked the Plan tab for (recorded by the callbacks)."""

    noise_mm: float = DEFAULT_NOISE_MM
    """Tracker noise per coordinate (mm)."""
    axes: PlanAxes = field(
        default_factory=lambda: PlanAxes(200, DEFAULT_SWEEP_PERCENT, DEFAULT_SAMPLES_RANGE)
    )
    """The charts' axes and the protocol's samples."""
    asked: bool = False
    """Predict was pressed for this source."""
    source: Hashable = None
    """The source the request is about (a new one resets samples and ``asked``)."""
    source_samples: int = 0
    """The loaded recording's samples per joint when last seen: when it changes (another
    simulation), the protocol's samples follow it."""


def _source_key(target: PlanTarget, computed: Computed) -> Hashable:
    return target.key if target.key is not None else ("loaded", id(computed.loaded))


class PlanTab:
    """The Plan tab's handles.

    Args:
        gui: The tab's GUI, inside the tab's context.
        wiring: State, controller and syncing flag.
    """

    def __init__(self, gui: viser.GuiApi, wiring: Wiring) -> None:
        self._gui = gui
        self._w = wiring
        self.request = PlanRequest()
        """The user's request (read and written under the state's lock)."""
        self.worker = PlanWorker(wiring.actions.request_update)
        """Computes the curves off the controller's path."""
        gui.add_markdown(INTRO)
        self.noise = gui.add_number(
            "Tracker noise (mm)", DEFAULT_NOISE_MM, step=NOISE_STEP_MM, hint="per coordinate"
        )
        self.samples = gui.add_number(
            "Samples per joint", 200, step=1, hint="the protocol's samples per joint (marked)"
        )
        self.sweep_axis = gui.add_vector2(
            "Sweep axis (%)",
            DEFAULT_SWEEP_PERCENT,
            step=1.0,
            hint="shortest and longest sweep, % of the protocol's",
        )
        self.samples_axis = gui.add_vector2(
            "Samples axis",
            (float(DEFAULT_SAMPLES_RANGE[0]), float(DEFAULT_SAMPLES_RANGE[1])),
            step=1.0,
            hint="fewest and most samples per joint",
        )
        self.predict = gui.add_button("Predict", icon=viser.Icon.CHART_LINE)
        self.note = gui.add_markdown("_Nothing loaded._")
        """One line: what is planned, computing, or why it cannot be."""
        self._box = gui.add_folder("Predicted FK error")
        self.sweep_chart: viser.GuiUplotHandle | None = None
        """Error against sweep length (None until a plan is drawn)."""
        self.samples_chart: viser.GuiUplotHandle | None = None
        """Error against samples per joint."""
        with self._box:
            self.advice = gui.add_markdown("")
            """The protocol's predicted error and which sweep to lengthen first."""
        self._box.visible = False
        self._shown: tuple[object, float] | None = None
        self._w.wire(self.noise.on_update)(self._record_noise)
        self._w.wire(self.samples.on_update)(self._record_axes)
        self._w.wire(self.sweep_axis.on_update)(self._record_axes)
        self._w.wire(self.samples_axis.on_update)(self._record_axes)
        self._w.wire(self.predict.on_click)(self._record_predict)

    # ------------------------------------------------------------------ callbacks

    def _record_noise(self, _event: object) -> None:
        value = float(self.noise.value)
        if not (math.isfinite(value) and 0 < value <= MAX_NOISE * 1e3):
            raise InputError(
                f"must be a positive number of mm up to {MAX_NOISE * 1e3:g}, not {value:g}",
                "Tracker noise (mm)",
            )
        with self._w.state.lock:
            self.request = replace(self.request, noise_mm=value)

    def _record_axes(self, _event: object) -> None:
        samples = float(self.samples.value)
        s_lo, s_hi = (float(v) for v in self.samples_axis.value)
        for value, name in ((samples, "Samples per joint"), (s_lo, "Samples axis")):
            if not (math.isfinite(value) and value == round(value)):
                raise InputError(f"must be a whole number, not {value:g}", name)
        if not math.isfinite(s_hi):
            raise InputError(f"must be a whole number, not {s_hi:g}", "Samples axis")
        axes = PlanAxes(
            int(samples),
            (float(self.sweep_axis.value[0]), float(self.sweep_axis.value[1])),
            (int(s_lo), round(s_hi)),
        )
        axes.check()
        with self._w.state.lock:
            self.request = replace(self.request, axes=axes)

    def _record_predict(self, _event: object) -> None:
        with self._w.state.lock:
            self.request = replace(self.request, asked=True)

    # ------------------------------------------------------------------ drawing

    def update(self, computed: Computed | None) -> None:
        """Show the plan of ``computed``'s source (the controller calls this at each draw).

        Asks the worker for curves not computed yet; when they are, the worker asks the
        controller to redraw and this finds them in the cache.
        """
        if computed is None:
            self._show_note("_Nothing loaded._")
            return
        target = plan_target(computed.loaded, computed.conventions)
        key = _source_key(target, computed)
        with self._w.state.lock:
            if self.request.source != key:  # another source: not asked for yet
                self.request = replace(self.request, asked=False, source=key)
            if self.request.source_samples != target.samples:  # its own samples
                axes = replace(self.request.axes, samples=target.samples)
                self.request = replace(self.request, axes=axes, source_samples=target.samples)
            request = self.request
        self._show_inputs(request)
        if target.source is None:
            self._show_note(f"⚠ {target.reason}")
            return
        if not request.asked:
            self._show_note(f"Press **Predict** to plan a recording of {target.label}")
            return
        result = self.worker.result(target, request.axes)
        if result is None:
            set_content(self.note, f"_Computing the prediction for {target.label}..._")
            return
        if isinstance(result, PlanCurves) and not result.linear:
            # Not linear in the noise: the curves at the tracker's own noise.
            exact = self.worker.result(target, request.axes, noise=request.noise_mm * MM)
            if exact is None:
                set_content(
                    self.note,
                    f"_Computing the prediction for {target.label} at "
                    f"{request.noise_mm:g} mm: this protocol shows "
                    f"{escape_markdown(', '.join(result.second_order))} only at second "
                    "order, so its error is not linear in the noise..._",
                )
                return
            result = exact
        if isinstance(result, PlanFailure):
            self._show_note(f"⚠ {result.message}")
            return
        set_content(
            self.note,
            f"{target.label}: sweeps from the {self._ranges_text(target)}; "
            f"computed in {result.seconds:.1f} s.",
        )
        self._draw(result, request.noise_mm)

    def remove(self) -> None:
        """Stop the worker and remove the charts (the rest goes with the tab)."""
        self.worker.close()
        for chart in (self.sweep_chart, self.samples_chart):
            if chart is not None:
                chart.remove()
        self.sweep_chart = self.samples_chart = None

    @staticmethod
    def _ranges_text(target: PlanTarget) -> str:
        return "robot's protocol" if target.ranges == "protocol" else "joint limits"

    def _show_inputs(self, request: PlanRequest) -> None:
        axes = request.axes
        self._w.set(self.noise, request.noise_mm)
        self._w.set(self.samples, axes.samples)
        self._w.set(self.sweep_axis, axes.sweep_percent)
        self._w.set(self.samples_axis, tuple(float(v) for v in axes.samples_range))

    def _show_note(self, text: str) -> None:
        """A line instead of the charts."""
        set_content(self.note, text)
        self._box.visible = False
        self._shown = None

    def _draw(self, curves: PlanCurves, noise_mm: float) -> None:
        shown = self._shown
        if shown is not None and shown[0] is curves and shown[1] == noise_mm:
            self._box.visible = True
            return
        self._shown = (curves, noise_mm)
        data = chart_data(curves, noise_mm)
        sweep_at = int(np.argmin(np.abs(curves.sweep_percent - 100.0)))
        samples_at = int(np.argmin(np.abs(curves.samples - curves.protocol_samples)))
        has_mark = bool(np.any(curves.sweep_percent == 100.0))
        self.sweep_chart = self._chart(
            self.sweep_chart,
            data["sweep"],
            "sweep length (% of the protocol's)",
            sweep_at if has_mark else None,
            title="Against the sweep length",
            log_x=False,
            order=1,
        )
        self.samples_chart = self._chart(
            self.samples_chart,
            data["samples"],
            "samples per joint (log scale)",
            samples_at,
            title="Against the samples per joint",
            log_x=True,
            order=2,
        )
        set_content(self.advice, advice_markdown(curves, noise_mm))
        self._box.visible = True

    def _chart(
        self,
        chart: viser.GuiUplotHandle | None,
        columns: tuple[np.ndarray, ...],
        x_label: str,
        mark: int | None,
        *,
        title: str,
        log_x: bool,
        order: int,
    ) -> viser.GuiUplotHandle:
        x, rms, p95 = (np.asarray(c, dtype=float) for c in columns)
        series: list[uplot.Series] = [
            {"label": x_label},
            {"label": "RMS (mm)", "stroke": RMS_COLOR, "width": 2},
            {"label": "95 % (mm)", "stroke": P95_COLOR, "width": 2, "dash": (6, 4)},
        ]
        data = [x, rms, p95]
        if mark is not None:
            series.append(
                {
                    "label": "current protocol",
                    "stroke": MARK_COLOR,
                    "width": 0,
                    "points": {
                        "show": True,
                        "size": MARK_SIZE_PX,
                        "fill": MARK_COLOR,
                        "stroke": MARK_COLOR,
                        "filter": [mark],  # type: ignore[typeddict-item]  # viser's uPlot types say tuple; any array is sent
                    },
                }
            )
            data.append(rms.copy())
        # y linear from 0: the values read off directly, and the flattening of a curve
        # (where more sweep or more samples stop paying) shows as it is.
        top = float(HEADROOM * max(np.max(p95), np.max(rms)))
        x_scale: uplot.Scale = {"time": False}
        if log_x:
            x_scale["distr"], x_scale["log"] = 3, 10
        scales: dict[str, uplot.Scale] = {"x": x_scale, "y": {"auto": False, "range": (0.0, top)}}
        axes: tuple[uplot.Axis, ...] = ({"label": x_label}, {"label": "FK error (mm)"})
        if chart is not None:
            chart.remove()  # series count and scales may change: rebuild
        with self._box:
            return self._gui.add_uplot(
                tuple(data),
                tuple(series),
                title=title,
                scales=scales,
                axes=axes,
                height=CHART_HEIGHT_PX,
                order=order,
            )


__all__ = ["PlanRequest", "PlanTab"]
