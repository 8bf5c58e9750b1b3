"""The uncertainty under the residuals' own noise model (identify.noise_model).

Truth: simulated robots with AR(1)-correlated noise of known lag-1 (their actual
parameter and FK errors over many seeds), dense matrix algebra for the filtered sum,
and the paper's real recordings split into two halves (their models must differ by
what the two reports predict).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from dhscope.identify.api import identify_recording
from dhscope.identify.calibrate.compare import compare_identifications, split_recording
from dhscope.identify.calibrate.noise_model import (
    NoiseModel,
    ar1_weighted_gram,
    block_jackknife,
    lag1_autocorrelation,
    run_edges,
    standstills,
)
from dhscope.identify.calibrate.solver import point_world, state_from_table
from dhscope.identify.calibrate.uncertainty import (
    predicted_fk_error,
    random_configurations,
    scaled_inverse,
)
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.identification import Identification
from dhscope.identify.io.readers import read_recording
from dhscope.identify.io.recording import Recording
from dhscope.identify.pipeline import identify
from dhscope.identify.report import format_text, to_document
from tests.correlated_noise import ar1_noise, correlated_sweep, ripple_sweep, standstill_sweep
from tests.synthetic import STANFORD, tracked_point_local
from tests.test_refine import HOME6, fk_rms, near_parallel_6r, run, skew_6r

NOISE = 1e-4
"""0.1 mm marginal std per coordinate."""

SEEDS = 30
"""Noise seeds per coverage run: the RMS of 16 z-scores per seed over 30 seeds is
known to a few percent; the FK ratio to about 10 %."""


def test_filtered_sum_is_the_dense_ar1_quadratic_form():
    """sum_kl rho^|k-l| a_k a_l^T against the explicit Toeplitz matrix, across blocks."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(300, 4))
    for rho in (0.0, 0.5, 0.97):
        k = np.arange(len(a))
        sigma = rho ** np.abs(k[:, None] - k[None, :])
        np.testing.assert_allclose(ar1_weighted_gram(a.T, rho), a.T @ sigma @ a, rtol=1e-10)


def test_lag1_of_a_simulated_ar1_series():
    rng = np.random.default_rng(4)
    got = np.mean([lag1_autocorrelation(ar1_noise(rng, 2000, 0.8, 1.0)[:, 0]) for _ in range(20)])
    assert abs(got - 0.8) < 0.02


def test_white_noise_keeps_the_white_model_and_says_so():
    ident, _ = run(skew_6r(), HOME6, noise=5e-5, seed=1)
    ref = ident.refinement
    assert ref is not None and ref.uncertainty.noise_model is not None
    model = ref.uncertainty.noise_model
    assert model.kind == "white"
    assert not model.warnings
    assert not any(w.startswith("uncertainty:") for w in ident.warnings)
    assert "independent white noise" in format_text(ident)


def _coverage(rho: float) -> tuple[np.ndarray, float, float]:
    """z-scores of rows 2-5 (gauge-free), and the actual FK error over the predicted one
    and over the white-noise prediction, over SEEDS recordings with AR(1) noise."""
    table, home = skew_6r(), HOME6
    exact, point = run(table, home, noise=0.0, samples=200)
    truth = exact.table.as_array()
    q = random_configurations(table.joint_types, 200, seed=9)
    want = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
    conv = resolve_conventions()
    z, actual, predicted, white = [], [], [], []
    for seed in range(SEEDS):
        rec, _ = correlated_sweep(table, home, rho=rho, noise=NOISE, seed=seed)
        ident = identify(rec, table.joint_types, conv, home=home)
        ref = ident.refinement
        assert ref is not None and ref.uncertainty.noise_model is not None
        rows = ident.table.as_array()
        for i in range(2, 6):
            std = ref.row_std(i)
            for k, name in enumerate(("a", "alpha", "d", "theta")):
                diff = rows[i - 1, k] - truth[i - 1, k]
                if name in ("alpha", "theta"):
                    diff = math.remainder(diff, 2 * math.pi)
                z.append(diff / std[name])
        st = state_from_table(ident.table, np.zeros(table.n), ref.tracked_point)
        err = np.linalg.norm(point_world(st, q, table.joint_types) - want, axis=1)
        actual.append(float((err**2).mean()))
        predicted.append(ref.uncertainty.fk_rms**2)
        white.append(ref.uncertainty.noise_model.fk_rms_white**2)
    return (
        np.asarray(z),
        math.sqrt(np.mean(actual) / np.mean(predicted)),
        math.sqrt(np.mean(actual) / np.mean(white)),
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("rho", "z_rms_max", "within1", "within2"),
    [(0.5, 1.25, 0.58, 0.88), (0.9, 1.6, 0.5, 0.8)],
)
def test_coverage_on_ar1_correlated_noise(rho, z_rms_max, within1, within2):
    """Correlated noise: the reported std and predicted FK error hold where the white
    ones understate (at lag-1 0.9, by sqrt(19) = 4.4x). The residuals' lag-1 is a
    little low (the fit absorbs the slowest part of the noise), so at 0.9 the std is
    still ~25 % short: the bounds say so."""
    z, fk_ratio, fk_white_ratio = _coverage(rho)
    z_rms = float(np.sqrt((z**2).mean()))
    assert 0.8 < z_rms < z_rms_max, z_rms
    assert np.mean(np.abs(z) < 1) > within1
    assert np.mean(np.abs(z) < 2) > within2
    assert 0.75 < fk_ratio < 1.35, fk_ratio
    if rho >= 0.9:
        # The white model fails this test: the correction is what passes it.
        assert fk_white_ratio > 2.5, fk_white_ratio


