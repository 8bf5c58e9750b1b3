"""The refinement step of the pipeline: from the geometric identification to the ML chain.

Owns what :mod:`identify.refine` (the solver) needs from an identification and what
the reports need back: the tracked point's first estimate (the point where every
joint's circle or line meets: the tracked point at the recording pose lies on all of
them), the gauge from the frames' relations, the DH fit, the Hayati fit of pairs
taken as parallel (with the test of which model the data support), the uncertainty,
and the forward-kinematics change the refinement made.

Long because the DH fit, its Hayati alternative, the refit of tilted rows and the
validation's bare solution share one start and one gauge, written once here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from dhscope.identify.calibrate.held_pose import (
    HeldPose,
    estimate_held_pose,
    fitted_offsets,
    prior_shape,
    with_held_pose,
)
from dhscope.identify.calibrate.solver import (
    ChainState,
    Layout,
    Problem,
    RobustLoss,
    Solution,
    gauge_layout,
    point_world,
    problem_reach,
    solve,
    state_from_table,
    sum_of_squares,
    table_from_state,
)
from dhscope.identify.calibrate.uncertainty import (
    NUISANCE_PREFIX,
    Uncertainty,
    noise_estimate,
    random_configurations,
    uncertainty,
)
from dhscope.identify.errors import GeometryError
from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.forms.hayati import HayatiChain, HayatiRow
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.geometry.fits import AxisFit
from dhscope.identify.geometry.frames import EXACTLY_IDENTICAL_ANGLE, MIN_NORMAL_LENGTH, FrameStep
from dhscope.identify.geometry.tracked_point import locate_tracked_point

HAYATI_SIGNIFICANCE = 0.01
"""The Hayati model is supported when the drop in residual is this unlikely under the
DH model (a chi-square test with two degrees of freedom per Hayati row)."""


@dataclass(frozen=True)
class HayatiRefinement:
    """The chain refined with Hayati rows for the pairs the DH table takes as parallel."""

    rows: tuple[int, ...]
    """1-based rows written as Hayati rows."""
    chain: HayatiChain
    """The refined mixed chain (identify.hayati's one definition)."""
    tracked_point: np.ndarray
    """(3,) in its frame n (m)."""
    std: tuple[dict[str, float], ...]
    """Per row: standard deviations of its parameters (m, rad)."""
    residual_rms_dh: float
    """RMS over every coordinate of the DH fit (m)."""
    residual_rms_hayati: float
    """The same for the Hayati fit (m)."""
    chi2: float
    """(SSR_dh - SSR_hayati) / sigma^2: chi-square with ``dof`` degrees of freedom if DH holds."""
    dof: int
    p_value: float
    supported: Literal["dh", "hayati"]
    """The model the data support (``hayati`` when p < HAYATI_SIGNIFICANCE)."""
    fk_difference_rms: float
    """Tracked-point distance between the two refined models over random configurations (m)."""
    fk_difference_max: float
    converged: bool


@dataclass(frozen=True)
class Refinement:
    """What the refinement found."""

    table: DHTable
    """The refined DH table (robot joint values)."""
    initial_table: DHTable
    """The geometric identification's table."""
    tracked_point: np.ndarray
    """(3,) refined tracked point in frame n (m)."""
    initial_tracked_point: np.ndarray
    """Its first estimate (where the joints' loci meet), in the initial frame n."""
    own_points: dict[int, np.ndarray]
    """1-based joint -> its own tracked point (frame n, m), where tracked offsets were given."""
    residual_rms: float
    """RMS over every coordinate (x, y, z) of every sample after refinement (m)."""
    initial_residual_rms: float
    """The same for the geometric identification (m)."""
    residual_rms_joint: tuple[float, ...]
    """Per joint, after refinement (m)."""
    samples: int
    iterations: int
    converged: bool
    loss: RobustLoss
    scale: float
    """The robust loss's scale (m); 0 for linear."""
    downweighted: int
    """Samples whose residual exceeded the robust scale (0 for linear)."""
    held: tuple[str, ...]
    """Parameters held at the conventions' values (the gauge) or as undetermined."""
    uncertainty: Uncertainty
    fk_change_rms: float
    """Tracked-point distance between the refined and initial chains over random
    configurations (m)."""
    fk_change_max: float
    hayati: HayatiRefinement | None
    solution: Solution
    problem: Problem
    warnings: tuple[str, ...]
    held_pose: HeldPose | None = None
    """The held pose per sweep's test and estimate (None: not tested, a robust loss)."""

    def row_std(self, i: int) -> dict[str, float]:
        """Standard deviations of row i (1-based): a, alpha, d, theta (m, rad)."""
        return {k: self.uncertainty.std_of(f"{k}{i}") for k in ("a", "alpha", "d", "theta")}


def home_point(fits: Sequence[AxisFit], skip: Sequence[int] = ()) -> np.ndarray:
    """The tracked point at the recording pose: where every joint's locus meets, the
    one the sweeps pass through (:func:`identify.tracked_point.locate_tracked_point`).
    ``skip``: joints (0-based) that tracked another point (an offset)."""
    return locate_tracked_point(fits, skip).point


def chi2_sf(stat: float, dof: int) -> float:
    """P(chi-square with an even ``dof`` > stat): exp(-x/2) sum_{i<dof/2} (x/2)^i / i!."""
    half = 0.5 * stat
    term, total = 1.0, 1.0
    for i in range(1, dof // 2):
        term *= half / i
        total += term
    return min(1.0, math.exp(-half) * total)


def _nearest_on_locus(fit: AxisFit, p: np.ndarray) -> np.ndarray:
    """The point of a joint's circle (or line) nearest ``p``."""
    c, n = fit.axis.point, fit.axis.direction
    rel = p - c
    foot = c + (rel @ n) * n
    if fit.axis.joint_type == "P":
        return foot
    radial = p - foot
    norm = float(np.linalg.norm(radial))
    return foot + (radial / norm * fit.radius if norm > 0 else 0.0)


IDENTICAL_SLACK = 10.0
"""A row counts as written identical (or parallel) when its alpha is within this many
x frames.EXACTLY_IDENTICAL_ANGLE of 0 or 180 deg (rounding of the frames' algebra)."""


def _kinds(frames: Sequence[FrameStep], table: DHTable) -> list[str]:
    """How each pair's row was written, which is what the gauge follows: a pair
    classified identical but nearly so is written by the frames as two lines (common
    normal, or parallel), and then keeps its measured a and alpha: ``near-identical``
    (its common normal's place and direction, d and theta, are rounding noise on
    lines that close: held; a and alpha refined)."""
    out: list[str] = []
    for f, row in zip(frames[1:-1], table.rows, strict=False):
        kind: str = f.relation.kind if f.relation is not None else "skew"
        if kind == "identical":
            flat = abs(math.sin(row.alpha)) < IDENTICAL_SLACK * EXACTLY_IDENTICAL_ANGLE
            if not flat:
                kind = "near-identical"
            elif abs(row.a) > MIN_NORMAL_LENGTH:
                kind = "parallel"
        out.append(kind)
    return out


def _exactly_parallel(state: ChainState, kinds: Sequence[str]) -> ChainState:
    """Rows of pairs taken as parallel get alpha exactly 0 or 180 deg (identical pairs
    also a = 0): the DH approximation the convention made, held during the fit; what
    it costs is the Hayati fit's to say. The frames may carry the measured tilt."""
    rows = state.rows.copy()
    for i, kind in enumerate(kinds):
        if kind in ("parallel", "identical"):
            rows[i, 1] = math.pi * round(rows[i, 1] / math.pi)
        if kind == "identical":
            rows[i, 0] = 0.0
    return replace(state, rows=rows)


def _rms(ssr: float, samples: int) -> float:
    return math.sqrt(ssr / max(3 * samples, 1))


def _hayati_start(state: ChainState, rows: Sequence[int]) -> ChainState:
    """The DH solution with d = 0 on the Hayati rows (identify.hayati's row has no d):
    frame i slides along the parallel axis i+1 and row i+1's d takes up the shift."""
    r = state.rows.copy()
    for i in sorted(rows):
        shift = r[i, 2]
        r[i, 2] = 0.0
        if i + 1 < len(r):
            r[i + 1, 2] += shift * math.cos(r[i, 1])
    return replace(state, rows=r)


def _fk_difference(
    a: ChainState, b: ChainState, joint_types: str, home: np.ndarray
) -> tuple[float, float]:
    q = random_configurations(joint_types) - home
    dist = np.linalg.norm(point_world(a, q, joint_types) - point_world(b, q, joint_types), axis=1)
    return math.sqrt(float((dist**2).mean())), float(dist.max())


def _hayati(
    dh: Solution,
    hayati: HayatiSolve,
    problem: Problem,
    home: np.ndarray,
    noise: float,
) -> tuple[HayatiRefinement, list[str]]:
    """The Hayati model's report from its fit (:func:`solve_chain`'s): its table, the
    std of its rows, the test, and how far the two models' tracked points part."""
    sol, rows, stat, p_value = hayati.solution, hayati.rows, hayati.chi2, hayati.p_value
    unc = uncertainty(sol, problem, home, fk=False)
    dof = 2 * len(rows)
    supported: Literal["dh", "hayati"] = "hayati" if hayati.supported else "dh"
    fk_rms, fk_max = _fk_difference(dh.state, sol.state, problem.joint_types, home)
    table_rows: list[HayatiRow | DHRow] = []
    std_rows = []
    samples = problem.samples
    for i, (jt, r) in enumerate(zip(problem.joint_types, sol.state.rows, strict=True)):
        a, alpha, d, theta, beta = r
        if jt == "R":
            theta -= home[i]
        else:
            d -= home[i]
        names = ("a", "alpha", "d", "theta", "beta") if i in rows else ("a", "alpha", "d", "theta")
        std_rows.append(
            {k: unc.std_of(f"{k}{i + 1}") for k in names if not (i in rows and k == "d")}
        )
        if i in rows:
            table_rows.append(HayatiRow(float(theta), float(a), float(alpha), float(beta)))
        else:
            table_rows.append(DHRow(float(a), float(alpha), float(d), float(theta)))
    chain = HayatiChain(tuple(table_rows), problem.joint_types, sol.state.base.copy())
    result = HayatiRefinement(
        rows=tuple(i + 1 for i in rows),
        chain=chain,
        tracked_point=sol.state.point.copy(),
        std=tuple(std_rows),
        residual_rms_dh=_rms(dh.normal.ssr, samples),
        residual_rms_hayati=_rms(sol.normal.ssr, samples),
        chi2=stat,
        dof=dof,
        p_value=p_value,
        supported=supported,
        fk_difference_rms=fk_rms,
        fk_difference_max=fk_max,
        converged=sol.converged,
    )
    warnings = []
    if fk_rms > noise:
        pairs = ", ".join(f"{i}-{i + 1}" for i in result.rows)
        warnings.append(
            f"axes {pairs} taken as parallel: Hayati's tilt moves the tracked point by "
            f"{fk_rms * 1e3:.3f} mm RMS, more than the noise ({noise * 1e3:.3f} mm); the data "
            f"support the {'Hayati' if supported == 'hayati' else 'DH'} model "
            f"(chi-square {stat:.1f}, {dof} dof, p = {p_value:.2g})"
        )
    return result, warnings


@dataclass(frozen=True)
class RefinementStart:
    """What the solver starts from: the samples, the geometric chain, the gauge."""

    problem: Problem
    state: ChainState
    """The geometric table with parallel rows snapped, and the first tracked point(s)."""
    layout: Layout
    """The conventions' gauge (and the holds of a prismatic joint's own point)."""
    kinds: tuple[str, ...]
    """How each pair's row was written (see :func:`_kinds`)."""
    own: tuple[int, ...]
    """Joints (0-based) with their own tracked point."""
    tracked_point: np.ndarray
    """(3,) the first shared tracked point, in the geometric frame n (m)."""


def refinement_start(
    table: DHTable,
    frames: Sequence[FrameStep],
    fits: Sequence[AxisFit],
    home: np.ndarray,
    *,
    base_held: bool,
    own: Mapping[int, object] | Sequence[int] | None = None,
    start_point: np.ndarray | None = None,
) -> RefinementStart:
    """The solver's start from a geometric identification (see :func:`refine_chain`).

    ``own``: joints (1-based) that get their own tracked point (a mapping's keys, e.g.
    the tracked offsets, or a sequence). ``start_point``: the tracked point at the
    recording pose (base frame, m) the recording chose; default: the loci's meeting point.
    """
    jt = table.joint_types
    n = table.n
    problem = Problem(tuple(f.points for f in fits), jt)
    own_idx = sorted(j - 1 for j in (own or ()) if 1 <= j <= n)
    p_home = home_point(fits, own_idx) if start_point is None else np.asarray(start_point, float)
    frame_n = frame_poses(table, home)[-1]
    t0 = (np.linalg.inv(frame_n) @ np.append(p_home, 1.0))[:3]
    kinds = _kinds(frames, table)
    state0 = _exactly_parallel(state_from_table(table, home, t0, own_idx), kinds)
    for j in own_idx:
        # A joint that tracked another point: start from the point of its own locus
        # nearest the shared one (its offset is what the user said, not its truth).
        own_world = _nearest_on_locus(fits[j], p_home)
        state0.own_points[j] = (np.linalg.inv(frame_n) @ np.append(own_world, 1.0))[:3]
    lay = gauge_layout(
        n,
        kinds,
        own=own_idx,
        base_held=base_held,
        last_alpha=float(state0.rows[-1, 1]),
        joint_types=jt,
    )
    poses = frame_poses(table, home)
    for j in own_idx:
        if jt[j] == "P":
            # A prismatic joint's own point slides along its axis unseen: hold the
            # point's frame-n coordinate closest to that axis.
            along = poses[-1][:3, :3].T @ poses[j][:3, 2]
            lay.held[lay.own_point(j) + int(np.argmax(np.abs(along)))] = True
    return RefinementStart(problem, state0, lay, tuple(kinds), tuple(own_idx), t0)


def tilted_depths(tilted: Sequence[int], n: int) -> tuple[str, ...]:
    """The d of each tilted row (0-based) and of the row after it: the pair's common
    normal slides along the nearly parallel axes as the two trade, which the data see
    only at second order (not a structural null direction to hold)."""
    return tuple(f"d{k + 1}" for i in tilted for k in (i, i + 1) if k < n)


def _tilted_solve(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    loss: RobustLoss,
    dh: Solution,
    tilted: Sequence[int],
    curvature: bool = True,
) -> Solution:
    """The DH fit with the tilted rows' alpha and d free (see :func:`tilted_depths`);
    where the tilt is too slight for the data to place the common normal (the solve
    walks along it: see the solver's WALK_STEPS), d is held at the convention's value
    instead, as for a parallel pair: a converged fit that depends on the parallel-origin
    rule."""
    n = layout.n
    sol = solve(
        state,
        layout,
        problem,
        loss,
        dh.scale or None,
        keep_free=tilted_depths(tilted, n),
        curvature=curvature,
        stop_walks=True,
    )
    if sol.converged:
        return sol
    held = layout.held.copy()
    for i in tilted:
        held[layout.row(i, "d")] = True
    return solve(
        state, replace(layout, held=held), problem, loss, dh.scale or None, curvature=curvature
    )


def _hayati_rows(kinds: Sequence[str], angles: Sequence[float], joint_types: str) -> list[int]:
    """Rows (0-based) the Hayati fit writes as Hayati rows: revolute pairs taken as
    parallel whose axes the frames measured tilted."""
    return [
        i
        for i, (k, ang) in enumerate(zip(kinds, angles, strict=True))
        if k == "parallel" and ang > 0 and joint_types[i] == "R"
    ]


@dataclass(frozen=True)
class HayatiSolve:
    """The Hayati fit of the pairs taken as parallel, and its test against the DH fit."""

    solution: Solution
    rows: tuple[int, ...]
    """0-based rows written as Hayati rows."""
    chi2: float
    """(SSR_dh - SSR_hayati) / sigma^2, sigma from the Hayati fit's residuals."""
    p_value: float
    supported: bool
    """The data refute exact parallelism (p < HAYATI_SIGNIFICANCE)."""


@dataclass(frozen=True)
class ChainSolves:
    """The solves of one refinement, as :func:`solve_chain` runs them."""

    start: RefinementStart
    dh: Solution
    """The DH fit (parallel rows snapped)."""
    hayati: HayatiSolve | None
    """The Hayati fit, where a pair taken as parallel was measured tilted."""
    tilted: Solution | None
    """The DH fit again with the tilted rows' alpha free, where the Hayati test said so."""
    held_pose: HeldPose | None = None
    """The held pose per sweep's test (None: not tested)."""
    pose: Solution | None = None
    """The one-pose chain refitted with a held pose per sweep, where the test adopted it."""

    @property
    def one_pose(self) -> Solution:
        """The chain with one held pose for every sweep: the tilted refit or the DH fit."""
        return self.tilted if self.tilted is not None else self.dh

    @property
    def final(self) -> Solution:
        """The refined chain: with a held pose per sweep where adopted, else :attr:`one_pose`."""
        return self.pose if self.pose is not None else self.one_pose


def held_pose_solve(
    solves: ChainSolves, loss: RobustLoss, *, curvature: bool = True
) -> ChainSolves:
    """The held pose per sweep tested at the one-pose optimum and, where the data
    adopt it, the chain refitted with every sweep's held-joint offsets under the
    estimated prior (see :mod:`identify.calibrate.held_pose`). Linear loss only (a robust
    loss's cost has no Gaussian likelihood to integrate). ``curvature``: as
    :func:`solve_chain`'s."""
    one, problem = solves.one_pose, solves.start.problem
    if loss != "linear" or len(problem.points) < 2:
        return solves
    est, _, lam = estimate_held_pose(one, problem)
    if not est.adopted:
        return replace(solves, held_pose=est)
    jt = problem.joint_types
    n = len(jt)
    layout = with_held_pose(one.layout, jt, lam * prior_shape(jt, problem_reach(problem)))
    state = replace(one.state, offsets=np.zeros((n, n)))
    # The one-pose solve's holds stand (its null directions; the prior leaves none), and
    # the exact curvature is measured only where that solve found a weak direction.
    sol = solve(
        state,
        layout,
        problem,
        loss,
        find_null=False,
        newton=bool(one.weak),
        curvature=curvature,
    )
    if not np.isfinite(sol.normal.ssr):
        return replace(solves, held_pose=replace(est, adopted=False, tau=0.0))
    rms, worst = fitted_offsets(sol.state, jt)
    return replace(solves, held_pose=replace(est, offsets_rms=rms, offsets_max=worst), pose=sol)


def solve_chain(
    start: RefinementStart,
    table: DHTable,
    frames: Sequence[FrameStep],
    home: np.ndarray,
    *,
    base_held: bool,
    loss: RobustLoss = "linear",
    hayati: bool = True,
    held_pose: bool = True,
    curvature: bool = True,
) -> ChainSolves:
    """The refinement's solves, written once for :func:`refine_chain` and the held-out
    validation's :func:`refined_solution`.

    The DH fit; then, on pairs taken as parallel whose axes the frames measured tilted,
    the Hayati fit and its chi-square test (the noise from the Hayati fit's residuals);
    where the data refute exact parallelism, the DH fit again with those rows' alpha
    (and d, see :func:`tilted_depths`) free. Last (``held_pose``), the test of a held
    pose per sweep and, where adopted, the refit with it (:func:`held_pose_solve`).
    ``curvature``: False leaves out each solve's closing exact-curvature pass (same
    states and costs, no covariance): what a caller that scores the chain but reports
    no std (the held-out validation) needs.
    """
    solves = _one_pose_solves(
        start,
        table,
        frames,
        home,
        base_held=base_held,
        loss=loss,
        hayati=hayati,
        curvature=curvature,
    )
    return held_pose_solve(solves, loss, curvature=curvature) if held_pose else solves


def _one_pose_solves(
    start: RefinementStart,
    table: DHTable,
    frames: Sequence[FrameStep],
    home: np.ndarray,
    *,
    base_held: bool,
    loss: RobustLoss,
    hayati: bool,
    curvature: bool,
) -> ChainSolves:
    """:func:`solve_chain`'s solves with one held pose for every sweep."""
    problem, kinds, jt, n = start.problem, start.kinds, table.joint_types, table.n
    sol = solve(start.state, start.layout, problem, loss, curvature=curvature)
    if not np.isfinite(sol.normal.ssr):
        raise GeometryError("refinement diverged")
    angles = [f.relation.angle if f.relation is not None else 0.0 for f in frames[1:-1]]
    rows = _hayati_rows(kinds, angles, jt) if hayati else []
    if not rows:
        return ChainSolves(start, sol, None, None)
    last_alpha = float(start.state.rows[-1, 1])
    lay = gauge_layout(
        n,
        kinds,
        own=start.own,
        base_held=base_held,
        last_alpha=last_alpha,
        hayati=rows,
        joint_types=jt,
    )
    lay.held[lay.point :] |= sol.layout.held[lay.point :]  # the tracked points' holds
    hay = solve(
        _hayati_start(sol.state, rows), lay, problem, loss, sol.scale or None, curvature=curvature
    )
    noise = noise_estimate(hay, problem)
    stat = max(sol.normal.ssr - hay.normal.ssr, 0.0) / max(noise, 1e-300) ** 2
    p_value = chi2_sf(stat, 2 * len(rows))
    test = HayatiSolve(hay, tuple(rows), stat, p_value, p_value < HAYATI_SIGNIFICANCE)
    if not test.supported:
        return ChainSolves(start, sol, test, None)
    # The data refute exact parallelism: alpha = 0 would cost more than the noise.
    # Free alpha and d on those rows: the pair is two skew lines, and holding d at a
    # parallel-origin rule's value would make each rule a different robot. Their
    # common normal's place trades d against the next row's d at second order only:
    # that direction is left to the exact curvature, not held as null.
    tilted = list(rows)
    start_rows = sol.state.rows.copy()
    geometric = state_from_table(table, home, start.tracked_point, start.own).rows
    start_rows[tilted, 1] = geometric[tilted, 1]
    lay_t = gauge_layout(
        n,
        kinds,
        own=start.own,
        base_held=base_held,
        last_alpha=last_alpha,
        tilted=tilted,
        joint_types=jt,
    )
    lay_t.held[lay_t.point :] |= sol.layout.held[lay_t.point :]
    refit = _tilted_solve(
        replace(sol.state, rows=start_rows), lay_t, problem, loss, sol, tilted, curvature
    )
    return ChainSolves(start, sol, test, refit)


def refined_solution(
    table: DHTable,
    frames: Sequence[FrameStep],
    fits: Sequence[AxisFit],
    home: np.ndarray,
    *,
    base_held: bool,
    own: Sequence[int] = (),
    loss: RobustLoss = "linear",
    start_point: np.ndarray | None = None,
) -> Solution:
    """The refined chain alone, as :func:`refine_chain` reaches it, without its
    uncertainty or the Hayati model's report: what a held-out validation scores
    (``start_point``: as :func:`refinement_start`'s)."""
    start = refinement_start(
        table, frames, fits, home, base_held=base_held, own=own, start_point=start_point
    )
    return solve_chain(
        start, table, frames, home, base_held=base_held, loss=loss, curvature=False
    ).final


def refine_chain(
    table: DHTable,
    frames: Sequence[FrameStep],
    fits: Sequence[AxisFit],
    home: np.ndarray,
    *,
    base_held: bool,
    tracked_offsets: Mapping[int, np.ndarray] | None = None,
    loss: RobustLoss = "linear",
    hayati: bool = True,
    start_point: np.ndarray | None = None,
) -> Refinement:
    """Refine a geometric identification on its own samples (the fits' points).

    Args:
        table: The identification's table (its gauge is kept).
        frames: Its frames (their relations say which rows are parallel or identical).
        fits: The joint fits; their points are the samples (after tracked offsets).
        home: Recording pose (rad, m).
        base_held: Frame 0 is the convention's fixed base (``identity``).
        tracked_offsets: Joints (1-based) whose points had an offset: each gets its
            own tracked point.
        loss: Robust loss.
        hayati: Also fit Hayati rows on the pairs taken as parallel.
        start_point: The tracked point at the recording pose (base frame, m) to start
            from, already chosen (:func:`home_point` otherwise).

    Raises:
        GeometryError: the refinement is undefined (a tracked point on a revolute axis).
    """
    jt = table.joint_types
    start = refinement_start(
        table,
        frames,
        fits,
        home,
        base_held=base_held,
        own=tracked_offsets,
        start_point=start_point,
    )
    problem, state0, lay = start.problem, start.state, start.layout
    own, t0 = list(start.own), start.tracked_point
    solves = solve_chain(start, table, frames, home, base_held=base_held, loss=loss, hayati=hayati)
    sol = solves.dh
    # The geometric table as written (its measured tilts too): the solves start from
    # it with parallel rows snapped, a refit of tilted rows from the refined chain.
    geometric = replace(state_from_table(table, home, t0, own), own_points=state0.own_points)
    geometric_ssr = (
        sol.initial_ssr  # no row was snapped: the first solve started from it
        if np.array_equal(geometric.rows, state0.rows)
        else sum_of_squares(geometric, lay, problem)
    )
    warnings: list[str] = []
    if not sol.converged:
        warnings.append(f"refinement did not converge in {sol.iterations} iterations")
    if sol.extra_held:
        warnings.append(
            "refinement: not determined by the data, held: " + ", ".join(sol.extra_held)
        )
    hay: HayatiRefinement | None = None
    if solves.hayati is not None:
        hay, hay_warn = _hayati(sol, solves.hayati, problem, home, noise_estimate(sol, problem))
        warnings += hay_warn
    if solves.tilted is not None:
        assert hay is not None
        sol = solves.tilted
        warnings.append(
            "refinement: alpha of row(s) "
            + ", ".join(str(i) for i in hay.rows)
            + (
                " refined, with d (not 0: the data show the tilt, so the pair is two skew "
                "lines and d is where their common normal is, whatever the parallel-origin "
                "rule; weakly determined, see its std): prefer the Hayati model"
                if not any(sol.layout.held[sol.layout.row(i - 1, "d")] for i in hay.rows)
                else " refined (not 0: the data show the tilt); d stays the convention's (too "
                "slight a tilt to place the common normal), so this table depends on the "
                "parallel-origin rule: prefer the Hayati model"
            )
        )
    sol = solves.final
    if solves.pose is not None and not sol.converged:
        warnings.append(
            f"refinement with a held pose per sweep did not converge in {sol.iterations} iterations"
        )
    # The uncertainty of the chain reported (its profile likelihood is the costly part:
    # once, on the final fit). The flags follow the model they describe.
    unc = uncertainty(sol, problem, home)
    warnings += [f"refinement: {f}" for f in unc.flags]
    refined = table_from_state(sol.state, jt, home)
    if unc.noise_model is not None:
        # The final fit's residuals (a first fit with a proven tilt snapped away has
        # residuals that are the tilt, not the noise).
        warnings += [f"uncertainty: {w}" for w in unc.noise_model.warnings]
    fk_rms, fk_max = _fk_difference(sol.state, state0, jt, home)
    names = sol.layout.names()
    return Refinement(
        table=refined,
        initial_table=table,
        tracked_point=sol.state.point.copy(),
        initial_tracked_point=t0,
        own_points={j + 1: sol.state.own_points[j].copy() for j in own},
        residual_rms=_rms(sol.normal.ssr, problem.samples),
        initial_residual_rms=_rms(geometric_ssr, problem.samples),
        residual_rms_joint=tuple(
            _rms(s, len(p)) for s, p in zip(sol.normal.ssr_joint, problem.points, strict=True)
        ),
        samples=problem.samples,
        iterations=sol.iterations,
        converged=sol.converged,
        loss=loss,
        scale=sol.scale,
        downweighted=sol.normal.downweighted,
        held=tuple(
            nm
            for nm, h in zip(names, sol.layout.held, strict=True)
            if h and not nm.startswith(NUISANCE_PREFIX)
        ),
        uncertainty=unc,
        fk_change_rms=fk_rms,
        fk_change_max=fk_max,
        hayati=hay,
        solution=sol,
        problem=problem,
        warnings=tuple(warnings),
        held_pose=solves.held_pose,
    )


__all__ = [
    "HAYATI_SIGNIFICANCE",
    "ChainSolves",
    "HayatiRefinement",
    "HayatiSolve",
    "Refinement",
    "RefinementStart",
    "chi2_sf",
    "home_point",
    "refine_chain",
    "refined_solution",
    "refinement_start",
    "solve_chain",
]
