"""Held-out validation of the refinement (identify.validation).

Truth: a simulated robot with white noise (the refined chain is the right model, so
it must be kept, and every candidate predicts held-out samples at the noise floor);
the paper's KUKA recording (controller positions whose held joints sit a few
millidegrees off in each sweep: with a held pose per sweep the refined chain predicts
held-out samples at the coordinates' printed precision, where one held pose for every
sweep could not), and its datasheet (the data README, ``assets/robots/iiwa7.yaml``), which the
controller's positions follow to their printed precision (see
``tests/benchmarks/bench_held_pose.py``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np
import pytest

from dhscope.identify.api import identify_recording
from dhscope.identify.calibrate.refinement import refined_solution, refinement_start, solve_chain
from dhscope.identify.calibrate.validation import (
    combine_folds,
    per_sweep_points,
    score_folds,
    validate_refinement,
)
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.fits import AxisFit
from dhscope.identify.geometry.frames import FrameStep
from dhscope.identify.pipeline import _geometric_refit
from dhscope.identify.report import to_document
from tests.synthetic import UR3
from tests.test_refine import HOME6, run, skew_6r

FLOOR = math.sqrt(2 / 3)
"""Held-out residual RMS per coordinate over the noise: 2 residual dof in 3 coordinates."""

KUKA_ROW_MM = 0.5
"""Every refined a and d of the KUKA within this of the datasheet (mm)..."""

KUKA_ROW_DEG = 0.2
"""...and every alpha and theta within this (deg)."""

KUKA_FK_UNREFINED = 4.9e-5
"""The geometric (unrefined) table's FK RMS against the datasheet (m): the refined
one must be no worse."""

KUKA_QUANTUM = 5
"""Significant digits the KUKA controller's coordinates are printed with."""

KUKA_FLOOR_FACTOR = 1.6
"""The refined chain's (and the per-sweep candidate's) held-out RMS over
the recording's quantisation RMS per coordinate (0.0023-0.0028 mm): measured 0.6-1.3x
(the 2 residuals of a sample in 3 coordinates, and one coordinate of each sweep rounded
on a finer step); a model that left real structure would be several times above it
(one held pose for every sweep: up to 3.9x the per-sweep candidate's)."""

KUKA_GEOMETRIC_EXCESS = 2.0
"""The geometric table's held-out RMS over the quantisation RMS on every joint at least
this (measured 2.1-6.4x): joint by joint, each fit's error adds up down the chain."""

KUKA_TAU_RANGE_DEG = (0.5e-3, 10e-3)
"""The held pose per sweep's prior std the KUKA's data must give (deg): the free
datasheet fit with each sweep's held joints free (tests/benchmarks/bench_held_pose.py)
puts them up to 17 mdeg off on joints 1-6 (RMS a few mdeg), and the refinement meets
the datasheet for any tau from 5 to 20 mdeg there; measured 1.9 mdeg."""


def _fold_is_full_solve(
    table: DHTable,
    frames: Sequence[FrameStep],
    fits: Sequence[AxisFit],
    home: np.ndarray,
    point: np.ndarray | None,
) -> None:
    """A fold's solve (``refined_solution``: no closing exact-curvature pass) reaches the
    chain, cost and iterations of the full solve (with it), for the refined and the
    per-sweep candidates."""
    for own in ((), per_sweep_points(table.n)):
        start = refinement_start(
            table, frames, fits, home, base_held=False, own=own, start_point=point
        )
        full = solve_chain(start, table, frames, home, base_held=False).final
        fold = refined_solution(
            table, frames, fits, home, base_held=False, own=own, start_point=point
        )
        assert np.array_equal(fold.state.rows, full.state.rows)
        assert np.array_equal(fold.state.point, full.state.point)
        assert fold.state.own_points.keys() == full.state.own_points.keys()
        assert len(fold.state.own_points) == len(own)
        for j, p in full.state.own_points.items():
            assert np.array_equal(fold.state.own_points[j], p)
        assert fold.normal.ssr == full.normal.ssr
        assert fold.iterations == full.iterations


def test_folds_skip_only_the_closing_curvature():
    """On a skew arm and on the UR3 (parallel pairs: the Hayati fit), simulated."""
    for table in (skew_6r(), UR3):
        ident, _ = run(table, HOME6, noise=5e-5, seed=3, refine=False)
        assert ident.fits is not None
        choice = ident.tracked_point_choice
        point = choice.point if choice is not None else None
        _fold_is_full_solve(ident.table, ident.frames, ident.fits, HOME6, point)


def test_folds_skip_only_the_closing_curvature_kuka(faria_data):
    """On the paper's KUKA, whose per-sweep solve measures the exact curvature along
    its weak directions during its iterations (which must stay)."""
    ident = identify_recording(faria_data / "KUKA", robot="kuka")
    assert ident.fits is not None
    table, frames, fits = _geometric_refit(ident)([f.points for f in ident.fits])
    choice = ident.tracked_point_choice
    point = choice.point if choice is not None else None
    _fold_is_full_solve(table, frames, fits, ident.home, point)


def test_white_noise_keeps_the_refined_chain_and_predicts_at_the_floor():
    noise = 5e-5
    ident, _ = run(skew_6r(), HOME6, noise=noise, seed=5)
    v = ident.validation
    assert v is not None and v.chosen == "refined"
    assert ident.refinement is not None
    assert any(n.startswith("held-out validation") for n in ident.notes)
    for s in v.scores:
        # Held-out samples are predicted at the noise floor (a little above: the fits
        # did not see them), by every candidate.
        assert 0.95 * FLOOR * noise < s.rms < 1.15 * FLOOR * noise, (s.model, s.rms)
    assert "a tracked point per sweep" not in v.reason
    doc = json.loads(json.dumps(to_document(ident)))
    assert doc["validation"]["chosen"] == "refined"
    assert set(doc["validation"]["held_out_rms"]) == {"geometric", "refined", "per-sweep"}