RIPPLE_SEEDS = 20
"""Recordings per run of the ripple coverage test: the FK ratio's spread over 20 is
~10 %, well inside the bounds."""


def _fk_ratios(make: Callable[[int], Recording]) -> tuple[float, float, list[NoiseModel]]:
    """The actual FK error of the all-skew 6R over the predicted one, and over the AR(1)
    covariance alone's (RMS over RIPPLE_SEEDS recordings ``make(seed)``), and their
    noise models."""
    table, home = skew_6r(), HOME6
    point = tracked_point_local(table, home)
    q = random_configurations(table.joint_types, 200, seed=9)
    want = (end_pose(table, q) @ np.append(point, 1.0))[:, :3]
    actual, predicted, ar1, models = [], [], [], []
    for seed in range(RIPPLE_SEEDS):
        ident = identify(make(seed), "RRRRRR", resolve_conventions(), home=home)
        ref = ident.refinement
        assert ref is not None and ref.uncertainty.noise_model is not None
        model = ref.uncertainty.noise_model
        st = state_from_table(ident.table, np.zeros(table.n), ref.tracked_point)
        err = np.linalg.norm(point_world(st, q, table.joint_types) - want, axis=1)
        actual.append(float((err**2).mean()))
        predicted.append(ref.uncertainty.fk_rms**2)
        ar1.append(model.fk_rms_ar1**2)
        models.append(model)
    ratio = math.sqrt(np.mean(actual) / np.mean(predicted))
    return ratio, math.sqrt(np.mean(actual) / np.mean(ar1)), models


@pytest.mark.slow
def test_coverage_of_an_error_along_the_arc_that_the_fit_absorbs():
    """An error that depends on where along the arc the arm is (2-4 half-periods per
    sweep, 0.05 mm each, plus 0.02 mm white): the fit absorbs most of it, so the
    residuals show little and the AR(1) covariance alone predicts the FK error about
    2x short. The block jackknife over runs of each sweep (CR2) puts back what was
    absorbed: the actual error within 0.7-1.4x of the predicted one."""
    ratio, ratio_ar1, models = _fk_ratios(
        lambda seed: ripple_sweep(
            skew_6r(), HOME6, modes=(2, 3, 4), amplitude=5e-5, white=2e-5, seed=seed
        )
    )
    assert all(m.kind == "ar1" and m.jackknife_runs == 8 * 6 for m in models)
    assert 0.7 < ratio < 1.4, (ratio, ratio_ar1)
    assert ratio_ar1 > 1.6, ratio_ar1  # what the jackknife is for


@pytest.mark.slow
def test_coverage_of_a_stopped_controllers_repeated_readings():
    """Each sweep starts and ends with 100 copies of one reading (the arm stopped, the
    controller still reporting; the paper's Sawyer has 37-149 at its ends), white
    0.05 mm noise otherwise: one error repeated 100 times, which the fit leans on. The
    AR(1) covariance alone predicts the FK error >2.5x short; with each standstill a
    jackknife run of its own (CR3) the actual error is within 0.7-1.4x of the
    predicted one."""
    ratio, ratio_ar1, models = _fk_ratios(
        lambda seed: standstill_sweep(skew_6r(), HOME6, repeats=100, noise=5e-5, seed=seed)
    )
    assert all(m.kind == "ar1" and m.jackknife_runs > 0 for m in models)
    assert 0.7 < ratio < 1.4, (ratio, ratio_ar1)
    assert ratio_ar1 > 2.5, ratio_ar1


def test_a_standstill_is_a_jackknife_run_of_its_own():
    """Twenty copies of one reading (a standstill) in a 200-sample sweep: its run starts
    and ends where the standstill does; shorter repeats only move an edge past them."""
    pts = np.arange(200, dtype=float)[:, None] * np.ones((1, 3))
    pts[60:80] = pts[60]  # samples 60..79: a standstill
    pts[121:124] = pts[121]  # three repeats: not a standstill
    assert standstills(pts) == [(60, 80)]
    edges = list(run_edges(pts, 8))
    assert 60 in edges and 80 in edges
    assert not any(61 <= e <= 79 or 122 <= e <= 123 for e in edges), edges


