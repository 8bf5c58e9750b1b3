"""What the residuals say of the noise, and the covariance that follows from it.

The refinement's least squares is the maximum-likelihood estimate under independent
white noise, and ``sigma^2 H^-1`` its covariance. Real recordings break that
assumption: a controller's positions or a tracker's filtered output drift slowly
along a sweep (servo error of the joints held still, quantisation of a coordinate
that barely changes, a model the arm does not follow exactly), so successive
residuals are alike and the effective number of independent samples is a fraction
of the count. The estimate stays the least-squares one; its covariance must then be
the sandwich ``H^-1 M H^-1`` with ``M = J^T Sigma J`` the residuals' covariance seen
through the Jacobian.

Noise model (chosen over a block bootstrap, which needs the sweeps cut into many
blocks longer than their correlation, where a real sweep with lag-1 0.98 holds one
or two, and costs a refinement per resample): per joint and per residual component
(radial and axial; the two across a prismatic axis), a stationary first-order
autoregression along the recording order, with its own scale ``s`` and lag-1
correlation ``rho``, both measured on the residuals: ``Sigma_kl = s^2 rho^|k-l|``.
``M`` is summed exactly for that model in one pass over the samples (a first-order
recursive filter of the per-sample Jacobian rows); when ``rho`` is 0 and every ``s``
is the common noise it is ``sigma^2 H`` and the covariance is the white one. A
joint's lag-1 within LAG1_SIGNIFICANCE of what white noise gives counts as 0, so
white recordings keep the white covariance.

A residual-based model cannot see error that the fit absorbs: a slow deflection along
an arc, or a standstill cluster of repeated samples at a sweep's end, pulls the fit
to itself and leaves small residuals there (the paper's Sawyer: halves of one
recording 2.1x farther apart than the AR(1) covariance predicts). So the covariance
is also bounded below by a block jackknife over runs of each sweep: each sweep is cut
into JACKKNIFE_BLOCKS contiguous runs, and the covariance is the cluster-robust one
with the runs as clusters, each run's residuals first divided by what the fit
absorbed of them (its leverage: the CR2 estimator of Bell and McCaffrey, unbiased on
independent noise). That needs no model of the correlation inside a run, only runs
longer than it. A standstill (a stopped controller's repeated reading) is a run of
its own, whose residual is divided by its leverage's complement (CR3): one reading,
one error. The covariance used is a minimal one at least as large as both the
AR(1) one and this in every direction (:func:`loewner_upper_bound`): conservative, as
the larger of two noisy estimates is (each run-based estimate has only a few runs'
worth of degrees of freedom along a sweep's own parameters).

The figure a person reads is the AR(1) variance factor ``(1 + rho) / (1 - rho)``:
the effective sample size is ``N (1 - rho) / (1 + rho)`` and a std from white noise
understates one from this model by about ``sqrt((1 + rho) / (1 - rho))`` (lag-1
0.93: about 5x).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from dhscope.identify.calibrate.solver import (
    Layout,
    Problem,
    Solution,
    joint_terms,
    poses_and_locals,
)

NoiseKind = Literal["white", "ar1"]
"""``white``: independent samples, one noise level (the maximum-likelihood model);
``ar1``: per joint and residual component a scale and a lag-1 autocorrelation."""

LAG1_SIGNIFICANCE = 3.0
"""A joint's lag-1 autocorrelation counts as real when it exceeds this many times
1/sqrt(N), the spread of the estimate on N white samples (3: white noise passes the
test 99.9 % of the time, so simulated white recordings keep the white covariance)."""

MAX_LAG1 = 1.0 - 1e-9
"""Largest lag-1 correlation used: at 1 the model is a single error shared by the
whole sweep, which the exact sum below handles; only the printed factor diverges."""

WARN_FACTOR = 1.5
"""A joint whose correlation makes the white-noise std understate the uncertainty by
more than this factor is warned about (50 %: more than a noise estimate's own error
on a few hundred samples, and enough to mislead a comparison of two recordings)."""

SCALE_SPREAD_WARN = 3.0
"""Per-joint noise scales differing by more than this factor are said in a warning:
one noise level for every sweep (the white model) does not describe them."""

JACKKNIFE_BLOCKS = 8
"""Contiguous runs per sweep, the block jackknife's clusters: an eighth of the arc (17
deg of the paper's 140 deg sweeps), longer than the correlation time of every paper
recording but SAWYER1's joint 6 (123 of 907 samples), and 8 x n runs in all, so that
the estimate of the covariance has some dozens of degrees of freedom. Not a tuned
figure: the paper's halves in 6 runs are alike with 4 to 12 runs (SAWYER1 1.6-1.8x
their prediction, KUKA 1.1-1.4x)."""

MIN_STANDSTILL = 8
"""Samples repeating one reading exactly, at least, that make a standstill: the arm
stopped (the paper's Sawyer sweeps start and end with 37-149 of them) rather than a coordinate
that did not change in its last digit for a few samples."""

MIN_JACKKNIFE_SAMPLES = 8
"""A sweep with fewer than this many samples per run (8 runs) is left out of the
jackknife's sum, which then bounds only what the other sweeps determine (the AR(1)
covariance still covers it): a run of 8 samples holds 16 residuals against the 9 local
parameters of its joint, fewer would make nearly every run its own fit. (A run can be
shorter where an edge moved past repeated readings; the leverage handles it.)"""

FILTER_BLOCK = 128
"""Samples per block of the recursive filter: inside a block the filter is one
(B x B) lower-triangular Toeplitz product, between blocks a carried state; B flops
per sample and column, and no Python loop over samples."""


@dataclass(frozen=True)
class JointNoise:
    """What one joint's residuals say of the noise along its sweep."""

    joint: int
    """1-based joint."""
    samples: int
    """Residual samples along the sweep (each with 2 components)."""
    scale: tuple[float, float]
    """Standard deviation of each residual component (m): radial, axial (R), or the
    two across the axis (P)."""
    lag1: tuple[float, float]
    """Lag-1 autocorrelation of each component along the recording order, as measured."""
    correlation_time: tuple[float, float]
    """Integrated autocorrelation time of each component (samples; 1 for white)."""
    rho: tuple[float, float]
    """The AR(1) lag-1 correlation used: the larger of the measured lag-1 and the
    AR(1) one with that correlation time, 0 where the lag-1 is not significant (see
    LAG1_SIGNIFICANCE). A real sweep's correlation is rarely AR(1) (it falls, then
    drifts or ripples) and the variance of a sum depends on the correlation time; but
    on a few hundred samples that time is estimated low (the window truncates it and
    the fit absorbs the slowest part), where the lag-1 is nearly unbiased."""
    effective_samples: float
    """``N (1 - rho) / (1 + rho)`` of the more correlated component (at least 1)."""
    std_factor: float
    """``sqrt((1 + rho) / (1 - rho))`` of that component, at most sqrt(N): about how
    much a white-noise std understates the uncertainty this joint's sweep gives."""


