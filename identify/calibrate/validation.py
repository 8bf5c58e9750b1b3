"""Held-out validation of the refinement: which model predicts samples it was not fitted on.

A lower residual on the samples a model was fitted on proves nothing: a model with
more freedom always fits its own data better, and on a real recording the whole-chain
fit may buy its lower residual by bending the chain to what the model does not
describe (the KUKA recording's row 6 moved 10 sigma from its datasheet). So each
sweep is cut into VALIDATION_FOLDS runs in recording order, and for each fold the
candidates are fitted on the other runs of every sweep and scored on the held-out
run (its samples' distances from their joint's predicted circle or line, the
refinement's residuals):

- ``geometric``: the joint-by-joint identification, refitted on the training runs;
- ``refined``: the maximum-likelihood chain with one tracked point for every sweep;
- ``per-sweep``: the same chain with a tracked point of its own for every sweep but
  the last: for a recording in which the arm does not come back to exactly the same
  pose between sweeps (a joint held by a servo settles a little differently each time),
  which moves the tracked point as the held joints would, sweep by sweep. Scored as
  evidence, never kept: with a free point per sweep nothing ties a joint's zero to the
  others' (the sweeps no longer meet at one point), so the thetas stay where they
  started and their std is meaningless.

Held-out runs are contiguous, so a slow error along a sweep (correlated residuals)
is held out with its run instead of being interpolated from its neighbours.
The default keeps ``refined`` unless ``geometric`` predicts the held-out samples
better by more than VALIDATION_MARGIN, and says when ``per-sweep`` does.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from dhscope.identify.calibrate.refinement import refined_solution, refinement_start
from dhscope.identify.calibrate.solver import (
    ChainState,
    Layout,
    Problem,
    residuals,
    state_from_table,
)
from dhscope.identify.errors import GeometryError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.geometry.conventions import RobustLoss
from dhscope.identify.geometry.fits import AxisFit
from dhscope.identify.geometry.frames import FrameStep

CandidateModel = Literal["geometric", "refined", "per-sweep"]
"""The models compared on held-out samples (see the module docstring)."""

VALIDATION_FOLDS = 4
"""Runs per sweep: each held out once, fitted on the other three (75 % of every arc,
so each fold's fit is close to the full one's, and a held-out run is a quarter of
the arc: long against the residuals' correlation on the paper's recordings)."""

VALIDATION_SAMPLES_PER_JOINT = 1_000
"""Samples per joint the folds use (evenly strided): the comparison of the
candidates, not their estimates, is what the folds are for; 4 x 3 fits on 1,000
samples per joint cost about three refinements of such a recording, whatever its
length."""

MIN_SAMPLES_PER_FOLD = 4
"""A sweep with fewer samples per run than this is too short to cut (no validation)."""

VALIDATION_MARGIN = 0.05
"""``geometric`` replaces ``refined`` (and ``per-sweep`` is said) only when its
held-out RMS is lower by more than 5 %: on simulated white noise (where ``refined``
is the right model) the candidates' held-out RMS agree within ~1 %, so the default
never flips by chance; on the KUKA recording ``per-sweep`` predicts 3.4x better."""


@dataclass(frozen=True)
class HeldOutScore:
    """How well one candidate predicted the samples it was not fitted on."""

    model: CandidateModel
    rms: float
    """RMS per coordinate (x, y, z) of the held-out samples' residuals (m); NaN if a
    fold could not be fitted."""
    rms_joint: tuple[float, ...]
    """The same per joint (m)."""


@dataclass(frozen=True)
class Validation:
    """The candidates' held-out scores and the one kept."""

    folds: int
    samples: int
    """Held-out samples scored (every fold's, all joints)."""
    scores: tuple[HeldOutScore, ...]
    chosen: CandidateModel
    reason: str
    """Why, in words with the figures (for the notes)."""

    def score(self, model: CandidateModel) -> HeldOutScore:
        """The score of one candidate."""
        return next(s for s in self.scores if s.model == model)