def test_jackknife_runs_never_split_a_repeated_reading():
    """A stopped controller's repeated reading is one observation: a run edge that
    would fall inside it moves past it."""
    pts = np.arange(40, dtype=float)[:, None] * np.ones((1, 3))
    pts[3:17] = pts[3]  # samples 3..16 repeat sample 3
    edges = run_edges(pts, 8)
    assert edges[0] == 0 and edges[-1] == 40
    assert not any(4 <= e <= 16 for e in edges), edges
    assert np.all(np.diff(edges) > 0)
    free = np.arange(40, dtype=float)[:, None] * np.ones((1, 3))
    np.testing.assert_array_equal(run_edges(free, 8), np.arange(9) * 5)


def test_the_jackknife_agrees_with_the_white_covariance_on_white_noise():
    """CR2 is unbiased on independent noise: on simulated white recordings the block
    jackknife's predicted FK error (mean square over seeds) is the white one's, within
    15 %; it only adds where the residuals are not white."""
    jack, white = [], []
    for seed in range(6):
        ident, _ = run(skew_6r(), HOME6, noise=5e-5, seed=seed, samples=400)
        ref = ident.refinement
        assert ref is not None
        sol, prob = ref.solution, ref.problem
        free = np.flatnonzero(sol.layout.free)
        h_inv = scaled_inverse(sol.normal.h[np.ix_(free, free)])
        got = block_jackknife(sol, prob, h_inv)
        assert got is not None
        meat, runs = got
        assert runs == 8 * 6
        cov = h_inv @ meat[np.ix_(free, free)] @ h_inv
        q = random_configurations("RRRRRR")
        jack.append(predicted_fk_error(sol.state, sol.layout, cov, "RRRRRR", HOME6, q)[0] ** 2)
        white.append(ref.uncertainty.fk_rms**2)
    assert math.sqrt(np.mean(jack) / np.mean(white)) == pytest.approx(1.0, abs=0.15)


def test_a_white_recordings_json_has_no_nan():
    """The white model has no AR(1) figure: JSON says null (JSON has no NaN)."""
    ident, _ = run(skew_6r(), HOME6, noise=5e-5, seed=1)
    text = json.dumps(to_document(ident), allow_nan=False)
    block = json.loads(text)["refinement"]["noise_model"]
    assert block["kind"] == "white" and block["fk_rms_ar1"] is None
    assert block["jackknife_runs"] == 0


def test_correlated_recording_is_warned_with_the_figure():
    rec, _ = correlated_sweep(skew_6r(), HOME6, rho=0.95, noise=NOISE, seed=2)
    ident = identify(rec, "RRRRRR", resolve_conventions(), home=HOME6)
    warned = [w for w in ident.warnings if w.startswith("uncertainty: residuals along joint")]
    assert warned, ident.warnings
    assert "the white-noise std would understate the uncertainty about" in warned[0]
    ref = ident.refinement
    assert ref is not None and ref.uncertainty.noise_model is not None
    assert ref.uncertainty.noise_model.kind == "ar1"
    assert ref.uncertainty.fk_rms > 2 * ref.uncertainty.noise_model.fk_rms_white


@functools.cache
def _halves(data: Path, folder: str, robot: str, parts: int) -> tuple[Identification, ...]:
    """The two halves of a paper recording (alternate runs of ``parts`` per sweep),
    identified; kept for the tests of this module that use the same split."""
    first, second = split_recording(read_recording([data / folder]), parts)
    return identify_recording(first, robot=robot), identify_recording(second, robot=robot)


@pytest.mark.parametrize(("folder", "robot"), [("SAWYER1", "sawyer"), ("KUKA", "kuka")])
def test_real_recording_halves_differ_by_what_their_reports_predict(faria_data, folder, robot):
    """The paper's real recordings (controller positions, residuals correlated along
    every sweep), split into alternate sixths of each sweep: the two halves' models
    differ by 0.5-2x what their two reports predict.

    Both halves hold every sweep's held pose, so they cannot differ by it: the
    comparison of halves (``shared_poses``, as ``dhscope compare --split``) predicts
    their difference by the reports' noise share (``fk_rms_within``), one rule for
    every recording. The full prediction, which carries a new recording's poses, is
    larger where a held pose per sweep was adopted (the KUKA's: by far).

    The Sawyer's halves were 2.09x their AR(1) prediction: its error depends on where
    along the arc the arm is, and the fit absorbs most of it; the block jackknife
    over runs of each sweep is what brings them within 2x."""
    a, b = _halves(faria_data, folder, robot, 6)
    cmp = compare_identifications(a, b, shared_poses=True)
    refs = [i.refinement for i in (a, b)]
    assert refs[0] is not None and refs[1] is not None
    within = math.hypot(*(r.uncertainty.fk_rms_within for r in refs))
    assert cmp.predicted_rms == pytest.approx(within)
    assert 0.5 <= cmp.ratio <= 2.0, cmp.summary
    assert cmp.verdict == "consistent"
    for ref in refs:
        model = ref.uncertainty.noise_model
        assert model is not None and model.kind == "ar1" and model.jackknife_runs > 0
    if folder == "KUKA":
        full = compare_identifications(a, b)  # as two recordings would be compared
        assert full.predicted_rms > 2 * within