@dataclass(frozen=True)
class NoiseModel:
    """The noise model the uncertainty assumes, and what the residuals said of it."""

    kind: NoiseKind
    """The model the covariance was computed under."""
    joints: tuple[JointNoise, ...]
    """Per joint, what its residuals say (empty when the model was not measured:
    a plan's given tracker noise, a robust loss)."""
    fk_rms_white: float
    """The predicted FK error RMS (m) the white-noise covariance would give (NaN if
    not computed): the report's fk_rms over this is the correlation's effect."""
    warnings: tuple[str, ...]
    """Where the residuals contradict white noise, in words with the figure."""
    fk_rms_ar1: float = math.nan
    """The predicted FK error RMS (m) of the AR(1) covariance alone (NaN where the
    model is white): the report's fk_rms over this is what the jackknife added."""
    jackknife_runs: int = 0
    """Runs the block jackknife summed over, all sweeps (0: not run, the model being
    white or no sweep long enough)."""

    @property
    def correlated(self) -> bool:
        """Whether any joint's residuals are significantly correlated."""
        return any(r > 0 for jn in self.joints for r in jn.rho)


def lag1_autocorrelation(values: np.ndarray) -> float:
    """Lag-1 autocorrelation of a series about its mean (0 for fewer than 3 values or
    a constant series)."""
    x = np.asarray(values, float)
    if len(x) < 3:
        return 0.0
    x = x - x.mean()
    den = float(x @ x)
    return float(x[:-1] @ x[1:]) / den if den > 0 else 0.0


