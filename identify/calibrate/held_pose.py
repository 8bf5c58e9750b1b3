"""A held pose per sweep: the held joints' offsets as a random effect, and its size.

The refinement's model holds every joint but the moving one exactly at the recording
pose in every sweep. A controller does not bring them back exactly: each sweep's held
joints sit a few millidegrees off, differently in each sweep (the paper's KUKA: up to
0.017 deg; ``tests/benchmarks/bench_held_pose.py``). One held pose for every sweep then
makes the sweeps' disagreement the chain's to absorb, and it is absorbed where a circle
is small (the KUKA's row 6, at joint 7's 5 mm circle: a -0.66 mm, theta 0.33 deg).

Model: sweep j's held joint k is at its recording value plus an offset ``u_jk``
(rotation about axis k for R, slide along it for P), ``u_jk ~ N(0, tau^2)`` independent
(for P the std is ``tau x reach``, the displacement a turn of tau makes at the
recording's size). The offsets are extra parameters of the solver (their Jacobian
columns are their joint's theta or d column on that sweep's samples), with the prior as
penalty rows ``sigma u / tau``; the DH rows' covariance is the DH block of the inverse
of the whole normal matrix, prior included: the offsets marginalised.

tau is estimated by restricted maximum likelihood (REML: the likelihood with the
offsets and the chain's parameters integrated out, sigma profiled), on the model
linearised at the one-pose optimum, over a grid of tau (TAU_GRID): every grid point is
one small dense factorisation of the normal matrix already summed (the samples are
passed once). The random effect is adopted only when it beats one held pose (tau = 0)
by a likelihood ratio test at HELD_POSE_SIGNIFICANCE: on simulated white noise with
exact held joints tau = 0 is kept and the refinement is exactly the one-pose one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dhscope.identify.calibrate.solver import (
    ChainState,
    Layout,
    Problem,
    Solution,
    normal_equations,
    problem_reach,
)

TAU_GRID = np.radians(np.geomspace(1e-4, 1.0, 61))
"""The prior std tau's grid (rad): 0.1 mdeg (under a 5-digit controller's printed
precision at the arm's size) to 1 deg (an arm that does not hold its pose at all),
15 points per decade: REML's curve is smooth in log tau, so the grid's step (17 %)
moves tau less than its own uncertainty on a few hundred samples per sweep."""

HELD_POSE_SAMPLES_PER_JOINT = 5_000
"""The test and tau's estimate run on at most this many evenly strided samples per
joint (one pass of the normal equations): a fixed cost whatever the recording's length.
The statistic grows with the samples; a pose error worth fitting shows far above the
critical value on this many (the KUKA's 80-145 per sweep give 3719)."""

HELD_POSE_MIN_NOISE = 1e-9
"""One held pose is kept without a test when the one-pose fit's noise estimate is under
this (m, a nanometre: below any tracker, far above the ~1e-16 m rounding of a noise-free
simulation, such as a plan's): the test's statistic does not depend on the residuals'
scale, and on rounding it would find a 'pose per sweep' in the last digits."""

HELD_POSE_SIGNIFICANCE = 0.001
"""The held pose per sweep is adopted when one held pose (tau = 0) is this unlikely to
give the restricted likelihood gain measured: white recordings with exact held joints
keep one held pose, and so today's refinement exactly, all but once in a thousand."""

HELD_POSE_LR_CRITICAL = 9.55
"""Twice the restricted log-likelihood gain over tau = 0 that adopts the held pose per
sweep. tau = 0 lies on the boundary, where the statistic is a 50:50 mixture of
chi-square with 0 and 1 degree of freedom: P(> 9.55) = P(chi2_1 > 9.55) / 2 = 0.001
(HELD_POSE_SIGNIFICANCE)."""


@dataclass(frozen=True)
class HeldPose:
    """What the data say of the held joints' pose per sweep."""

    tau: float
    """The offsets' prior std (rad; for prismatic joints x reach in m), REML estimate on
    the grid; 0 when one held pose is kept."""
    tau_best: float
    """The grid's REML optimum, adopted or not (rad)."""
    statistic: float
    """Twice the restricted log-likelihood gain of tau_best over tau = 0."""
    adopted: bool
    """The statistic exceeds HELD_POSE_LR_CRITICAL: the refinement fits the offsets."""
    offsets_rms: float = 0.0
    """RMS of the fitted revolute offsets (rad), 0 when not adopted."""
    offsets_max: float = 0.0
    """Largest |revolute offset| (rad)."""

    def note(self) -> str:
        """One line for the report."""
        if not self.adopted:
            return (
                "held pose: one for every sweep (a pose per sweep would not fit better: "
                f"restricted likelihood ratio {self.statistic:.1f}, needs "
                f"{HELD_POSE_LR_CRITICAL:.2f})"
            )
        return (
            f"held pose per sweep: tau = {math.degrees(self.tau) * 1e3:.1f} mdeg, estimated "
            "from the sweeps' disagreement (REML, likelihood ratio "
            f"{self.statistic:.0f} against one held pose); offsets RMS "
            f"{math.degrees(self.offsets_rms) * 1e3:.1f} mdeg, max "
            f"{math.degrees(self.offsets_max) * 1e3:.1f} mdeg, marginalised in the std"
        )


def with_held_pose(layout: Layout, joint_types: str, weight: np.ndarray | None) -> Layout:
    """The layout extended by a held pose per sweep (n x n offsets, the moving joint's
    own held) with prior weights ``weight`` (see :attr:`Layout.pose_weight`)."""
    n = layout.n
    own = np.eye(n, dtype=bool).ravel()
    held = np.concatenate([layout.held[: layout.pose_start], own])
    return replace(layout, held=held, pose_types=joint_types, pose_weight=weight)


def prior_shape(joint_types: str, reach: float) -> np.ndarray:
    """(n x n,) the prior's weight per unit of lambda = sigma^2 / tau^2: 1 (R), 1 / reach^2
    (P, whose std is tau x reach)."""
    per = np.array([1.0 if t == "R" else 1.0 / reach**2 for t in joint_types])
    return np.tile(per, len(joint_types))


EIGEN_FLOOR = 1e-14
"""Eigenvalues of the Jacobi-scaled chain block are floored at this fraction of the
largest (its pseudo-inverse leaves them out): a direction the data do not see (a
gauge-like null, a direction seen only at second order) then adds the same constant to
every grid point and to tau = 0, where it cancels, instead of failing a factorisation."""


def _pinv(m: np.ndarray) -> np.ndarray:
    """Pseudo-inverse of a symmetric positive semi-definite matrix (Jacobi-scaled,
    eigenvalues under EIGEN_FLOOR left out: a plain inverse, by Cholesky, takes a barely
    determined direction's share of the gradient at face value and moves tau with it)."""
    d = np.sqrt(np.maximum(np.diag(m), 1e-300))
    vals, vecs = np.linalg.eigh(m / d[:, None] / d[None, :])
    seen = vals > EIGEN_FLOOR * max(float(vals[-1]), 1e-300)
    v = vecs[:, seen] / d[:, None]
    return (v / vals[seen]) @ v.T


def estimate_held_pose(solution: Solution, problem: Problem) -> tuple[HeldPose, float, float]:
    """REML for tau at the one-pose optimum ``solution`` (see the module docstring).

    Returns the estimate, the noise sigma^2's REML estimate there (m^2) and the prior's
    weight ratio lambda = sigma^2 / tau^2 at tau_best.

    For the model linearised at the optimum, r = r0 + J_c x + J_u u with the chain's
    parameters x (flat prior) and the offsets u ~ N(0, tau^2 D^-1), integrating x and u
    and profiling sigma gives, up to a constant,
    ``-2 log L(lambda) = (m - p) log Q + log det(N + lambda D) - log det(lambda D)``,
    ``N = J^T J``, ``Q = r0^T r0 - g^T (N + lambda D)^-1 g``, ``g = J^T r0``,
    m residuals, p chain parameters; sigma^2 = Q / (m - p), tau^2 = sigma^2 / lambda.
    With the chain's block A eliminated once and the offsets' Schur complement
    ``S = D^-1/2 (C - B^T A^-1 B) D^-1/2 = V diag(s) V^T`` factored once, every grid
    point is a sum over its eigenvalues: twice the gain over tau = 0 (lambda -> inf) is
    ``(m - p) log(Q_inf / Q) - sum log(1 + s_i / lambda)``, with
    ``Q = Q_inf - sum w_i^2 / (s_i + lambda)``, ``w = V^T D^-1/2 (g_u - B^T A^-1 g_c)``.
    """
    jt = problem.joint_types
    sub = problem.strided(HELD_POSE_SAMPLES_PER_JOINT)
    reach = problem_reach(problem)
    layout = with_held_pose(solution.layout, jt, None)
    n = layout.n
    state = replace(solution.state, offsets=np.zeros((n, n)))
    normal = normal_equations(state, layout, sub)
    free = np.flatnonzero(layout.free)
    pose = free >= layout.pose_start
    chain = ~pose
    h = normal.h[np.ix_(free, free)]
    g = normal.g[free]
    if sub.samples == problem.samples:
        # The chain's own block as the solver left it: with the exact curvature along
        # directions the recording pose shows only at second order.
        fc = free[chain]
        h[np.ix_(chain, chain)] = solution.normal.h[np.ix_(fc, fc)]
    root = np.sqrt(prior_shape(jt, reach)[free[pose] - layout.pose_start])
    a_inv = _pinv(h[np.ix_(chain, chain)])
    b = h[np.ix_(chain, pose)]
    g_c, g_u = g[chain], g[pose]
    schur = (h[np.ix_(pose, pose)] - b.T @ a_inv @ b) / root[:, None] / root[None, :]
    s_vals, s_vecs = np.linalg.eigh(0.5 * (schur + schur.T))
    s_vals = np.maximum(s_vals, 0.0)
    w2 = (s_vecs.T @ ((g_u - b.T @ a_inv @ g_c) / root)) ** 2
    m_res = 2 * sub.samples
    dof = max(m_res - int(chain.sum()), 1)
    q_inf = normal.ssr - float(g_c @ a_inv @ g_c)
    sigma2_0 = q_inf / dof
    if sigma2_0 < HELD_POSE_MIN_NOISE**2:
        return HeldPose(0.0, 0.0, 0.0, False), sigma2_0, math.inf
    best = (0.0, math.inf, sigma2_0)  # (statistic, lambda, sigma^2)
    for tau in TAU_GRID:
        lam = sigma2_0 / tau**2
        qv = q_inf - float((w2 / (s_vals + lam)).sum())
        if qv <= 0:  # the linearised fit past the data's own sum: no likelihood there
            continue
        stat = dof * math.log(q_inf / qv) - float(np.log1p(s_vals / lam).sum())
        if stat > best[0]:
            best = (stat, lam, qv / dof)
    stat, lam, sigma2 = best
    tau_best = math.sqrt(max(sigma2, 0.0) / lam) if math.isfinite(lam) else 0.0
    adopted = stat > HELD_POSE_LR_CRITICAL
    return (
        HeldPose(tau_best if adopted else 0.0, tau_best, stat, adopted),
        sigma2,
        lam,
    )


def fitted_offsets(state: ChainState, joint_types: str) -> tuple[float, float]:
    """RMS and largest |offset| (rad) of the revolute held joints' fitted offsets."""
    if state.offsets is None:
        return 0.0, 0.0
    n = len(joint_types)
    mask = ~np.eye(n, dtype=bool) & np.array([t == "R" for t in joint_types])[None, :]
    vals = state.offsets[mask]
    if not len(vals):
        return 0.0, 0.0
    return math.sqrt(float((vals**2).mean())), float(np.abs(vals).max())


__all__ = [
    "HELD_POSE_LR_CRITICAL",
    "HELD_POSE_MIN_NOISE",
    "HELD_POSE_SAMPLES_PER_JOINT",
    "HELD_POSE_SIGNIFICANCE",
    "TAU_GRID",
    "HeldPose",
    "estimate_held_pose",
    "fitted_offsets",
    "prior_shape",
    "with_held_pose",
]
