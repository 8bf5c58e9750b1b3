"""The Plan tab: predicted FK error against sweep length and samples.

Checked against independent truth: the curves equal ``plan()`` / ``predict()`` run
directly at the tracker's noise (so the unit-noise shortcut is checked too), fall as
1/sqrt(N) with the samples and fall with longer sweeps; the 1/sqrt(N) extrapolation
matches a direct prediction; in a headless tab the charts show those numbers, a
recording alone gets a clear line instead of charts, and bad input is notified
while what was shown stays.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pytest
from viewer_clients import Tab, click, plain, upload, wait_for

from dhscope.app.viewer import plan_plot
from dhscope.app.viewer.panels import NO_ROBOT
from dhscope.app.viewer.plan_plot import (
    UNIT_NOISE,
    PlanAxes,
    PlanCurves,
    chart_data,
    plan_curves,
    plan_target,
)
from dhscope.app.viewer.sources import load_source
from dhscope.app.viewer.state import Inputs
from dhscope.identify.calibrate.plan import plan, predict, scaled_protocol
from dhscope.identify.errors import InputError
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.io.robots import load_robot
from dhscope.identify.io.urdf import UrdfChain
from dhscope.identify.simulate.recordings import simulate, write_recording

NOISE_MM = 0.05
"""The tracker noise of the checks (mm): not the unit noise the curves are computed at."""

SAMPLES = 100
"""Samples per joint of the protocol in the library checks (fast, still well fitted)."""

SAME = 1e-9
"""Relative tolerance where the same computation is done twice (only float rounding
of the noise scaling differs)."""

SQRT_N = 0.05
"""Relative spread allowed around the 1/sqrt(N) law from 200 samples on: the normal
matrix grows as N within O(1/N) (UR3: 0.2 % from ~1000 samples)."""

EXTRAPOLATION = 0.01
"""Relative error allowed for the 1/sqrt(N) extrapolation against a direct prediction."""

PLAN_TIMEOUT_S = 120.0
"""Seconds to wait for the worker (UR3: ~1 s alone; 2 cores shared by the suite)."""


@pytest.fixture(scope="module")
def ur3_target():
    return plan_target(load_source(Inputs(robot="ur3")), resolve_conventions())


@pytest.fixture(scope="module")
def ur3_curves(ur3_target) -> PlanCurves:
    return plan_curves(ur3_target, PlanAxes(SAMPLES, (50.0, 200.0), (50, 3000)))


# ----------------------------------------------------------------------------- library


def test_the_marked_point_is_plans_prediction_at_the_trackers_noise(ur3_target, ur3_curves):
    direct = plan(load_robot("ur3"), noise=NOISE_MM * 1e-3, samples=SAMPLES)
    data = chart_data(ur3_curves, NOISE_MM)
    at = int(np.flatnonzero(ur3_curves.sweep_percent == 100.0)[0])
    want = (direct.uncertainty.fk_rms * 1e3, direct.uncertainty.fk_p95 * 1e3)
    assert data["sweep"][1][at] == pytest.approx(want[0], rel=SAME)
    assert data["sweep"][2][at] == pytest.approx(want[1], rel=SAME)
    k = int(np.flatnonzero(ur3_curves.samples == SAMPLES)[0])
    assert data["samples"][1][k] == pytest.approx(want[0], rel=SAME)
    assert ur3_curves.lengthen_first == direct.lengthen_first is not None


def test_a_longer_sweep_is_predict_at_that_protocol(ur3_curves):
    """150 % of every sweep, predicted directly at the tracker's noise."""
    robot = load_robot("ur3")
    joints = plan(robot, noise=UNIT_NOISE, samples=SAMPLES).joints
    _, unc = predict(
        robot, noise=NOISE_MM * 1e-3, samples=SAMPLES, protocol=scaled_protocol(joints, 1.5)
    )
    data = chart_data(ur3_curves, NOISE_MM)
    at = int(np.flatnonzero(ur3_curves.sweep_percent == 150.0)[0])
    assert data["sweep"][1][at] == pytest.approx(unc.fk_rms * 1e3, rel=SAME)
    assert data["sweep"][2][at] == pytest.approx(unc.fk_p95 * 1e3, rel=SAME)