SOKAL_WINDOW = 5.0
"""The integrated correlation time is summed over lags up to the first W with
W >= 5 tau(W) (Sokal's automatic window): long enough to take in a slow drift, short
enough that the estimate's noise (which grows with W) stays a fraction of it."""


def correlation_time(values: np.ndarray) -> float:
    """Integrated autocorrelation time ``tau = 1 + 2 sum_L rho_L`` (in samples) of a
    series, over Sokal's window (see SOKAL_WINDOW), at least 1: the variance of a
    mean over N samples is ``tau s^2 / N``. Computed from every lag by FFT."""
    x = np.asarray(values, float)
    n = len(x)
    if n < 3:
        return 1.0
    x = x - x.mean()
    size = 1 << (2 * n - 1).bit_length()
    spec = np.fft.rfft(x, size)
    acov = np.fft.irfft(spec * np.conj(spec), size)[:n]
    if acov[0] <= 0:
        return 1.0
    rho = acov / acov[0]
    tau = 1.0 + 2.0 * np.cumsum(rho[1:])
    window = np.arange(1, n)
    ok = np.flatnonzero(window >= SOKAL_WINDOW * tau)
    end = int(ok[0]) if len(ok) else n - 2
    return float(max(tau[end], 1.0))


def equivalent_lag1(tau: float) -> float:
    """The lag-1 correlation of the AR(1) series with correlation time ``tau``:
    ``(tau - 1) / (tau + 1)``."""
    return (tau - 1.0) / (tau + 1.0) if tau > 1 else 0.0


def _significant(lag1: float, samples: int) -> float:
    """The lag-1 correlation the model uses: the measured one where white noise would
    rarely give it (see LAG1_SIGNIFICANCE), else 0; never negative (an anticorrelated
    sweep averages better than white, which the white covariance already bounds)."""
    if samples < 3 or lag1 <= LAG1_SIGNIFICANCE / math.sqrt(samples):
        return 0.0
    return min(lag1, MAX_LAG1)


def ar1_factor(rho: float, samples: int) -> float:
    """``sqrt((1 + rho) / (1 - rho))`` capped at sqrt(N) (a whole sweep as one sample)."""
    if rho <= 0:
        return 1.0
    return min(math.sqrt((1 + rho) / (1 - rho)), math.sqrt(max(samples, 1)))


