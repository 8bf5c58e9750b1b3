"""The refinement in the viewer: ± in the DH table, the summary in the Tables tab.

Through Python handles on a headless tab of the demo (UR3 simulated, 6 joints x 200
samples, refinement on by default), as tests/test_viewer_wiring.py does.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from viewer_clients import Tab, plain

from dhscope.app.viewer.residual_plots import MAX_OVERSHOOT, residual_axis
from dhscope.app.viewer.uncertainty_layer import MAX_HALF_ANGLE, cone_factor
from dhscope.identify.calibrate.uncertainty import axis_direction_std

CELL = re.compile(r"(-?\d+\.\d+) ± (\d+\.\d+)")
"""A ``value ± std`` cell of the DH table (mm or deg)."""

SHOWN = 0.5e-4
"""Half the last printed digit (4 decimals): what the cell's rounding may hide."""


def _rows(markdown: str) -> list[list[tuple[float, float]]]:
    """The ``(value, std)`` cells of each table row that has them."""
    return [
        [(float(v), float(s)) for v, s in CELL.findall(line)]
        for line in plain(markdown).splitlines()
        if CELL.search(line)
    ]


def test_dh_table_shows_the_refined_std_in_mm_and_degrees(tab: Tab) -> None:
    ident = tab.controller.computed.ident
    ref = ident.refinement
    assert ref is not None, "the demo refines by default"
    rows = _rows(tab.panels.tables.dh_table.content)
    assert len(rows) == ident.table.n and all(len(r) == 4 for r in rows)
    for i, (row, cells) in enumerate(zip(ident.table.rows, rows, strict=True), 1):
        std = ref.row_std(i)
        shown = (row.a * 1e3, math.degrees(row.alpha), row.d * 1e3, math.degrees(row.theta))
        stds = (std["a"] * 1e3, math.degrees(std["alpha"]), std["d"] * 1e3)
        stds += (math.degrees(std["theta"]),)
        for (value, sd), v, s in zip(cells, shown, stds, strict=True):
            assert abs(value - v) <= SHOWN + 1e-9
            assert abs(sd - s) <= SHOWN + 1e-9
    # Row n's a, alpha, theta are held by the gauge: no uncertainty there.
    assert [c[1] for c in rows[-1]][0:2] == [0.0, 0.0] and rows[-1][3][1] == 0.0
    # The simulated tracker's noise gives a free d2 a real, positive uncertainty.
    assert rows[0][2][1] > 0 or rows[1][0][1] > 0


def test_refinement_summary_and_switching_it_off(tab: Tab) -> None:
    ref = tab.controller.computed.ident.refinement
    summary = plain(tab.panels.tables.refinement_table.content)
    assert f"| samples | {ref.samples} |" in summary
    joints = tab.controller.computed.loaded.recording.joints
    assert ref.samples == sum(len(j.points) for j in joints)
    assert f"{ref.residual_rms * 1e3:.4f} mm" in summary
    assert f"| iterations | {ref.iterations} |" in summary
    assert "| converged | yes |" in summary and "| downweighted |" in summary
    assert "| Hayati |" in summary
    tab.panels.conventions.inputs["refine"].value = False
    assert tab.controller.computed.ident.refinement is None
    assert "±" not in tab.panels.tables.dh_table.content
    assert "Not refined" in tab.panels.tables.refinement_table.content


def test_uncertainty_cones_toggle_off_by_default_and_drawn_when_on(tab: Tab) -> None:
    box = tab.panels.layers.checkboxes["uncertainty"]
    assert "2σ" in box.label and "exaggerated" in box.label
    cones = tab.controller.layers["uncertainty"]
    assert box.value is False and not cones.visible
    box.value = True
    assert cones.visible
    n = tab.controller.computed.ident.table.n
    handles = cones.handles
    assert {f"cone{j}" for j in range(1, n + 1)} <= set(handles)
    # The legend states the factor and each axis's 2 sigma from the refinement's covariance.
    ref = tab.controller.computed.ident.refinement
    types = tab.controller.computed.ident.table.joint_types
    std = axis_direction_std(ref.solution, types, ref.uncertainty.noise)
    legend = handles["legend"].text
    factor = cone_factor(std)
    assert f"2σ × {factor:g}" in legend
    assert f"2: {math.degrees(2 * std[1]):.2g}°" in legend
    box.value = False
    assert not cones.visible