def test_folds_scored_in_parts_give_the_whole_validation():
    """Folds scored apart (as the pipeline forks them, alternate folds; or one by one,
    out of order) and combined give exactly what one pass over every fold gives; a
    missing fold or a part that could not be fitted gives no validation."""
    ident, _ = run(UR3, HOME6, noise=5e-5, seed=4, refine=False)
    assert ident.fits is not None
    choice = ident.tracked_point_choice
    kwargs = {"base_held": False, "start_point": choice.point if choice else None}
    refit = _geometric_refit(ident)
    whole = validate_refinement(ident.fits, HOME6, refit, **kwargs)
    assert whole is not None
    alternate = [score_folds(ident.fits, HOME6, refit, range(h, 4, 2), **kwargs) for h in (0, 1)]
    singles = [score_folds(ident.fits, HOME6, refit, [k], **kwargs) for k in (3, 1, 0, 2)]
    for parts in (alternate, singles):
        assert combine_folds(parts, 4) == whole
    assert combine_folds(singles[:3], 4) is None
    assert combine_folds([*singles[:3], None], 4) is None


def test_kuka_held_pose_per_sweep_is_found_and_reported(faria_data):
    """The KUKA's sweeps disagree by their held joints' pose: the refinement adopts a
    held pose per sweep (tau from the data, said in the report and the JSON), after
    which a tracked point per sweep no longer predicts better (it did, 2.5x, with one
    held pose for every sweep)."""
    ident = identify_recording(faria_data / "KUKA", robot="kuka")
    ref, v = ident.refinement, ident.validation
    assert ref is not None and v is not None and ref.held_pose is not None
    hp = ref.held_pose
    assert hp.adopted, hp
    lo, hi = KUKA_TAU_RANGE_DEG
    assert lo < math.degrees(hp.tau) < hi, math.degrees(hp.tau)
    assert hp.offsets_max < math.radians(hi) * 5, hp
    refined, per_sweep = v.score("refined").rms, v.score("per-sweep").rms
    assert refined < 0.5 * v.score("geometric").rms, v.reason
    assert refined <= per_sweep, v.reason
    assert v.chosen == "refined"
    doc = json.loads(json.dumps(to_document(ident)))
    assert doc["refinement"]["held_pose"]["adopted"] is True
    assert doc["refinement"]["held_pose"]["tau"] == pytest.approx(hp.tau)
    assert "held pose per sweep: tau = " in hp.note()


def _quantisation_rms(points: np.ndarray, digits: int) -> float:
    """RMS per coordinate (m) of rounding every coordinate to ``digits`` significant digits."""
    mag = np.floor(np.log10(np.maximum(np.abs(points), 1e-12)))
    step = 10.0 ** (mag - (digits - 1))
    return float(np.sqrt((step**2 / 12).mean()))


def test_kuka_sweeps_are_circles_to_the_controllers_printed_precision(faria_data):
    """What the KUKA data contain besides the model: coordinates with 5 significant
    digits (steps of 10 um above 0.1 m), and a pose per sweep. With a held pose per
    sweep the refined chain predicts every sweep's held-out runs at that quantisation
    floor (as a tracked point per sweep does): the residuals one held pose
    left (0.0035-0.0135 mm held out) were the sweeps' disagreement, not noise."""
    for j in range(1, 8):
        for line in (faria_data / "KUKA" / f"j{j}.csv").read_text().split():
            for v in line.split(","):
                digits = v.lstrip("-").split("e")[0].replace(".", "").lstrip("0")
                assert len(digits) <= KUKA_QUANTUM, (j, v)
    ident = identify_recording(faria_data / "KUKA", robot="kuka")
    v = ident.validation
    assert ident.fits is not None and v is not None
    per_sweep, refined = v.score("per-sweep").rms_joint, v.score("refined").rms_joint
    geometric = v.score("geometric").rms_joint
    for j in range(7):
        floor = _quantisation_rms(ident.fits[j].points, KUKA_QUANTUM)
        assert refined[j] < KUKA_FLOOR_FACTOR * floor, (j + 1, refined[j], floor)
        assert geometric[j] > KUKA_GEOMETRIC_EXCESS * floor, (j + 1, geometric[j], floor)
        # Joint 7's too: its per-sweep folds held the tracked point's radial coordinate
        # (a gauge's wrong parameter, see solver.hold_null_directions) and left it at
        # 2.3x the floor (5.8 um) until the held coordinate was the one along its circle.
        assert per_sweep[j] < KUKA_FLOOR_FACTOR * floor, (j + 1, per_sweep[j], floor)


def test_kuka_refined_is_within_its_datasheet(faria_data):
    """The paper's KUKA, refinement on (the default, with its held pose per sweep),
    every row within 0.5 mm / 0.2 deg of the datasheet and FK against it no worse than
    the unrefined table's 0.049 mm (one held pose for every sweep bent row 6: a -0.66
    mm, theta 0.33 deg, FK 0.109 mm)."""
    ident = identify_recording(faria_data / "KUKA", robot="kuka")
    assert ident.refinement is not None and ident.comparison is not None
    diff = ident.comparison.difference
    assert np.abs(diff[:, [0, 2]]).max() <= KUKA_ROW_MM * 1e-3, diff
    assert np.degrees(np.abs(diff[:, [1, 3]])).max() <= KUKA_ROW_DEG, diff
    assert ident.comparison.fk_rms <= KUKA_FK_UNREFINED, ident.comparison.fk_rms