GeometricRefit = Callable[
    [Sequence[np.ndarray]], tuple[DHTable, Sequence[FrameStep], Sequence[AxisFit]]
]
"""Given per joint the training samples (tracked offsets already subtracted), the
geometric identification on them: its table, frames and fits (the pipeline's)."""


def fold_of(samples: int, folds: int) -> np.ndarray:
    """(N,) the run (0 .. folds-1) of each sample of a sweep, in recording order."""
    return (np.arange(samples) * folds) // max(samples, 1)


def per_sweep_points(joints: int, own: Sequence[int] = ()) -> tuple[int, ...]:
    """Joints (1-based) with their own tracked point in the per-sweep model: every
    joint but the last (whose point is the one in frame n), and those already own."""
    return tuple(sorted(set(range(1, joints)) | set(own)))


def _held_out_ssr(
    state: ChainState, layout: Layout, points: Sequence[np.ndarray], joint_types: str
) -> np.ndarray:
    """Each joint's sum of squared residuals (m^2) of held-out samples under ``state``."""
    res = residuals(state, layout, Problem(tuple(points), joint_types))
    return np.array([float((r**2).sum()) for r in res])


FoldScores = tuple[tuple[int, dict[str, np.ndarray], np.ndarray], ...]
"""Per fold scored: its index, each candidate's per-joint sum of squared held-out
residuals (m^2) and the per-joint count of held-out samples."""


def validate_refinement(
    fits: Sequence[AxisFit],
    home: np.ndarray,
    refit: GeometricRefit,
    *,
    base_held: bool,
    own: Sequence[int] = (),
    loss: RobustLoss = "linear",
    folds: int = VALIDATION_FOLDS,
    start_point: np.ndarray | None = None,
) -> Validation | None:
    """Score the candidates on held-out runs of every sweep; None when the sweeps are
    too short to cut or a fold cannot be fitted (the refinement is then kept as is).

    Args:
        fits: The full recording's fits (their points, tracked offsets subtracted).
        home: Recording pose (rad, m).
        refit: The geometric identification on given samples (see GeometricRefit).
        base_held: Frame 0 is the convention's fixed base.
        own: Joints (1-based) that tracked their own point (a tracked offset).
        loss: The refinement's loss.
        folds: Runs per sweep.
        start_point: The tracked point at the recording pose (base frame, m) the full
            recording chose: every fold starts from it (the same pose, so the same
            point; searching the candidates again per fold would cost more than the
            folds' solves and could pick another side on fewer samples).
    """
    scores = score_folds(
        fits,
        home,
        refit,
        range(folds),
        base_held=base_held,
        own=own,
        loss=loss,
        folds=folds,
        start_point=start_point,
    )
    return combine_folds([scores], folds)