def test_the_cone_factor_typed_in_the_view_tab_is_drawn_and_stated(tab: Tab) -> None:
    field = tab.panels.layers.cone_factor
    assert field.visible and field.value == 0.0  # 0: from the data
    tab.panels.layers.checkboxes["uncertainty"].value = True
    cones = tab.controller.layers["uncertainty"]
    ref = tab.controller.computed.ident.refinement
    types = tab.controller.computed.ident.table.joint_types
    std = axis_direction_std(ref.solution, types, ref.uncertainty.noise)
    assert cones.spec.factor == cone_factor(std)
    field.value = 300.0
    assert cones.spec.factor == 300.0 and "2σ × 300 " in cones.handles["legend"].text
    np.testing.assert_allclose(
        cones.spec.half_angles, np.minimum(2 * std * 300.0, MAX_HALF_ANGLE), rtol=1e-12
    )
    field.value = -5.0  # refused in one line, the cones stay as they were
    assert any("Cone factor" in note[1] or "Cone factor" in note[0] for note in tab.errors())
    assert cones.spec.factor == 300.0
    field.value = 0.0
    assert cones.spec.factor == cone_factor(std)


def test_residual_plot_per_joint_matches_the_refinement(tab: Tab) -> None:
    computed = tab.controller.computed
    ref = computed.ident.refinement
    plots = tab.panels.tables.residuals
    joints = computed.loaded.recording.joints
    assert len(plots.charts) == len(joints)
    for j, (chart, jr) in enumerate(zip(plots.charts, joints, strict=True)):
        x, r1, r2 = chart.data
        assert len(x) == len(jr.points) and list(x[:3]) == [0.0, 1.0, 2.0]
        # The plotted residuals (mm) give the solver's own per-joint RMS (3 coordinates).
        rms_m = math.sqrt((np.sum(r1**2) + np.sum(r2**2)) / (3 * len(x))) / 1e3
        assert rms_m == pytest.approx(ref.residual_rms_joint[j], rel=1e-6)
        assert f"{ref.residual_rms_joint[j] * 1e3:.4f} mm" in chart.title
        assert chart.visible
        # The y axis: symmetric about 0, covering every plotted residual, labelled in mm.
        lo, hi = chart.scales["y"]["range"]
        largest = max(np.abs(r1).max(), np.abs(r2).max())
        assert lo == -hi and largest <= hi <= MAX_OVERSHOOT * largest
        y_axis = chart.axes[1]
        assert "mm" in y_axis["label"] and chart.axes[0]["label"] == "sample"
        ticks = y_axis["splits"]
        assert ticks[0] == lo and ticks[-1] == hi and 0.0 in ticks and len(ticks) >= 5
        assert [float(v) for v in y_axis["values"]] == pytest.approx(list(ticks))
    tab.panels.conventions.inputs["refine"].value = False
    assert not any(c.visible for c in plots.charts)
    assert "Not refined" in plots.note.content


@pytest.mark.parametrize(
    ("largest", "half", "step"),
    [(0.21, 0.3, 0.1), (0.101, 0.15, 0.05), (0.0123, 0.015, 0.005), (2.7, 3.0, 1.0), (55, 60, 20)],
)
def test_residual_axis_just_covers_the_largest_residual(largest, half, step) -> None:
    axis = residual_axis(largest)
    assert axis.half_range == pytest.approx(half) and axis.step == pytest.approx(step)
    assert largest <= axis.half_range <= MAX_OVERSHOOT * largest
    assert axis.ticks[0] == -axis.ticks[-1] and len(axis.ticks) in (5, 7)
    assert "0" in axis.labels and len(set(axis.labels)) == len(axis.labels)


def test_residual_axis_overshoot_is_bounded_over_many_scales() -> None:
    for largest in np.geomspace(1e-4, 1e3, 2001):
        axis = residual_axis(float(largest))
        assert largest <= axis.half_range <= MAX_OVERSHOOT * largest * (1 + 1e-9)
        assert len(axis.ticks) <= 7


def test_residual_axis_of_exact_data_is_a_visible_zero_line() -> None:
    axis = residual_axis(0.0)
    assert axis.half_range > 0 and axis.labels[len(axis.labels) // 2] == "0"