def test_error_falls_with_longer_sweeps(ur3_curves):
    pct, rms = ur3_curves.sweep_percent, ur3_curves.sweep_rms
    unclipped = pct < (ur3_curves.clipped_above or math.inf)
    assert unclipped.sum() >= 4
    assert np.all(np.diff(rms[unclipped]) < 0), rms
    assert np.all(np.diff(rms) <= 0), rms  # clipped sweeps cannot do worse either
    assert rms[0] > 2 * rms[pct == 100.0][0]  # half the sweep: several times the error


def test_error_falls_as_one_over_sqrt_samples(ur3_curves):
    n, rms = ur3_curves.samples, ur3_curves.samples_rms
    assert np.all(np.diff(rms) < 0), rms
    law = rms * np.sqrt(n)
    big = n >= 200
    assert big.sum() >= 4
    assert np.ptp(law[big]) / law[big].mean() < SQRT_N, law


def test_noise_scales_every_value_linearly(ur3_curves):
    a, b = chart_data(ur3_curves, NOISE_MM), chart_data(ur3_curves, 3 * NOISE_MM)
    for chart in ("sweep", "samples"):
        for k in (1, 2):
            np.testing.assert_allclose(b[chart][k], 3 * a[chart][k], rtol=SAME)


def test_extrapolation_above_the_direct_limit_matches_a_direct_prediction(
    ur3_target, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(plan_plot, "DIRECT_MAX_SAMPLES", 1000)
    curves = plan_curves(ur3_target, PlanAxes(SAMPLES, (90.0, 110.0), (500, 4000)))
    assert curves.extrapolated_above == 1000
    robot = load_robot("ur3")
    _, unc = predict(robot, noise=UNIT_NOISE, samples=4000, protocol=curves.joints)
    assert curves.samples[-1] == 4000
    assert curves.samples_rms[-1] == pytest.approx(unc.fk_rms, rel=EXTRAPOLATION)
    assert curves.samples_p95[-1] == pytest.approx(unc.fk_p95, rel=EXTRAPOLATION)


def test_a_second_order_protocol_is_computed_at_the_trackers_noise():
    """The COBRA stretched out shows point.y only at second order: its std grows as
    sqrt(sigma), so the unit-noise curves cannot be scaled; those at the tracker's
    noise are plan()'s own numbers."""
    target = plan_target(load_source(Inputs(robot="cobra650")), resolve_conventions())
    axes = PlanAxes(SAMPLES, (90.0, 110.0), (50, 200))
    unit = plan_curves(target, axes)
    assert "point.y" in unit.second_order and not unit.linear
    with pytest.raises(ValueError, match="that noise only"):
        chart_data(unit, NOISE_MM)
    exact = plan_curves(target, axes, noise=NOISE_MM * 1e-3)
    direct = plan(load_robot("cobra650"), noise=NOISE_MM * 1e-3, samples=SAMPLES)
    x, rms, _ = chart_data(exact, NOISE_MM)["sweep"]
    assert rms[int(np.flatnonzero(x == 100.0)[0])] == pytest.approx(
        direct.uncertainty.fk_rms * 1e3, rel=SAME
    )
    # What scaling the unit-noise curve would have drawn: several times too small.
    assert unit.protocol_rms * (NOISE_MM * 1e-3 / UNIT_NOISE) < 0.5 * exact.protocol_rms


def test_a_urdf_is_planned_over_its_joint_limits():
    """A URDF has no protocol: 100 % is its limits (as ``dhscope plan x.urdf``), and a
    longer sweep cannot be had, so the curve is flat past 100 %."""
    urdf = load_robot("ur3").urdf
    assert urdf is not None and urdf.is_file()
    loaded = load_source(Inputs(robot=None, urdf_path=urdf))
    target = plan_target(loaded, resolve_conventions())
    assert isinstance(target.source, UrdfChain) and target.ranges == "limits"
    curves = plan_curves(target, PlanAxes(SAMPLES, (75.0, 125.0), (50, 200)))
    direct = plan(loaded.chain, noise=NOISE_MM * 1e-3, samples=SAMPLES, ranges="limits")
    at = int(np.flatnonzero(curves.sweep_percent == 100.0)[0])
    rms = chart_data(curves, NOISE_MM)["sweep"][1]
    assert rms[at] == pytest.approx(direct.uncertainty.fk_rms * 1e3, rel=SAME)
    assert curves.clipped_above is not None and curves.clipped_above > 100.0
    assert rms[-1] == pytest.approx(rms[at], rel=SAME)  # at the limits already
    assert rms[0] > rms[at]


def test_bad_axes_are_refused_in_one_line(ur3_target):
    for axes, field in (
        (PlanAxes(2, (50.0, 200.0), (50, 1000)), "Samples per joint"),
        (PlanAxes(100, (200.0, 50.0), (50, 1000)), "Sweep axis (%)"),
        (PlanAxes(100, (0.0, 50.0), (50, 1000)), "Sweep axis (%)"),
        (PlanAxes(100, (50.0, 200.0), (1000, 50)), "Samples axis"),
    ):
        with pytest.raises(InputError, match=re.escape(field)):
            plan_curves(ur3_target, axes)


# ----------------------------------------------------------------------------- viewer


def _predicted(tab: Tab) -> None:
    """Wait for the charts, and for the redraw the worker asked for to be over (it runs
    on the worker's thread: an edit meanwhile would only mark it to run again)."""
    panel = tab.panels.plan
    assert wait_for(
        lambda: (
            panel.samples_chart is not None
            and not panel.worker.busy
            and not tab.controller._run_lock.locked()
        ),
        timeout=PLAN_TIMEOUT_S,
    ), plain(panel.note.content)


def test_predict_draws_plans_numbers_without_holding_the_tab(tab: Tab) -> None:
    panel = tab.panels.plan
    assert "Press **Predict**" in panel.note.content and not panel._box.visible
    start = time.perf_counter()
    click(panel.predict)
    returned = time.perf_counter() - start
    # The click only asked: the curves are computed on the worker's thread.
    assert panel.sweep_chart is None and "Computing" in panel.note.content, returned
    _predicted(tab)
    assert panel._box.visible
    sim = tab.controller.computed.loaded.inputs.simulation
    direct = plan(load_robot("ur3"), noise=NOISE_MM * 1e-3, samples=sim.samples)
    x, rms, p95, _ = panel.sweep_chart.data
    at = int(np.flatnonzero(x == 100.0)[0])
    assert rms[at] == pytest.approx(direct.uncertainty.fk_rms * 1e3, rel=SAME)
    assert p95[at] == pytest.approx(direct.uncertainty.fk_p95 * 1e3, rel=SAME)
    assert panel.sweep_chart.series[3]["points"]["filter"] == [at]  # the protocol marked
    n, s_rms, _, _ = panel.samples_chart.data
    k = int(np.flatnonzero(n == sim.samples)[0])
    assert panel.samples_chart.series[3]["points"]["filter"] == [k]
    assert s_rms[k] == pytest.approx(rms[at], rel=SAME)
    advice = plain(panel.advice.content)
    assert f"Lengthen joint {direct.lengthen_first}'s sweep first" in advice
    assert f"{direct.uncertainty.fk_rms * 1e3:.4f} mm" in advice
    # The noise only rescales the cached curves: no new computation.
    computed = panel.worker.computed
    panel.noise.value = 2 * NOISE_MM
    assert panel.worker.computed == computed
    assert panel.sweep_chart.data[1][at] == pytest.approx(2 * rms[at], rel=SAME)
    assert "0.1 mm tracker noise" in plain(panel.advice.content)


def test_bad_input_is_notified_and_the_plan_stays(tab: Tab) -> None:
    panel = tab.panels.plan
    click(panel.predict)
    _predicted(tab)
    shown = panel.sweep_chart.data[1].copy()
    before, request = tab.controller.computed, panel.request
    for handle, value in (
        (panel.noise, 0.0),
        (panel.noise, -0.05),
        (panel.samples, 2),
        (panel.sweep_axis, (200.0, 50.0)),
        (panel.samples_axis, (1000.0, 50.0)),
    ):
        count = len(tab.errors())
        handle.value = value
        assert len(tab.errors()) == count + 1, (handle.label, value)
        assert tab.errors()[-1][0] == "Not applied"
        assert panel.request == request  # nothing recorded
        assert tab.controller.computed is before  # the identification untouched
    assert panel.noise.value == NOISE_MM and panel.samples.value == request.axes.samples
    assert tuple(panel.sweep_axis.value) == request.axes.sweep_percent
    np.testing.assert_array_equal(panel.sweep_chart.data[1], shown)
    assert panel._box.visible


def test_recordings_alone_get_a_line_instead_of_charts(tab: Tab, tmp_path: Path) -> None:
    rec = simulate(load_robot("ur3"), samples=60, noise=5e-5)
    files = write_recording(rec, tmp_path)
    # "(none)" first: with the UR3 loaded, six files are identified as a UR3.
    tab.panels.source.robot.value = NO_ROBOT
    assert "Nothing loaded" in tab.panels.plan.note.content
    for path in sorted(p for p in files if p.suffix == ".csv"):
        upload(tab.panels.source.recording_upload, path.name, path.read_bytes())
    click(tab.panels.source.apply_uploads)
    assert not tab.errors(), tab.errors()
    loaded = tab.controller.computed.loaded
    assert loaded.robot is None and loaded.chain is None and not loaded.simulated
    panel = tab.panels.plan
    click(panel.predict)
    note = plain(panel.note.content)
    assert note.startswith("⚠ Cannot plan for") and "recordings alone" in note, note
    assert not panel._box.visible and panel.sweep_chart is None
    assert panel.worker.computed == 0  # nothing was attempted


def test_the_protocols_samples_follow_the_loaded_simulation(tab: Tab) -> None:
    panel = tab.panels.plan
    click(panel.predict)
    _predicted(tab)
    tab.panels.source.sim_samples.value = 150  # another simulation of the same robot
    assert tab.controller.computed.loaded.inputs.simulation.samples == 150
    assert panel.samples.value == 150 and panel.request.axes.samples == 150
    assert panel.request.asked  # the same robot: still predicted, now for 150 samples
    _predicted(tab)
    assert "150 samples per joint" in plain(panel.advice.content)
    n = panel.samples_chart.data[0]
    assert panel.samples_chart.series[3]["points"]["filter"] == [int(np.flatnonzero(n == 150)[0])]


def test_the_tab_plans_a_second_order_protocol_at_the_trackers_noise(tab: Tab) -> None:
    tab.panels.source.robot.value = "cobra650"
    assert tab.controller.computed.loaded.robot.name == "cobra650"
    panel = tab.panels.plan
    panel.samples_axis.value = (50.0, 200.0)  # few points: the COBRA's profile is costly
    panel.sweep_axis.value = (90.0, 110.0)
    click(panel.predict)
    _predicted(tab)
    assert wait_for(lambda: panel._shown is not None and not panel._shown[0].linear)
    curves, noise_mm = panel._shown
    assert noise_mm == NOISE_MM and curves.noise == pytest.approx(NOISE_MM * 1e-3, rel=SAME)
    sim = tab.controller.computed.loaded.inputs.simulation
    direct = plan(load_robot("cobra650"), noise=NOISE_MM * 1e-3, samples=sim.samples)
    x, rms, _, _ = panel.sweep_chart.data
    assert rms[int(np.flatnonzero(x == 100.0)[0])] == pytest.approx(
        direct.uncertainty.fk_rms * 1e3, rel=SAME
    )
    advice = plain(panel.advice.content)
    assert f"{direct.uncertainty.fk_rms * 1e3:.4f} mm" in advice
    assert "point.y: seen only at second order" in advice and "bent pose" in advice