def _local_columns(pose: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(3, N) the samples in the joint's local frame, F_j^-1 . p: contiguous rows (numpy
    is slow on the (N, 3) columns, an inner loop of length 3)."""
    return pose[:3, :3].T @ (np.ascontiguousarray(points.T) - pose[:3, 3:4])


def _residual_rows(loc: np.ndarray, local: np.ndarray, joint_type: str) -> np.ndarray:
    """(2, N) the residuals (identify.refine.joint_residuals's, as rows)."""
    x, y, z = loc
    if joint_type == "R":
        return np.stack([np.sqrt(x * x + y * y) - math.hypot(local[0], local[1]), z - local[2]])
    return np.stack([x - local[0], y - local[1]])


def _jacobian_rows(
    loc: np.ndarray, local: np.ndarray, joint_type: str
) -> tuple[np.ndarray, np.ndarray]:
    """Per residual component, its derivatives (9, N) with respect to the local twist of
    F_j and to v_j, one column per sample (identify.refine's _chunk_normal's rows)."""
    x, y, z = loc
    n = len(x)
    g1, g2 = np.zeros((9, n)), np.zeros((9, n))
    if joint_type == "R":
        rr = np.sqrt(x * x + y * y)
        inv = 1.0 / np.where(rr > 0, rr, 1e-300)
        c, s = x * inv, y * inv
        rho = math.hypot(local[0], local[1])
        # r1 row: [-c, -s, 0, s z, -c z, 0, -vx/rho, -vy/rho, 0]
        g1[0], g1[1], g1[3], g1[4] = -c, -s, s * z, -c * z
        g1[6], g1[7] = -local[0] / rho, -local[1] / rho
        # r2 row: [0, 0, -1, -y, x, 0, 0, 0, -1]
        g2[2], g2[3], g2[4], g2[8] = -1.0, -y, x, -1.0
    else:
        # r1 row: [-1, 0, 0, 0, -z, y, -1, 0, 0]; r2 row: [0, -1, 0, z, 0, -x, 0, -1, 0]
        g1[0], g1[4], g1[5], g1[6] = -1.0, -z, y, -1.0
        g2[1], g2[3], g2[5], g2[7] = -1.0, z, -x, -1.0
    return g1, g2


def ar1_weighted_gram(columns: np.ndarray, rho: float) -> np.ndarray:
    """``sum_kl rho^|k-l| a_k a_l^T`` of the columns ``a_k`` of (m, N), exactly, with
    B multiply-adds per sample and row for the filter.

    With ``f_k = sum_{l<=k} rho^(k-l) a_l`` (a first-order recursive filter) and
    ``P = sum_k a_k f_k^T``, the sum is ``P + P^T - sum_k a_k a_k^T``. The filter runs
    by blocks of FILTER_BLOCK samples: a triangular Toeplitz product inside, the last
    value carried.
    """
    a = np.asarray(columns, float)
    gram = a @ a.T
    n = a.shape[1]
    if rho <= 0 or n < 2:
        return gram
    lags = np.arange(FILTER_BLOCK)
    # toeplitz_t[l, k] = rho^(k - l) for k >= l: (m, B) @ it filters a block of columns.
    toeplitz_t = np.triu(rho ** np.maximum(lags[None, :] - lags[:, None], 0))
    powers = rho ** (lags + 1)
    carried = np.zeros(a.shape[0])
    p = np.zeros((a.shape[0], a.shape[0]))
    for start in range(0, n, FILTER_BLOCK):
        block = a[:, start : start + FILTER_BLOCK]
        m = block.shape[1]
        filtered = block @ toeplitz_t[:m, :m] + np.outer(carried, powers[:m])
        p += block @ filtered.T
        carried = filtered[:, -1]
    return p + p.T - gram


def series_ar1(series: np.ndarray) -> tuple[float, float, float]:
    """One residual component along the recording order: its lag-1, its correlation
    time (samples; measured only where the lag-1 is significant, else 1) and the AR(1)
    lag-1 the covariance uses (see :attr:`JointNoise.rho`; 0 when not significant)."""
    n = len(series)
    lag = lag1_autocorrelation(series)
    if _significant(lag, n) <= 0:
        return lag, 1.0, 0.0
    tau = correlation_time(series)
    return lag, tau, min(max(lag, equivalent_lag1(tau)), MAX_LAG1)


def measure_noise(solution: Solution, problem: Problem) -> tuple[JointNoise, ...]:
    """Per joint the residuals' scales, lag-1 and correlation times (one light pass).

    The scales carry the noise estimate's degrees-of-freedom correction, so that white
    noise gives ``M = sigma^2 H`` in :func:`sandwich_sums`. The correlation time (an FFT
    of the sweep) is measured only where the lag-1 is significant.
    """
    layout: Layout = solution.layout
    m_total = 2 * problem.samples
    dof = m_total / max(m_total - int(layout.free.sum()), 1)
    out = []
    # In this thread: on a thread pool, as the normal equations' passes run, it measured
    # slower (7 x 200k: 40 ms against 28 ms median, interleaved): too light a pass for
    # two threads to gain on what they share.
    for j, (pts, jt, terms) in enumerate(
        zip(
            problem.points,
            problem.joint_types,
            poses_and_locals(solution.state, layout, problem.joint_types),
            strict=True,
        )
    ):
        res = _residual_rows(_local_columns(terms.pose, pts), terms.local, jt)
        n = len(pts)
        lag, taus, rho = zip(*(series_ar1(r) for r in res), strict=True)
        scale = tuple(math.sqrt(float(r @ r) / max(n, 1) * dof) for r in res)
        worst = int(np.argmax(rho))
        factor = ar1_factor(rho[worst], n)
        out.append(
            JointNoise(
                joint=j + 1,
                samples=n,
                scale=(scale[0], scale[1]),
                lag1=(lag[0], lag[1]),
                correlation_time=(taus[0], taus[1]),
                rho=(rho[0], rho[1]),
                effective_samples=max(n / factor**2, 1.0),
                std_factor=factor,
            )
        )
    return tuple(out)


def sandwich_sums(
    solution: Solution, problem: Problem, joints: tuple[JointNoise, ...]
) -> tuple[np.ndarray, np.ndarray]:
    """``M = J^T Sigma J`` under the measured model and Gauss-Newton's ``J^T J``, both
    (P, P): one pass over the samples, each joint's rows filtered by its AR(1)."""
    layout = solution.layout
    meat = np.zeros((layout.size, layout.size))
    gn = np.zeros_like(meat)
    for j, (pts, jt) in enumerate(zip(problem.points, problem.joint_types, strict=True)):
        terms = joint_terms(solution.state, layout, j, jt)
        g1, g2 = _jacobian_rows(_local_columns(terms.pose, pts), terms.local, jt)
        jn = joints[j]
        m9 = jn.scale[0] ** 2 * ar1_weighted_gram(g1, jn.rho[0])
        m9 += jn.scale[1] ** 2 * ar1_weighted_gram(g2, jn.rho[1])
        meat += terms.jac.T @ m9 @ terms.jac
        gn += terms.jac.T @ (g1 @ g1.T + g2 @ g2.T) @ terms.jac
    return meat, gn


def block_jackknife(
    solution: Solution, problem: Problem, gauss_newton_inverse: np.ndarray
) -> tuple[np.ndarray, int] | None:
    """The block jackknife's ``M`` (P, P), as :func:`sandwich_sums`' (for
    :func:`sandwich_covariance`), and the number of runs it was summed over; None when
    no sweep is long enough to cut (see MIN_JACKKNIFE_SAMPLES).

    The cluster-robust CR2 form (Bell and McCaffrey 2002), with each sweep's runs
    (:func:`run_edges`) as the clusters: ``M = sum_b s_b s_b^T`` with the run's score
    ``s_b = A_b^T (I - P_bb)^(-1/2) r_b``, where ``A_b`` are the run's rows of the
    Jacobian and ``P_bb = A_b H^-1 A_b^T`` its leverage under the Gauss-Newton ``H``
    (that of the fit, the held pose's prior included). The leverage puts back what the
    fit absorbed of the run's error: CR2's ``H^-1 M H^-1`` is unbiased on independent
    noise, where the plain sum of scores (CR1) is short by the leverage and the
    delete-one-run jackknife (CR3, ``(1 - P_bb)^-1``) long by it (1.5x at 8 runs of
    200 samples). A run's rows go through its joint's 9 local derivatives ``G``, so
    ``A_b = G^T J`` with the chain's (9, F) Jacobian ``J``, and everything is a (9, 9)
    matrix: with ``G G^T = W S^2 W^T`` and ``C = S W^T J``,
    ``s_b = C^T (I - C H^-1 C^T)^(-1/2) S^-1 W^T G r_b``. A standstill's run takes the
    power -1 instead of -1/2 (CR3): its samples are one reading, one error, and the
    leverage's complement is what the fit left of that error.

    Args:
        solution: The refined problem.
        problem: Its data.
        gauss_newton_inverse: (F, F) the inverse of the fit's Gauss-Newton ``H`` over
            the free parameters (not one a profile likelihood widened: the leverage is
            the fit's own).
    """
    layout = solution.layout
    free = np.flatnonzero(layout.free)
    scores = []
    for j, (pts, jt) in enumerate(zip(problem.points, problem.joint_types, strict=True)):
        n = len(pts)
        if n < JACKKNIFE_BLOCKS * MIN_JACKKNIFE_SAMPLES:
            continue
        terms = joint_terms(solution.state, layout, j, jt)
        loc = _local_columns(terms.pose, pts)
        g1, g2 = _jacobian_rows(loc, terms.local, jt)
        r1, r2 = _residual_rows(loc, terms.local, jt)
        jac = terms.jac[:, free]
        still = standstills(pts)
        for lo, hi in itertools.pairwise(run_edges(pts, JACKKNIFE_BLOCKS, still)):
            # A standstill is one reading, one error: its residual is that error less
            # what the fit absorbed of it, all of it at once, so it is divided by the
            # leverage's complement itself (CR3, the deleted run's own prediction
            # error), not its square root (CR2, for errors that vary along the run).
            power = 1.0 if (int(lo), int(hi)) in still else 0.5
            a1, a2 = g1[:, lo:hi], g2[:, lo:hi]
            vals, w = np.linalg.eigh(a1 @ a1.T + a2 @ a2.T)
            keep = vals > JACKKNIFE_RCOND * max(float(vals[-1]), 1e-300)
            sv, w = np.sqrt(vals[keep]), w[:, keep]
            c = sv[:, None] * (w.T @ jac)
            lev_vals, lev_vecs = np.linalg.eigh(c @ gauss_newton_inverse @ c.T)
            lev_vals = np.clip(lev_vals, 0.0, MAX_LEVERAGE)
            root = (lev_vecs / (1.0 - lev_vals) ** power) @ lev_vecs.T
            u_r = (w.T @ (a1 @ r1[lo:hi] + a2 @ r2[lo:hi])) / sv
            scores.append(c.T @ (root @ u_r))
    if not scores:
        return None
    s = np.asarray(scores)
    meat = np.zeros((layout.size, layout.size))
    meat[np.ix_(free, free)] = s.T @ s
    return meat, len(scores)


def _new_readings(points: np.ndarray) -> np.ndarray:
    """Indices of the samples that differ from the one before them (sample 0 excluded)."""
    return np.flatnonzero(np.any(points[1:] != points[:-1], axis=1)) + 1


def standstills(points: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of each run of at least MIN_STANDSTILL samples that repeat one
    reading exactly: a stopped controller reporting the same position."""
    bounds = np.concatenate(([0], _new_readings(points), [len(points)]))
    return [(int(a), int(b)) for a, b in itertools.pairwise(bounds) if b - a >= MIN_STANDSTILL]


def run_edges(
    points: np.ndarray, runs: int, still: list[tuple[int, int]] | None = None
) -> np.ndarray:
    """Edges (0 .. N) of about ``runs`` contiguous runs of a sweep of about equal
    length, each moved past any samples that repeat the one before it exactly (a
    stopped controller's repeated reading is one observation: a boundary through it
    would split one error into two runs the jackknife takes as unrelated), and every
    standstill (``still``, default :func:`standstills` of the points) a run of its own.
    Edges that meet are merged."""
    n = len(points)
    edges = (np.arange(runs + 1) * n) // runs
    # starts[k]: the first sample of each new value (and n); an edge moves to the next.
    starts = np.append(_new_readings(points), n)
    inner = starts[np.searchsorted(starts, edges[1:-1])]
    bounds = [e for run in (standstills(points) if still is None else still) for e in run]
    return np.unique(np.concatenate(([0], inner, bounds, [n]))).astype(int)


JACKKNIFE_RCOND = 1e-12
"""Eigenvalues of a run's local (9, 9) Gram matrix below this fraction of its largest
are directions the run's samples do not move (an axial residual's row on a flat arc):
left out, as they carry no score."""

MAX_LEVERAGE = 0.99
"""A run's leverage eigenvalues are capped here: at 1 the run alone determines a
direction, its residual there is 0 and ``(1 - P)^(-1/2)`` would divide by zero (the
run then adds nothing along it); the cap scales a residual by at most 10 (100 in
variance). Under the fit's own ``H`` the leverage is at most 1; the paper's
recordings reach ~0.65."""


def loewner_upper_bound(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A covariance at least as large as both ``a`` and ``b`` in every direction (in the
    Loewner order; a minimal such bound, there being no least one): ``a + (b - a)_+``,
    the positive part taken in ``a``'s Jacobi scaling (so that lengths and angles
    weigh alike). It equals ``a`` where ``a`` bounds ``b``."""
    d = np.sqrt(np.maximum(np.diag(a), 1e-300))
    diff = (b - a) / d[:, None] / d[None, :]
    vals, vecs = np.linalg.eigh(0.5 * (diff + diff.T))
    pos = (vecs * np.maximum(vals, 0.0)) @ vecs.T
    out = a + pos * d[:, None] * d[None, :]
    return 0.5 * (out + out.T)


def needs_correlated_model(joints: tuple[JointNoise, ...]) -> bool:
    """Whether the residuals contradict the white model: a significant correlation on
    some joint, or sweeps whose noise levels differ by more than SCALE_SPREAD_WARN."""
    scales = [max(jn.scale) for jn in joints if max(jn.scale) > 0]
    spread = len(scales) > 1 and max(scales) > SCALE_SPREAD_WARN * min(scales)
    return spread or any(r > 0 for jn in joints for r in jn.rho)


def sandwich_covariance(
    white: np.ndarray,
    h_inverse: np.ndarray,
    sums: tuple[np.ndarray, np.ndarray],
    layout: Layout,
    sigma: float,
) -> np.ndarray:
    """The covariance of the free parameters under the measured noise model.

    ``white + H^-1 (M - sigma^2 J^T J) H^-1``: the white covariance (with whatever the
    second-order treatment put along weak directions) plus the excess the measured
    correlation and per-joint scales add. White noise gives ``M = sigma^2 J^T J``: the
    white covariance unchanged.

    Args:
        white: (F, F) ``sigma^2 H^-1``.
        h_inverse: (F, F) ``H^-1`` (the same H).
        sums: :func:`sandwich_sums`' ``M`` and ``J^T J``.
        layout: The free parameters.
        sigma: The white noise level of ``white``.
    """
    free = np.flatnonzero(layout.free)
    meat, gauss_newton = sums
    excess = (meat - sigma**2 * gauss_newton)[np.ix_(free, free)]
    cov = white + h_inverse @ excess @ h_inverse
    return 0.5 * (cov + cov.T)


def noise_warnings(joints: tuple[JointNoise, ...]) -> list[str]:
    """The residuals' contradictions of white noise, in words with the figure."""
    out = []
    for jn in joints:
        if jn.std_factor > WARN_FACTOR:
            worst = int(np.argmax(jn.rho))
            out.append(
                f"residuals along joint {jn.joint} are correlated, lag-1 {jn.lag1[worst]:.2f}, "
                f"correlation time {jn.correlation_time[worst]:.0f} samples (effective "
                f"samples {jn.effective_samples:.0f} of {jn.samples}): the "
                f"white-noise std would understate the uncertainty about {jn.std_factor:.1f}x"
            )
    scales = [max(jn.scale) for jn in joints if max(jn.scale) > 0]
    if len(scales) > 1 and max(scales) > SCALE_SPREAD_WARN * min(scales):
        lo = min(joints, key=lambda jn: max(jn.scale))
        hi = max(joints, key=lambda jn: max(jn.scale))
        out.append(
            f"noise differs between sweeps: {max(hi.scale) * 1e3:.4f} mm along joint "
            f"{hi.joint}, {max(lo.scale) * 1e3:.4f} mm along joint {lo.joint} (per-joint "
            "scales used)"
        )
    return out


def describe(model: NoiseModel) -> str:
    """One line: the noise model the uncertainty assumes."""
    if model.kind == "white":
        return "uncertainty assumes independent white noise, one level for every sample"
    text = (
        "uncertainty assumes per-joint noise correlated along each sweep (AR(1), scale and "
        "lag-1 measured on the residuals"
    )
    if model.jackknife_runs:
        text += f"; at least a block jackknife's, over {model.jackknife_runs} runs of the sweeps"
    return text + ")"


__all__ = [
    "JACKKNIFE_BLOCKS",
    "LAG1_SIGNIFICANCE",
    "WARN_FACTOR",
    "JointNoise",
    "NoiseKind",
    "NoiseModel",
    "ar1_factor",
    "ar1_weighted_gram",
    "block_jackknife",
    "describe",
    "lag1_autocorrelation",
    "loewner_upper_bound",
    "measure_noise",
    "needs_correlated_model",
    "noise_warnings",
    "run_edges",
    "sandwich_covariance",
    "sandwich_sums",
    "series_ar1",
    "standstills",
]