def score_folds(
    fits: Sequence[AxisFit],
    home: np.ndarray,
    refit: GeometricRefit,
    which: Sequence[int],
    *,
    base_held: bool,
    own: Sequence[int] = (),
    loss: RobustLoss = "linear",
    folds: int = VALIDATION_FOLDS,
    start_point: np.ndarray | None = None,
) -> FoldScores | None:
    """:func:`validate_refinement`'s work on the folds ``which`` alone (its arguments):
    each fold's candidates fitted on the other runs and scored on the held-out one.
    The folds are independent, so parts of them can be scored apart (side by side) and
    put together by :func:`combine_folds`. None as :func:`validate_refinement`'s."""
    points = [f.points[:: max(1, -(-len(f.points) // VALIDATION_SAMPLES_PER_JOINT))] for f in fits]
    if min(len(p) for p in points) < folds * MIN_SAMPLES_PER_FOLD:
        return None
    n = len(fits)
    jt = "".join(f.axis.joint_type for f in fits)
    labels = [fold_of(len(p), folds) for p in points]
    out = []
    for k in which:
        train = [p[lab != k] for p, lab in zip(points, labels, strict=True)]
        test = [p[lab == k] for p, lab in zip(points, labels, strict=True)]
        ssr: dict[str, np.ndarray] = {}
        try:
            table, frames, fold_fits = refit(train)
            shared = refinement_start(
                table,
                frames,
                fold_fits,
                home,
                base_held=base_held,
                own=own,
                start_point=start_point,
            )
            geometric = replace(
                state_from_table(table, home, shared.tracked_point, shared.own),
                own_points=shared.state.own_points,
            )
            ssr["geometric"] = _held_out_ssr(geometric, shared.layout, test, jt)
            # The refinement as the pipeline runs it (a pair whose tilt the data prove
            # gets its alpha freed after the Hayati test): the model scored is the one kept.
            refits: tuple[tuple[CandidateModel, Sequence[int]], ...] = (
                ("refined", own),
                ("per-sweep", per_sweep_points(n, own)),
            )
            for model, joints in refits:
                sol = refined_solution(
                    table,
                    frames,
                    fold_fits,
                    home,
                    base_held=base_held,
                    own=joints,
                    loss=loss,
                    start_point=start_point,
                )
                ssr[model] = _held_out_ssr(sol.state, sol.layout, test, jt)
        except (GeometryError, np.linalg.LinAlgError, ValueError):
            return None
        out.append((k, ssr, np.array([len(t) for t in test], dtype=float)))
    return tuple(out)


def combine_folds(parts: Sequence[FoldScores | None], folds: int) -> Validation | None:
    """The validation from every fold's scores (:func:`score_folds`' parts, in any
    split), summed in fold order; None if any part is None or a fold is missing."""
    if any(p is None for p in parts):
        return None
    by_fold = {k: (ssr, count) for part in parts if part is not None for k, ssr, count in part}
    if sorted(by_fold) != list(range(folds)):
        return None
    models: tuple[CandidateModel, ...] = ("geometric", "refined", "per-sweep")
    n = len(by_fold[0][1])
    ssr = {m: np.zeros(n) for m in models}
    counts = np.zeros(n)
    for k in range(folds):
        fold_ssr, count = by_fold[k]
        for m in models:
            ssr[m] += fold_ssr[m]
        counts += count
    scores = tuple(
        HeldOutScore(
            m,
            math.sqrt(float(ssr[m].sum()) / (3 * counts.sum())),
            tuple(math.sqrt(s / (3 * c)) for s, c in zip(ssr[m], counts, strict=True)),
        )
        for m in models
    )
    if not all(math.isfinite(s.rms) for s in scores):
        return None
    chosen, reason = _choose(scores, folds)
    return Validation(folds, int(counts.sum()), scores, chosen, reason)


def _choose(scores: Sequence[HeldOutScore], folds: int) -> tuple[CandidateModel, str]:
    by = {s.model: s.rms for s in scores}
    figures = ", ".join(f"{s.model} {s.rms * 1e3:.4f} mm" for s in scores)
    head = f"held-out validation ({folds} runs per sweep; RMS per coordinate: {figures})"
    chosen: CandidateModel = "refined"
    if by["geometric"] < (1 - VALIDATION_MARGIN) * by["refined"]:
        chosen = "geometric"
    said = (
        f"{head}: kept the refined chain"
        if chosen == "refined"
        else f"{head}: kept the geometric identification; the refinement predicts worse"
    )
    if by["per-sweep"] < (1 - VALIDATION_MARGIN) * by[chosen]:
        # Not kept: a free point per sweep leaves each joint's zero (where its sweep
        # meets the others at the recording pose) to the start, and its std says nothing.
        said += (
            f"; a tracked point per sweep predicts {by[chosen] / by['per-sweep']:.1f}x better: "
            "the sweeps do not share one tracked point (the held joints did not come back "
            "to the same pose between sweeps, or the point moved), and one point for all "
            "bends the chain, most where a sweep's circle is small"
        )
    return chosen, said


__all__ = [
    "MIN_SAMPLES_PER_FOLD",
    "VALIDATION_FOLDS",
    "VALIDATION_MARGIN",
    "VALIDATION_SAMPLES_PER_JOINT",
    "CandidateModel",
    "FoldScores",
    "GeometricRefit",
    "HeldOutScore",
    "Validation",
    "combine_folds",
    "fold_of",
    "per_sweep_points",
    "score_folds",
    "validate_refinement",
]