SPLITS = (2, 4, 6, 8, 10, 12)
"""Segments per sweep of the halves over which the repeat test is averaged."""


@pytest.mark.slow
@pytest.mark.parametrize(("folder", "robot"), [("SAWYER1", "sawyer"), ("KUKA", "kuka")])
def test_real_recording_halves_agree_with_their_reports_over_every_split(faria_data, folder, robot):
    """One pair of halves gives one ratio, which scatters: the FK difference is led by a
    few parameter directions, so even a right uncertainty gives ratios ~2x either way
    (the KUKA's: 2.0, 2.4, 1.3, 2.3, 0.4, 0.6 over these splits). Over six splits of
    each recording the root mean square of the ratios is within 0.5-2 (SAWYER1 ~1.1,
    KUKA ~1.7), and no single split is off by more than 3x."""
    ratios = []
    for parts in SPLITS:
        a, b = _halves(faria_data, folder, robot, parts)
        ratios.append(compare_identifications(a, b, shared_poses=True).ratio)
    rms = math.sqrt(float(np.mean(np.square(ratios))))
    assert 0.5 <= rms <= 2.0, ratios
    assert all(1 / 3 <= r <= 3 for r in ratios), ratios


def test_a_proven_tilt_is_not_mistaken_for_correlated_noise():
    """A pair taken as parallel whose tilt the data prove is refitted with alpha free:
    the noise model is measured on that final fit (white here), not on the first fit
    whose residuals are the tilt snapped away."""
    ident, _ = run(near_parallel_6r(0.45), HOME6, noise=5e-5, seed=0)
    ref = ident.refinement
    assert ref is not None and ref.uncertainty.noise_model is not None
    assert any("alpha of row(s) 2 refined" in w for w in ident.warnings)
    assert ref.uncertainty.noise_model.kind == "white"
    assert not [w for w in ident.warnings if w.startswith("uncertainty:")]


@pytest.mark.parametrize("row", [2, 3])
def test_noise_free_stanford_with_a_tilt_stays_exact_after_refinement(row):
    """Refinement must not move a noise-free result: the Stanford arm (prismatic joint
    3) with a 0.05 deg tilt on row 2 or 3, exact within 0.2 um refined as unrefined."""
    arr = STANFORD.as_array().copy()
    arr[row - 1, 1] += math.radians(0.05)
    table = DHTable.from_array(arr, STANFORD.joint_types)
    home = np.array([0.1, -0.4, 0.3, -0.3, 0.5, 0.2])
    q = random_configurations(table.joint_types, 300, seed=3)
    for refine in (False, True):
        ident, point = run(table, home, noise=0.0, refine=refine)
        assert fk_rms(ident, table, point, q) < 2e-7


@pytest.mark.slow
@pytest.mark.parametrize("tilt", [0.3, 0.45])
def test_every_convention_reaches_the_same_optimum_on_a_proven_tilt(tilt):
    """A near-parallel pair (taken as parallel, its tilt proven by the Hayati test) at
    0.05 mm noise: every sign rule and parallel-origin rule gives the same refined
    robot within 0.001 mm (maximum likelihood does not depend on how the table is
    written; holding d at each rule's value made each rule a different robot, 0.017 and
    0.040 mm apart at these tilts)."""
    table = near_parallel_6r(tilt)
    q = random_configurations(table.joint_types, 300, seed=3)
    worlds = []
    rules = (
        {},
        {"sign_rule": "paper", "parallel_origin": "previous-origin"},
        {"parallel_origin": "paper"},
    )
    for rule in rules:
        ident, _ = run(table, HOME6, noise=5e-5, seed=0, **rule)
        ref = ident.refinement
        assert ref is not None and ref.converged
        st = state_from_table(ident.table, np.zeros(table.n), ref.tracked_point)
        worlds.append(point_world(st, q, table.joint_types))
    spread = max(float(np.linalg.norm(w - worlds[0], axis=1).max()) for w in worlds)
    assert spread < 1e-6, f"{spread * 1e3:.6f} mm"
