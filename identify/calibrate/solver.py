"""Maximum-likelihood refinement of the whole chain from every sample at once.

The geometric identification fits each joint on its own; here one model explains
every sample of every sweep: sample k of joint j's recording is
``base . A_1(h_1) .. A_j(q_k) .. A_n(h_n) . t`` plus isotropic Gaussian noise, with
``h`` the recording pose, ``t`` the tracked point in frame n and ``q_k`` the unknown
value of the moving joint. Least squares on the 3D residuals is then the
maximum-likelihood estimate of the DH rows, the base and ``t``.

Variable projection: ``q_k`` has a closed-form optimum given the chain. Write the
sample as ``F_j . Rz(psi) . v_j`` (revolute: ``F_j`` the pose of frame j-1, ``v_j``
the tracked point seen from it, ``psi = theta_j + q_k``) or ``F_j . (v_j + s e_z)``
(prismatic). With ``y = F_j^-1 . sample``, the optimal ``psi`` turns ``v_j`` onto
``y``'s azimuth and leaves two residuals: radial ``|y_xy| - |v_xy|`` and axial
``y_z - v_z``; a prismatic joint's optimal ``s`` leaves ``y_xy - v_xy``. So each sample
gives 2 residuals in 3 coordinates, and at the optimum the RMS over coordinates is
``sigma * sqrt(2/3)``. The Jacobians are analytic: per sample with respect to the
local pose twist of ``F_j`` and to ``v_j`` (9 numbers), and per joint from those to
the parameters (products of 4x4 transforms with one generator inserted). The
normal equations are summed per joint through a handful of per-sample features,
so a million samples per joint cost a few passes of vector arithmetic.

Gauge (what the geometry leaves free is held where the conventions put it):
frame 0's position on axis 1 and its rotation about it; a parallel pair's alpha
(exactly 0 or 180 deg) and d; an identical pair's a, alpha, d, theta (a nearly
identical pair written as two lines: d, theta; and a after a prismatic joint); frame
n's a, alpha, theta against frame n-1 and the tracked point's component along the last
axis (its d is free); a prismatic joint's own tracked point along its axis. Whatever
else the data leave undetermined is found from the normal matrix's null space and held
too. The ``identity`` base is held whole (it is the convention's assumption).

Hayati: rows of pairs taken as parallel get ``Ry(beta)`` after ``Rx(alpha)``, with
d = 0: identify.hayati's row, Rz(theta) Tx(a) Rx(alpha) Ry(beta) (tests check the two
agree); the DH fit holds beta = 0 and alpha; the Hayati fit frees both.

Long because the chain model, its analytic Jacobians, the elimination of the joint
values and the Levenberg-Marquardt loop share private per-chunk buffers: split apart,
the hot loop would cross modules on every pass.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dhscope.identify.errors import GeometryError
from dhscope.identify.forms.dh import DHRow, DHTable, wrap_angle
from dhscope.identify.geometry.conventions import RobustLoss

ROBUST_SCALE_SIGMAS = 3.0
"""The robust losses' scale, in noise standard deviations: a Gaussian sample's
2-dof residual exceeds 3 sigma with probability exp(-4.5) = 1.1 %, so inliers keep
(almost) full weight and only real outliers are down-weighted."""

MAD_TO_SIGMA = 1.4826
"""Median absolute deviation to standard deviation for Gaussian noise."""

MAX_ITERATIONS = 100
"""Levenberg-Marquardt iterations before giving up (a good start needs 3-6; a
singular recording pose, flagged, crawls along its flat direction)."""

STEP_TOLERANCE = 1e-10
"""Converged when no parameter moves more than this (m or rad): a tenth of a
nanometre, far below any tracker's noise."""

COST_TOLERANCE = 1e-14
"""... or when the cost falls by less than this fraction of itself."""

PREDICTED_DROP_TOLERANCE = 1e-4
"""... or (linear loss) when the next step would lower the cost by less than this many
noise variances sigma^2 (estimated from the residuals): the likelihood cannot tell the
two states apart. A step d of predicted drop D = d^T H d (cost sum r^2, H = J^T J)
moves parameter i by at most sqrt(D (H^-1)_ii) = sqrt(D / sigma^2) std_i: here by at
most 1 % of its standard deviation. On a long recording this saves the last pass over
every sample, which the two tolerances above need only to see a rounding-level change."""

LIGHT_REFUSAL = 1e-9
"""A trial step whose plain sum of squares (one light pass, no Jacobian) exceeds the
current cost by more than this fraction is refused without its normal equations: the
two sums of the same squares differ by rounding only (~1e-13 of them), so every
decision is the one the normal equations' cost would make, and a refused step (an
undamped first step along a weak direction: up to ten in a row) costs a third."""

WALK_STEPS = 5
"""With ``stop_walks``: accepted steps in a row, each along the one before (cosine above
WALK_COSINE in the scaled parameters) and none lowering the cost less than the one
before (to WALK_SLACK), after which a solve stops unconverged. That is a walk down a
straight, nearly flat valley, not a convergence: on the UR3 recording's held-out folds
the tilted pairs' common normal slid 5.3 cm a step along the axes, every step lowering
the cost by the same 0.017 sigma^2, just above PREDICTED_DROP_TOLERANCE's floor, until
MAX_ITERATIONS. A caller that asks for it has a fallback (see
:func:`~identify.calibrate.refinement._tilted_solve`)."""

WALK_COSINE = 0.9999
"""Two scaled steps this aligned go the same way (the walk's were 1.0000)."""

WALK_SLACK = 1e-3
"""A drop within this fraction below the one before counts as not decreasing (the walk's
drops grew by ~0.05 % a step; a converging solve's shrink by a factor each step)."""

INITIAL_DAMPING = 1e-8
"""Levenberg-Marquardt damping to start with (on the Jacobi-scaled normal matrix):
nearly Gauss-Newton, as the geometric identification is already close."""

WEAK_FACTOR = 1.0
"""A direction is a candidate for Gauss-Newton's curvature J^T J being wrong when its
physically scaled curvature is below this many times the Cauchy-Schwarz bound on
the term Gauss-Newton drops, |sum r d2r| <= sqrt(SSR m) / reach (m residuals, second
derivatives of order 1/reach). The bound is loose: a candidate is measured."""

NEWTON_AFTER_REFUSALS = 2
"""Levenberg-Marquardt steps refused in a row before the solver measures the exact
curvature along weak directions: a healthy solve (every paper robot but the COBRA)
keeps pure Gauss-Newton, whose steps far from the optimum are the better ones; a
solve crawling along a second-order direction refuses step after step."""

NEWTON_FACTOR = 0.01
"""The solver measures the exact curvature only along candidates this far under the
bound: where Gauss-Newton's curvature is under 1 % of what the dropped term may be
(the COBRA's phase: 2e-4). A nearly parallel skew pair's common-normal position
(7e-3 .. 0.3 of it) converges by Levenberg-Marquardt as it is, and an exact curvature
that changes from step to step far from the optimum only slows it there."""

GAUSS_NEWTON_TRUST = 0.1
"""A candidate whose measured exact curvature differs from J^T J's by more than this
fraction is weak, and the exact curvature is used along it (a well-determined but
poorly conditioned direction, a wrist angle, keeps Gauss-Newton's: off by ~1 %)."""

QUADRATIC_CHECK_PER_JOINT = 2_000
"""Strided samples per joint on which a candidate's cost is checked for a quadratic
rise: the curvature scales with the samples to within ~1/2000 when evenly strided,
and three passes over 2,000 per joint are cheap next to one over a million."""

CURVATURE_STEP = 1e-7
"""Step (m, angles x reach) of the forward difference of the analytic gradient that
measures the exact curvature along a candidate direction: 0.1 micrometre, where the
cost's third-order term is ~1e-3 of its curvature on a 0.1 mm scale of determination
and rounding ~1e-8 of it."""

NULL_TOLERANCE = 1e-10
"""Eigenvalues of the scaled normal matrix below this fraction of the largest are
structural null directions (a parameter the data cannot see), held; a near-parallel
pair's d gives ~1e-5 at 0.5 deg, far above."""

SUBSAMPLE_PER_JOINT = 20_000
"""Recordings longer than this per joint are first refined on evenly strided samples
(this many per joint, already ~1/sqrt(20k) of the noise on each parameter), then the
iterations continue on every sample until converged there: the result is the full
data's optimum (the benchmark prints how far the strided one was, in std), at the
cost of 2-3 passes over all samples instead of 4-6."""

CHUNK = 16_384
"""Samples per chunk of a pass: a chunk's block of features (9 rows, 1.2 MiB) stays in
cache, where full-length rows would stream through memory at every step."""

PARALLEL_WORKERS_SAMPLES = 400_000
"""Above this many samples the joints' passes run on a thread pool (numpy releases
the GIL in them); below it, threads cost more than they save."""

TWIST = ("tx", "ty", "tz", "rx", "ry", "rz")
ROW = ("a", "alpha", "d", "theta", "beta")
N_ROW = len(ROW)

# Generators of se(3): translation x, y, z and rotation about x, y, z.
_GEN = np.zeros((6, 4, 4))
_GEN[0, 0, 3] = _GEN[1, 1, 3] = _GEN[2, 2, 3] = 1.0
_GEN[3, 2, 1], _GEN[3, 1, 2] = 1.0, -1.0
_GEN[4, 0, 2], _GEN[4, 2, 0] = 1.0, -1.0
_GEN[5, 1, 0], _GEN[5, 0, 1] = 1.0, -1.0
# Row factor k (Rz(theta), Tz(d), Tx(a), Rx(alpha), Ry(beta)): its generator, its parameter.
_ROW_FACTORS = ((5, 3), (2, 2), (0, 0), (3, 1), (4, 4))


_EYE4 = np.eye(4)
"""The 4x4 identity the small factors start from (a copy is ~5x cheaper than np.eye,
and the solver builds thousands of them per solve)."""


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    m = _EYE4.copy()
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[i, i] = m[j, j] = c
    m[i, j], m[j, i] = -s, s
    return m


def _trans(axis: int, dist: float) -> np.ndarray:
    m = _EYE4.copy()
    m[axis, 3] = dist
    return m


def row_factors(row: np.ndarray) -> list[np.ndarray]:
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta) of a row ``[a, alpha, d, theta, beta]``."""
    a, alpha, d, theta, beta = row
    return [_rot(2, theta), _trans(2, d), _trans(0, a), _rot(0, alpha), _rot(1, beta)]


def _rigid_inv(m: np.ndarray) -> np.ndarray:
    out = _EYE4.copy()
    out[:3, :3] = m[:3, :3].T
    out[:3, 3] = -m[:3, :3].T @ m[:3, 3]
    return out


def _vee(m: np.ndarray) -> np.ndarray:
    return np.array([m[0, 3], m[1, 3], m[2, 3], m[2, 1], m[0, 2], m[1, 0]])


def se3_exp(xi: np.ndarray) -> np.ndarray:
    """exp of a twist (tx, ty, tz, rx, ry, rz) as a 4x4 pose."""
    u, w = np.asarray(xi[:3], float), np.asarray(xi[3:], float)
    th = float(np.linalg.norm(w))
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        r, v = np.eye(3) + k, np.eye(3) + 0.5 * k
    else:
        a, b = math.sin(th) / th, (1 - math.cos(th)) / th**2
        r = np.eye(3) + a * k + b * k @ k
        v = np.eye(3) + b * k + (th - math.sin(th)) / th**3 * k @ k
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = r, v @ u
    return out


@dataclass(frozen=True)
class ChainState:
    """The model's parameters: the chain at the recording pose."""

    rows: np.ndarray
    """(n, 5) a, alpha, d, theta, beta at the recording pose (theta or d include home)."""
    base: np.ndarray
    """(4, 4) world pose of frame 0."""
    point: np.ndarray
    """(3,) tracked point in frame n (m)."""
    own_points: dict[int, np.ndarray] = field(default_factory=dict)
    """Per joint (0-based) whose points had a tracked offset: its own point in frame n."""
    offsets: np.ndarray | None = None
    """(n, n) the held pose per sweep: row j holds, for sweep j, each held joint k's offset
    from the recording pose (rad R, m P; the diagonal, the moving joint, unused); None:
    every sweep holds the recording pose exactly (see :mod:`identify.calibrate.held_pose`)."""


@dataclass(frozen=True)
class Layout:
    """Where each parameter sits in the parameter vector, and which are held."""

    n: int
    own: tuple[int, ...]
    """Joints (0-based) with their own tracked point."""
    held: np.ndarray
    """(P,) bool: held at its value (gauge, convention, undetermined)."""
    pose_types: str = ""
    """R/P per joint when every sweep has its own held pose (n x n offsets after the
    tracked points, each a rotation about (R) or a slide along (P) a held joint's axis);
    empty: one held pose for every sweep (no offsets)."""
    pose_weight: np.ndarray | None = None
    """(n x n,) the offsets' Gaussian prior as weights on the cost sum r^2: sigma^2 /
    prior variance (m^2 / rad^2 or 1); None or 0: no prior."""

    @property
    def size(self) -> int:
        return 6 + N_ROW * self.n + 3 + 3 * len(self.own) + self.n * len(self.pose_types)

    @property
    def pose_start(self) -> int:
        """Index of the first held-pose offset (sweep 1, joint 1)."""
        return 6 + N_ROW * self.n + 3 + 3 * len(self.own)

    def pose(self, j: int, k: int) -> int:
        """Index of sweep j's offset of held joint k (0-based)."""
        return self.pose_start + self.n * j + k

    def row(self, i: int, name: str) -> int:
        return 6 + N_ROW * i + ROW.index(name)

    @property
    def point(self) -> int:
        return 6 + N_ROW * self.n

    def own_point(self, j: int) -> int:
        return self.point + 3 + 3 * self.own.index(j)

    def names(self) -> list[str]:
        out = [f"base.{t}" for t in TWIST]
        out += [f"{p}{i + 1}" for i in range(self.n) for p in ROW]
        out += [f"point.{c}" for c in "xyz"]
        out += [f"point{j + 1}.{c}" for j in self.own for c in "xyz"]
        out += [f"pose{j + 1}.q{k + 1}" for j in range(len(self.pose_types)) for k in range(self.n)]
        return out

    @property
    def free(self) -> np.ndarray:
        return ~self.held


def apply_step(state: ChainState, layout: Layout, step: np.ndarray) -> ChainState:
    """The state moved by a full parameter step (base by a right twist)."""
    rows = state.rows + step[6 : 6 + N_ROW * layout.n].reshape(-1, N_ROW)
    base = state.base @ se3_exp(step[:6])
    point = state.point + step[layout.point : layout.point + 3]
    own = {
        j: state.own_points[j] + step[layout.own_point(j) : layout.own_point(j) + 3]
        for j in layout.own
    }
    offsets = state.offsets
    if layout.pose_types:
        before = np.zeros((layout.n, layout.n)) if offsets is None else offsets
        offsets = before + step[layout.pose_start :].reshape(layout.n, layout.n)
    return ChainState(rows, base, point, own, offsets)


def sweep_state(state: ChainState, layout: Layout, j: int) -> ChainState:
    """The chain as sweep j saw it, without offsets: each held joint at its offset from
    the recording pose (theta for R, d for P)."""
    if state.offsets is None:
        return state
    rows = state.rows.copy()
    for k, jt in enumerate(layout.pose_types):
        if k != j:
            rows[k, 3 if jt == "R" else 2] += state.offsets[j, k]
    return replace(state, rows=rows, offsets=None)


def pose_penalty(state: ChainState, layout: Layout) -> float:
    """The held-pose prior's term of the cost (m^2): sum of weight x offset^2."""
    if layout.pose_weight is None or state.offsets is None:
        return 0.0
    return float(layout.pose_weight @ state.offsets.ravel() ** 2)


# --- the chain as factors, and its derivatives ------------------------------------------


def _factors(
    state: ChainState, layout: Layout
) -> tuple[list[np.ndarray], list[list[tuple[int, int]]]]:
    """The 4x4 factors base, twist, 5 per row; and per factor its (parameter, generator)."""
    mats = [state.base, _EYE4.copy()]
    gens: list[list[tuple[int, int]]] = [[], [(m, m) for m in range(6)]]
    for i, row in enumerate(state.rows):
        for f, (g, p) in zip(row_factors(row), _ROW_FACTORS, strict=True):
            mats.append(f)
            gens.append([(layout.row(i, ROW[p]), g)])
    return mats, gens


def _split(i: int, joint_type: str) -> int:
    """Index of the factor the moving joint's value eliminates (Rz(theta) or Tz(d))."""
    return 2 + N_ROW * i + (0 if joint_type == "R" else 1)


@dataclass(frozen=True)
class JointTerms:
    """What joint j's residuals need of the chain: pose F, local point v, derivatives."""

    pose: np.ndarray
    """(4, 4) F_j."""
    local: np.ndarray
    """(3,) v_j."""
    jac: np.ndarray
    """(9, P): d(twist of F_j (6), v_j (3)) / d parameters."""


@dataclass(frozen=True)
class ChainCache:
    """What every joint's terms share at one state: the factors' prefix products,
    the suffix products applied to the tracked point, and the (factor, generator,
    parameter) of every derivative."""

    prefix: np.ndarray
    """(K, 4, 4) prod(mats[: k + 1])."""
    suffix: np.ndarray
    """(K + 1, 4) prod(mats[k:]) . t (the shared tracked point)."""
    mats: tuple[np.ndarray, ...]
    factor: np.ndarray
    """(E,) factor index of each derivative entry."""
    gen: np.ndarray
    """(E,) its generator (0-2 translations x, y, z; 3-5 rotations)."""
    param: np.ndarray
    """(E,) its parameter index."""


def chain_cache(state: ChainState, layout: Layout) -> ChainCache:
    """The shared products of a state (one pass over the factors)."""
    mats, gens = _factors(state, layout)
    prefix = np.empty((len(mats), 4, 4))
    prefix[0] = mats[0]
    for k in range(1, len(mats)):
        prefix[k] = prefix[k - 1] @ mats[k]
    suffix = _suffix(mats, state.point)
    entries = [(k, g, p) for k, gs in enumerate(gens) for p, g in gs]
    factor, gen, param = (np.array(col, dtype=int) for col in zip(*entries, strict=True))
    return ChainCache(prefix, suffix, tuple(mats), factor, gen, param)


def poses_and_locals(state: ChainState, layout: Layout, joint_types: str) -> list[JointTerms]:
    """Every joint's F_j and v_j without their derivatives (what a cost needs): the
    factors' prefix and suffix products only, a fraction of :func:`chain_cache` and
    :func:`joint_terms` (which the checks and profiles along a direction call by the
    hundred on a few thousand samples, where that overhead is the cost)."""
    if layout.pose_types and state.offsets is not None:
        return [
            _pose_and_local(sweep_state(state, layout, j), layout, j, jt)
            for j, jt in enumerate(joint_types)
        ]
    mats, _ = _factors(state, layout)
    prefix = [mats[0]]
    for m in mats[1:]:
        prefix.append(prefix[-1] @ m)
    shared = _suffix(mats, state.point)
    empty = np.zeros((9, 0))
    out = []
    for j, jt in enumerate(joint_types):
        s = _split(j, jt)
        suffix = shared if j not in state.own_points else _suffix(mats, state.own_points[j])
        out.append(JointTerms(prefix[s - 1], suffix[s + 1][:3].copy(), empty))
    return out


def _pose_and_local(state: ChainState, layout: Layout, j: int, joint_type: str) -> JointTerms:
    """One joint's F_j and v_j (no derivatives): a sweep's own chain under a held pose
    per sweep, the products before and after its split only."""
    mats, _ = _factors(state, layout)
    s = _split(j, joint_type)
    pose = mats[0]
    for m in mats[1:s]:
        pose = pose @ m
    v = np.append(state.own_points.get(j, state.point), 1.0)
    for m in reversed(mats[s + 1 :]):
        v = m @ v
    return JointTerms(pose, v[:3].copy(), np.zeros((9, 0)))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (E, 3) arrays: np.cross's axis handling costs ~20 us a
    call, and the solver's small problems call it by the thousand."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _suffix(mats: Sequence[np.ndarray], point: np.ndarray) -> np.ndarray:
    out = np.empty((len(mats) + 1, 4))
    v = out[-1] = np.append(point, 1.0)
    for k in range(len(mats) - 1, -1, -1):
        v = out[k] = mats[k] @ v  # the same products, without a view of out per step
    return out


def joint_terms(
    state: ChainState,
    layout: Layout,
    j: int,
    joint_type: str,
    cache: ChainCache | None = None,
) -> JointTerms:
    """F_j, v_j and their analytic derivatives with respect to every parameter.

    A derivative before the split is the adjoint of ``X = F_j^-1 prefix[k]`` applied
    to the factor's generator (translation e_i: (R e_i, 0); rotation: (t x R e_i, R e_i));
    one after it is ``prefix[s]^-1 prefix[k] . (G suffix[k+1])``. All entries at once.
    """
    if not layout.pose_types:
        return _joint_terms(state, layout, j, joint_type, cache)
    # Sweep j's own chain (its held joints' offsets in the rows); an offset's column is
    # its joint's theta (R) or d (P) column, on this sweep's samples only.
    same = state.offsets is None or not state.offsets[j].any()  # the shared chain's cache
    terms = _joint_terms(
        sweep_state(state, layout, j), layout, j, joint_type, cache if same else None
    )
    jac = terms.jac
    for k, jt in enumerate(layout.pose_types):
        if k != j:
            jac[:, layout.pose(j, k)] = jac[:, layout.row(k, "theta" if jt == "R" else "d")]
    return terms


def _joint_terms(
    state: ChainState,
    layout: Layout,
    j: int,
    joint_type: str,
    cache: ChainCache | None,
) -> JointTerms:
    """:func:`joint_terms` of one chain (no held-pose offsets)."""
    c = chain_cache(state, layout) if cache is None else cache
    s = _split(j, joint_type)
    suffix = c.suffix if j not in state.own_points else _suffix(c.mats, state.own_points[j])
    pose = c.prefix[s - 1]
    pose_inv = _rigid_inv(pose)
    split_inv = _rigid_inv(c.prefix[s])
    jac = np.zeros((9, layout.size))
    axis = c.gen % 3
    rot = c.gen >= 3
    before = c.factor < s
    if before.any():
        x = pose_inv @ c.prefix[c.factor[before]]
        r, t = x[:, :3, :3], x[:, :3, 3]
        col = r[np.arange(len(r)), :, axis[before]]
        rb = rot[before][:, None]
        jac[:3, c.param[before]] = np.where(rb, _cross(t, col), col).T
        jac[3:6, c.param[before]] = np.where(rb, col, 0.0).T
    after = c.factor > s
    if after.any():
        left = (split_inv @ c.prefix[c.factor[after]])[:, :3, :3]
        tail = suffix[c.factor[after] + 1, :3]
        unit = np.eye(3)[axis[after]]
        g = np.where(rot[after][:, None], _cross(unit, tail), unit)
        jac[6:, c.param[after]] = np.einsum("eij,ej->ie", left, g)
    rot_n = (split_inv @ c.prefix[-1])[:3, :3]
    col0 = layout.own_point(j) if j in layout.own else layout.point
    jac[6:, col0 : col0 + 3] = rot_n
    local = suffix[s + 1][:3].copy()
    return JointTerms(pose, local, jac)


# --- residuals and normal equations -------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    """The data: points per joint (m, base frame) and the joint types."""

    points: tuple[np.ndarray, ...]
    """(N_j, 3) per joint."""
    joint_types: str

    @property
    def samples(self) -> int:
        return sum(len(p) for p in self.points)

    def strided(self, per_joint: int) -> Problem:
        """Every k-th sample of each joint, at most ``per_joint`` of them (views)."""
        return Problem(
            tuple(p[:: max(1, -(-len(p) // per_joint))] for p in self.points), self.joint_types
        )


def joint_residuals(terms: JointTerms, points: np.ndarray, joint_type: str) -> np.ndarray:
    """(N, 2) residuals of one joint's samples once each joint value is optimal."""
    f = terms.pose
    y = (points - f[:3, 3]) @ f[:3, :3]
    v = terms.local
    if joint_type == "R":
        return np.column_stack(
            [np.sqrt(y[:, 0] ** 2 + y[:, 1] ** 2) - math.hypot(v[0], v[1]), y[:, 2] - v[2]]
        )
    return y[:, :2] - v[:2]


def joint_values(terms: JointTerms, points: np.ndarray, joint_type: str) -> np.ndarray:
    """The eliminated joint value of every sample: psi - theta (R) or s - d (P), at the
    recording pose's frame convention (the row's own theta or d added back by the caller)."""
    f = terms.pose
    y = (points - f[:3, 3]) @ f[:3, :3]
    v = terms.local
    if joint_type == "R":
        return np.arctan2(y[:, 1], y[:, 0]) - math.atan2(v[1], v[0])
    return y[:, 2] - v[2]


def robust_weights(sq: np.ndarray, loss: RobustLoss, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-sample IRLS weight rho'(z) and cost scale^2 rho(z), z = |r|^2 / scale^2."""
    if loss == "linear":
        return np.ones_like(sq), sq
    z = sq / scale**2
    if loss == "soft_l1":
        t = np.sqrt(1.0 + z)
        return 1.0 / t, scale**2 * 2.0 * (t - 1.0)
    t = np.sqrt(np.maximum(z, 1.0))
    return np.where(z <= 1.0, 1.0, 1.0 / t), scale**2 * np.where(z <= 1.0, z, 2.0 * t - 1.0)


def _local_rows(terms: JointTerms, chunk: np.ndarray, out: np.ndarray) -> np.ndarray:
    """A chunk of samples ((m, 3), base frame) in the joint's local frame, F_j^-1 . p,
    written into ``out`` ((3, m), contiguous rows): one small matrix product reads the
    (m, 3) rows as they are (no transposed copy), and the rows it writes are what numpy
    is fast on (on (m, 3) rows it runs an inner loop of length 3)."""
    f = terms.pose
    rot_t = f[:3, :3].T
    np.matmul(rot_t, chunk.T, out=out)
    out -= (rot_t @ f[:3, 3])[:, None]
    return out


# A chunk's block (see _chunk_block): its rows, which rows are the features f1 and f2
# (in the order of _feature_maps' e1 and e2), and which are the residuals r1 and r2.
_R_ROWS, _R_F1, _R_F2, _R_RES = 9, [0, 1, 2, 3, 4], [4, 6, 5], (8, 7)
"""Revolute: c, s, s z, c z, 1, x, y, r2 = z - v_z, r1 = |(x, y)| - rho."""
_P_ROWS, _P_F1, _P_F2, _P_RES = 6, [0, 3, 2], [0, 3, 1], (4, 5)
"""Prismatic: 1, x, y, z, r1 = x - v_x, r2 = y - v_y."""


def _feature_maps(terms: JointTerms, joint_type: str) -> tuple[np.ndarray, np.ndarray]:
    """The constant matrices e1, e2 that map a sample's features f1, f2 to its rows of
    G = dr/d(twist of F_j, v_j): dr1/d. = f1 . e1, dr2/d. = f2 . e2."""
    v = terms.local
    if joint_type == "R":
        rho = math.hypot(v[0], v[1])
        if rho <= 0:
            raise GeometryError("the tracked point lies on a revolute axis: refinement undefined")
        # f1 = (c, s, s z, c z, 1); r1 row: [-c, -s, 0, s z, -c z, 0, -vx/rho, -vy/rho, 0]
        e1 = np.zeros((5, 9))
        e1[0, 0], e1[1, 1], e1[2, 3], e1[3, 4] = -1, -1, 1, -1
        e1[4, 6], e1[4, 7] = -v[0] / rho, -v[1] / rho
        # f2 = (1, y, x); r2 row: [0, 0, -1, -y, x, 0, 0, 0, -1]
        e2 = np.zeros((3, 9))
        e2[0, 2], e2[0, 8], e2[1, 3], e2[2, 4] = -1, -1, -1, 1
        return e1, e2
    # f1 = (1, z, y), f2 = (1, z, x);
    # r1 row: [-1, 0, 0, 0, -z, y, -1, 0, 0]; r2 row: [0, -1, 0, z, 0, -x, 0, -1, 0]
    e1 = np.zeros((3, 9))
    e1[0, 0], e1[0, 6], e1[1, 4], e1[2, 5] = -1, -1, -1, 1
    e2 = np.zeros((3, 9))
    e2[0, 1], e2[0, 7], e2[1, 3], e2[2, 5] = -1, -1, 1, -1
    return e1, e2


def _chunk_block(terms: JointTerms, chunk: np.ndarray, joint_type: str, out: np.ndarray) -> None:
    """A chunk's per-sample features and residuals, written as the rows of ``out``
    ((_R_ROWS or _P_ROWS, m)): every sum the normal equations need is then an entry of
    the block's Gram matrix. In place, into one block reused for every chunk of a pass:
    fresh temporaries of a chunk's size would each cost an allocation and cache misses,
    ~3x the arithmetic."""
    v = terms.local
    if joint_type == "R":
        x, y, z = _local_rows(terms, chunk, out[5:8])
        np.multiply(y, y, out=out[4])  # scratch until the row of ones
        np.multiply(x, x, out=out[8])
        out[8] += out[4]
        np.sqrt(out[8], out=out[8])  # |(x, y)|
        # 1 / |(x, y)|, a sample on the axis (x = y = 0) taking c = s = 0.
        np.maximum(out[8], 1e-300, out=out[0])
        np.divide(1.0, out[0], out=out[0])
        np.multiply(y, out[0], out=out[1])  # s
        out[0] *= x  # c
        np.multiply(out[1], z, out=out[2])
        np.multiply(out[0], z, out=out[3])
        out[4] = 1.0
        out[7] -= v[2]
        out[8] -= math.hypot(v[0], v[1])
        return
    x, y, _ = _local_rows(terms, chunk, out[1:4])
    out[0] = 1.0
    np.subtract(x, v[0], out=out[4])
    np.subtract(y, v[1], out=out[5])


def _chunks(points: np.ndarray, rows: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """The points in chunks of CHUNK samples, each with a (rows, m) block to write into
    (one for all full chunks, so a pass allocates twice)."""
    block = np.empty((rows, min(CHUNK, len(points))))
    for start in range(0, len(points), CHUNK):
        chunk = points[start : start + CHUNK]
        if len(chunk) != block.shape[1]:
            block = np.empty((rows, len(chunk)))
        yield chunk, block


def _local_normal(
    terms: JointTerms, points: np.ndarray, joint_type: str, loss: RobustLoss, scale: float
) -> tuple[np.ndarray, np.ndarray, float, float, int, float, float]:
    """Sum over one joint's samples ((N, 3) points) of w G^T G (9x9) and w G^T r (9),
    with G = dr/d(twist, v); the robust cost, the plain squared sum, the number of
    down-weighted samples, the weighted squared sum and the sum of weights.

    G's rows are linear in a few per-sample features (c, s, z, x, y, 1), so the sums
    are taken over the features (the Gram matrix of each chunk's block, one matrix
    product) and mapped by constant matrices once per joint.
    """
    e1, e2 = _feature_maps(terms, joint_type)
    rows, f1, f2, (i1, i2) = (
        (_R_ROWS, _R_F1, _R_F2, _R_RES) if joint_type == "R" else (_P_ROWS, _P_F1, _P_F2, _P_RES)
    )
    gram = np.zeros((rows, rows))
    cost = ssr = 0.0
    down = 0
    for chunk, block in _chunks(points, rows):
        _chunk_block(terms, chunk, joint_type, block)
        if loss == "linear":
            gram += block @ block.T
            continue
        r1, r2 = block[i1], block[i2]
        sq = r1 * r1 + r2 * r2
        w, costs = robust_weights(sq, loss, scale)
        gram += (block * w) @ block.T
        cost += float(costs.sum())
        ssr += float(sq.sum())
        down += int(np.count_nonzero(sq > scale**2))
    h = e1.T @ gram[np.ix_(f1, f1)] @ e1 + e2.T @ gram[np.ix_(f2, f2)] @ e2
    g = e1.T @ gram[f1, i1] + e2.T @ gram[f2, i2]
    wssr = float(gram[i1, i1] + gram[i2, i2])  # plain for linear: every weight 1
    wsum = float(gram[f2[0], f2[0]])  # the row of ones: the sum of weights
    if loss == "linear":
        cost = ssr = wssr
    return h, g, cost, ssr, down, wssr, wsum


@dataclass(frozen=True)
class Normal:
    """The normal equations at a state, and the costs."""

    h: np.ndarray
    """(P, P) J^T W J."""
    g: np.ndarray
    """(P,) J^T W r."""
    cost: float
    """Robust cost (the squared sum for ``linear``)."""
    ssr: float
    """Plain sum of squared residuals (m^2)."""
    ssr_joint: tuple[float, ...]
    """Per joint."""
    downweighted: int
    """Samples whose residual exceeds the robust scale."""
    wssr: float
    """Sum of weight x squared residual (m^2): the noise estimate under a robust loss."""
    wsum: float
    """Sum of the samples' weights (the samples counted, for a robust loss)."""


def normal_equations(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    loss: RobustLoss = "linear",
    scale: float = 1.0,
) -> Normal:
    """J^T W J and J^T W r of every sample's residuals, summed joint by joint."""

    cache = chain_cache(state, layout)

    def one(j: int) -> tuple[Any, ...]:
        jt = problem.joint_types[j]
        terms = joint_terms(state, layout, j, jt, cache)
        h9, g9, *rest = _local_normal(terms, problem.points[j], jt, loss, scale)
        return (terms.jac.T @ h9 @ terms.jac, terms.jac.T @ g9, *rest)

    idx = range(len(problem.points))
    if problem.samples > PARALLEL_WORKERS_SAMPLES:
        with ThreadPoolExecutor(max_workers=min(len(idx), os.cpu_count() or 1)) as pool:
            parts = list(pool.map(one, idx))
    else:
        parts = [one(j) for j in idx]
    h = np.sum([p[0] for p in parts], axis=0)
    g = np.sum([p[1] for p in parts], axis=0)
    penalty = 0.0
    if layout.pose_weight is not None and state.offsets is not None:
        # The held pose's Gaussian prior: rows sqrt(w) x offset, appended to the residuals.
        pose = slice(layout.pose_start, layout.size)
        h[pose, pose] += np.diag(layout.pose_weight)
        g[pose] += layout.pose_weight * state.offsets.ravel()
        penalty = pose_penalty(state, layout)
    return Normal(
        h=h,
        g=g,
        cost=sum(p[2] for p in parts) + penalty,
        ssr=sum(p[3] for p in parts),
        ssr_joint=tuple(p[3] for p in parts),
        downweighted=sum(p[4] for p in parts),
        wssr=sum(p[5] for p in parts),
        wsum=sum(p[6] for p in parts),
    )


def residuals(state: ChainState, layout: Layout, problem: Problem) -> list[np.ndarray]:
    """(N_j, 2) residuals per joint (m): radial, axial (R) or the two normal to the axis (P).

    Each joint's F_j and v_j without their derivatives (:func:`poses_and_locals`: the
    same products as :func:`joint_terms`', so the same numbers): a held-out score or a
    robust scale needs no Jacobian."""
    return [
        joint_residuals(terms, pts, jt)
        for pts, jt, terms in zip(
            problem.points,
            problem.joint_types,
            poses_and_locals(state, layout, problem.joint_types),
            strict=True,
        )
    ]


# --- gauge ----------------------------------------------------------------------------------


def gauge_layout(
    n: int,
    kinds: Sequence[str],
    *,
    own: Sequence[int] = (),
    base_held: bool = False,
    last_alpha: float = 0.0,
    hayati: Sequence[int] = (),
    tilted: Sequence[int] = (),
    joint_types: str = "",
) -> Layout:
    """The parameters held by the conventions' gauge (see the module docstring).

    Args:
        n: Joints.
        kinds: Relation of pairs (1, 2) .. (n-1, n): row i's kind is ``kinds[i-1]``.
        own: Joints (0-based) with their own tracked point.
        base_held: Hold frame 0 whole (the ``identity`` base).
        last_alpha: Row n's alpha: the tracked point's component held is the one
            along the last axis in frame n (z, or y when frame n is tilted past 45 deg).
        hayati: Rows (0-based) whose alpha and beta are freed (Hayati's model).
        tilted: Parallel rows (0-based) whose alpha is freed (d still held): pairs
            whose tilt the data prove (the Hayati test), in the DH table.
        joint_types: R/P per joint: a prismatic joint's axis has no measured position,
            so a nearly identical pair after it also holds a (the placement rule's).
    """
    lay = Layout(n, tuple(own), np.zeros(6 + N_ROW * n + 3 + 3 * len(own), bool))
    held = lay.held
    held[[2, 5]] = True
    if base_held:
        held[:6] = True
    for i in range(n):
        held[lay.row(i, "beta")] = i not in hayati
    for i, kind in enumerate(kinds):
        if kind == "parallel":
            # A tilt the data prove makes the pair two skew lines: d is then where their
            # common normal is (weakly seen, but seen), no longer the convention's choice.
            held[lay.row(i, "d")] = i not in tilted
            held[lay.row(i, "alpha")] = i not in hayati and i not in tilted
        elif kind == "identical":
            for name in ("a", "alpha", "d", "theta"):
                held[lay.row(i, name)] = True
        elif kind == "near-identical":
            # Two lines within the identical tolerance, written with their common
            # normal: where it sits and points is noise; its a and alpha are not.
            for name in ("d", "theta"):
                held[lay.row(i, name)] = True
            if joint_types[i : i + 1] == "P":
                held[lay.row(i, "a")] = True
    last = n - 1
    for name in ("a", "alpha", "theta"):
        held[lay.row(last, name)] = True
    held[lay.point + (2 if abs(math.cos(last_alpha)) >= math.sqrt(0.5) else 1)] = True
    return lay


def hold_null_directions(
    layout: Layout, h: np.ndarray, keep_free: Sequence[str] = (), reach: float = 1.0
) -> tuple[Layout, list[str]]:
    """Hold parameters along the scaled normal matrix's structural null directions.

    Each null direction holds the free parameter it moves most, in metres (an angle
    times ``reach``, see :func:`physical_scale`), until none is left (a prismatic
    axis's position, a point the sweeps cannot see). Not the largest share in the
    Jacobi-scaled vector: scaling gives a nearly invisible parameter a column of unit
    length, so a gauge that turns a tracked point about its axis (moving it along its
    circle: seen at second order only) shows equal shares of the coordinate along the
    circle and the radial one; holding the radial one left the other free, seen only
    at second order, and the solve crawled along it (a per-sweep fold: 20 iterations
    instead of 3).
    A direction led by a parameter of ``keep_free`` stays free: one the data see only
    at second order (a proven tilt's common normal), left to the exact curvature.
    """
    held = layout.held.copy()
    names = layout.names()
    scale = physical_scale(layout, reach)
    added: list[str] = []
    for _ in range(layout.size):
        free = np.flatnonzero(~held)
        hs, d = _scaled(h, free)
        vals, vecs = np.linalg.eigh(hs)
        small = np.flatnonzero(vals < NULL_TOLERANCE * max(vals[-1], 1e-300))
        moved = np.abs(vecs[:, small]) / (d * scale[free])[:, None]
        picks = [free[int(np.argmax(moved[:, k]))] for k in range(len(small))]
        picks = [p for p in picks if names[p] not in keep_free]
        if not picks:
            break
        held[picks[0]] = True
        added.append(names[picks[0]])
    return replace(layout, held=held), added


def physical_scale(layout: Layout, reach: float) -> np.ndarray:
    """(P,) per parameter, 1 for lengths and 1 / reach for angles: dividing a
    Jacobian's columns by it gives every parameter the unit of a displacement (m),
    so curvatures compare across lengths and angles (Jacobi scaling cannot: it
    makes every column unit length, a nearly invisible one too)."""
    s = np.ones(layout.size)
    angle = [3, 4, 5] + [
        layout.row(i, p) for i in range(layout.n) for p in ("alpha", "theta", "beta")
    ]
    s[angle] = 1.0 / reach
    for j in range(len(layout.pose_types)):
        for k, jt in enumerate(layout.pose_types):
            if jt == "R":
                s[layout.pose(j, k)] = 1.0 / reach
    return s


def quadratic_along(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    step: np.ndarray,
    lam: float,
    sigma2: float | None = None,
) -> bool:
    """Whether the cost rises along ``step`` (a parameter step of one physical metre
    along an eigenvector of curvature ``lam``) as that curvature says, at +-2 of its
    local standard deviations: 4 sigma^2 on average within GAUSS_NEWTON_TRUST.

    Three light passes over strided samples (QUADRATIC_CHECK_PER_JOINT per joint):
    fewer samples widen the standard deviation, so a direction quadratic there is
    quadratic over the narrower one of all samples too. A well-determined direction deviates by
    about its std / reach (1e-4); one seen at second order by order 1.

    ``sigma2`` is the noise variance to measure with; default the residuals' (a
    recording). Noise-free data (a plan) have none and pass the tracker's: their rise
    is the one a noisy recording's cost has on average.
    """
    sub = problem.strided(QUADRATIC_CHECK_PER_JOINT)
    ssr0 = sum_of_squares(state, layout, sub)
    lam_sub = lam * sub.samples / max(problem.samples, 1)
    if sigma2 is None:
        sigma2 = ssr0 / max(2 * sub.samples, 1)
    if lam_sub <= 0 or sigma2 <= 0:
        return False
    width = 2 * math.sqrt(sigma2 / lam_sub)
    lo, hi = 4 / (1 + GAUSS_NEWTON_TRUST) ** 2, 4 * (1 + GAUSS_NEWTON_TRUST) ** 2
    rise = [
        sum_of_squares(apply_step(state, layout, sg * width * step), layout, sub) - ssr0
        for sg in (1.0, -1.0)
    ]
    # Their mean: the gradient's linear term (away from the optimum) cancels.
    return lo <= 0.5 * (rise[0] + rise[1]) / sigma2 <= hi


def _candidates(
    h: np.ndarray,
    cost: float,
    layout: Layout,
    problem: Problem,
    reach: float,
    factor: float = WEAK_FACTOR,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Free indices, physical scale, scaled curvature, its eigenpairs, and the
    eigenvalue indices under ``factor`` x the bound (see WEAK_FACTOR)."""
    free = np.flatnonzero(layout.free)
    s = physical_scale(layout, reach)[free]
    hp = h[np.ix_(free, free)] * s[:, None] * s[None, :]
    vals, vecs = np.linalg.eigh(hp)
    bound = math.sqrt(max(cost, 0.0) * 2 * problem.samples) / reach
    cand = np.flatnonzero(vals < factor * bound) if bound > 0 else np.zeros(0, int)
    return free, s, hp, vals, vecs, cand


def exact_curvature(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    cur: Normal,
    loss: RobustLoss,
    scale: float,
    reach: float,
    trusted: float = math.inf,
) -> tuple[np.ndarray, tuple[str, ...], float]:
    """J^T W J with the exact curvature along its weak directions, the parameter
    leading each of them, and the smallest candidate curvature found trusted.

    Gauss-Newton drops sum r d2r: harmless where J^T J is large, wrong where it is
    nearly zero. That happens where the recording pose makes a parameter visible only
    at second order: a SCARA stretched out with the tracked point on the arm's line
    moves that point along every joint's circle when its phase about the last axis
    changes, which no eliminated joint value can tell from the joint turning (a radius
    changes by the phase squared). At the optimum J^T J then vanishes along it while
    the cost still curves: Levenberg-Marquardt's step overshoots, is refused and
    crawls, and the covariance J^T J^-1 is unbounded. A candidate direction (see
    NEWTON_FACTOR) whose cost is not quadratic (:func:`quadratic_along`) has its exact
    curvature measured by a forward difference of the analytic gradient (one pass);
    where that exceeds Gauss-Newton's by more than GAUSS_NEWTON_TRUST it replaces it
    (rows and columns of the weak subspace): Newton's step there, and the observed
    information for the covariance. Candidates above half of ``trusted`` (a curvature
    already found trusted in this solve) are not tested again.
    """
    free, s, hp, vals, vecs, cand = _candidates(
        cur.h, cur.cost, layout, problem, reach, NEWTON_FACTOR
    )
    keep = []
    for k in cand:
        if vals[k] >= 0.5 * trusted:
            continue
        step = np.zeros(layout.size)
        step[free] = s * vecs[:, k]
        if quadratic_along(state, layout, problem, step, float(vals[k])):
            trusted = min(trusted, float(vals[k]))
            continue
        g = normal_equations(
            apply_step(state, layout, CURVATURE_STEP * step), layout, problem, loss, scale
        ).g
        w = s * (g - cur.g)[free] / CURVATURE_STEP
        # Only a curvature Gauss-Newton underestimates is taken: where the dropped term
        # is negative, J^T J is the safer (positive) model of the two.
        if vecs[:, k] @ w - vals[k] > GAUSS_NEWTON_TRUST * max(vals[k], 0.0):
            keep.append((vecs[:, k], w))
    if not keep:
        return cur.h, (), trusted
    u = np.column_stack([v for v, _ in keep])
    e = np.column_stack([w for _, w in keep]) - hp @ u
    inner = u.T @ e
    inner = 0.5 * (inner + inner.T)
    hp = hp + u @ e.T + e @ u.T - u @ inner @ u.T
    h = cur.h.copy()
    h[np.ix_(free, free)] = 0.5 * (hp + hp.T) / s[:, None] / s[None, :]
    names = layout.names()
    lead = tuple(names[free[int(np.argmax(np.abs(u[:, k])))]] for k in range(u.shape[1]))
    return h, lead, trusted


PROFILE_STEP = 0.5
"""Step of the profile likelihood along a candidate direction, in its local standard
deviations: a well of the likelihood is as wide as one, so it is sampled 4-5 times."""

PROFILE_CUTOFF = 16.0
"""The profile is followed until the cost has risen by this many sigma^2 (its weight
exp(-8) = 3e-4 is negligible in the variance)."""

PROFILE_MAX_STEPS = 48
"""Steps per side at most (24 local standard deviations); a direction still flat there
counts as undetermined beyond them (its std a lower bound, flagged)."""

PROFILE_MAX_DIRECTIONS = 4
"""Directions profiled at most, the flattest first: a recording pose shows one or two
directions at second order (the COBRA's phase); more non-quadratic candidates mean a
recording the model does not fit (wrong axes, a wrong joint type), whose std no profile
makes trustworthy, and whose profiles would each cost up to 2 x PROFILE_MAX_STEPS
solves. The others keep their local curvature."""

PROFILE_SOLVE_ITERATIONS = 8
"""Iterations of each profile point's solve at most (without the exact-curvature
search): it starts from the previous point, half a local std away, where Gauss-Newton
needs 2-3. A solve still moving after 8 leaves its rise an upper bound, which narrows
the profile only where the model fits so badly that the direction is flagged anyway."""

PROFILE_SAMPLES_PER_JOINT = 5_000
"""Profiles of longer recordings run on this many evenly strided samples per joint,
their rises scaled to all samples (the cost's rise is a sum over samples): a fixed cost
whatever the length. The strided cost's own optimum sits ~sqrt(N / n) std from the full
one, so the variance is then taken about the strided profile's minimum (as it is about
the full one's, the estimate, otherwise); its shape is the full one's to ~1/sqrt(n) =
1.4 %."""


def likelihood_curvature(
    solution: Solution, problem: Problem, sigma: float, *, noise_free: bool = False
) -> tuple[np.ndarray, tuple[str, ...]]:
    """The solution's curvature with each non-Gaussian candidate direction's (see
    WEAK_FACTOR) set to give the variance of the profile likelihood along it, and the
    parameter leading each such direction.

    A direction seen at second order has a likelihood far from Gaussian: a mirrored
    optimum (the tracked point's phase at +phi or -phi, the truth perhaps between them
    on the barrier) makes two wells, and the local curvature knows one. The profile
    over the direction's leading parameter (held at each step, every other parameter
    refined) is followed, where the cost along the direction is not quadratic
    (:func:`quadratic_along`), to PROFILE_CUTOFF on both
    sides and its weights exp(-rise / 2 sigma^2) give that parameter's mean squared
    distance from the estimate, which the covariance is then made to carry (the
    curvature along the direction changed; the others kept). For a Gaussian likelihood
    it is the local variance. Linear loss only (the robust cost has no sigma^2 of its own).

    ``noise_free``: the data are a plan's noise-free simulation (:mod:`identify.plan`),
    whose cost is ~0 where a recording's would be ``sigma^2`` per residual. The
    candidates' bound and the quadratic check then take that expected cost, and the
    profile's rise is the noise-free one: the rise a noisy recording's cost has on
    average. Along a direction seen at second order the noise-free curvature vanishes
    (the cost rises as the fourth power), so the profile's step is scaled from where
    the cost along the direction has risen by ``sigma^2`` (:func:`_rise_scale`)
    rather than from that curvature.
    """
    layout, state, h = solution.layout, solution.state, solution.normal.h
    if solution.loss != "linear" or sigma <= 0:
        return h, ()
    reach = problem_reach(problem)
    ssr0 = solution.normal.ssr
    target = sigma**2
    free_count = int(layout.free.sum())
    expected = target * max(2 * problem.samples - free_count, 1) if noise_free else ssr0
    free, s, hp, vals, vecs, cand = _candidates(h, expected, layout, problem, reach)
    names = layout.names()
    changed = []
    inv = np.where(vals > 0, 1.0 / np.maximum(vals, 1e-300), 0.0)
    strided = max(len(p) for p in problem.points) > PROFILE_SAMPLES_PER_JOINT
    sub = problem.strided(PROFILE_SAMPLES_PER_JOINT) if strided else problem
    per = problem.samples / max(sub.samples, 1)
    profiled = 0
    for k in cand:
        if profiled >= PROFILE_MAX_DIRECTIONS:
            break
        step = np.zeros(layout.size)
        step[free] = s * vecs[:, k]
        if noise_free:
            if quadratic_along(state, layout, problem, step, float(vals[k]), target):
                continue
        elif vals[k] <= 0 or quadratic_along(state, layout, problem, step, float(vals[k])):
            continue
        li = int(np.argmax(np.abs(vecs[:, k])))
        held = layout.held.copy()
        held[free[li]] = True
        lay = replace(layout, held=held)
        local = sigma * math.sqrt(float(vecs[li] ** 2 @ inv))  # physical (m)
        if noise_free:
            width = _rise_scale(state, layout, problem, step, target, reach)
            local = min(local, width * abs(float(vecs[li, k])))

        profiled += 1
        origin, base = state, ssr0
        if strided:
            # The strided samples' profile at the estimate itself: the others refitted.
            base, origin = _profile_point(state, layout, lay, sub, int(free[li]), 0.0, 0.0)

        def rise(
            dt: float, start: ChainState, li: int = li, lay: Layout = lay, base: float = base
        ) -> tuple[float, ChainState]:
            r, st = _profile_point(start, layout, lay, sub, int(free[li]), dt * s[li], base)
            return per * r, st

        ts, rs = [0.0], [0.0]
        for sg in (1.0, -1.0):
            st, dt = origin, PROFILE_STEP * local
            for i in range(1, PROFILE_MAX_STEPS + 1):
                r, st = rise(sg * dt, st)  # each step from the previous profile point
                ts.append(sg * i * dt)
                rs.append(r)
                if r > PROFILE_CUTOFF * target:
                    break
        order = np.argsort(ts)
        t, rise_at = np.asarray(ts)[order], np.asarray(rs)[order]
        w = np.exp(-0.5 * (rise_at - rise_at.min()) / target)
        centre = float(t[int(np.argmin(rise_at))]) if strided else 0.0  # the profile's estimate
        var = float(np.trapezoid(w * (t - centre) ** 2, t) / np.trapezoid(w, t))
        rest = target * float(vecs[li] ** 2 @ inv) - target * vecs[li, k] ** 2 * inv[k]
        own = var - rest
        if own <= 0 or vecs[li, k] ** 2 < 1e-12:
            continue
        lam_new = target * vecs[li, k] ** 2 / own
        hp += (lam_new - vals[k]) * np.outer(vecs[:, k], vecs[:, k])
        changed.append(names[free[li]])
    if not changed:
        return h, ()
    out = h.copy()
    out[np.ix_(free, free)] = 0.5 * (hp + hp.T) / s[:, None] / s[None, :]
    return out, tuple(changed)


RISE_SCALE_BISECTIONS = 40
"""Halvings of the log-interval in which :func:`_rise_scale` looks for the rise of
sigma^2 (1 nm .. the reach: a ratio of ~1e9, found to within 2^-40 of its log)."""

RISE_SCALE_MIN = 1e-9
"""The smallest step (m) :func:`_rise_scale` considers: a nanometre, below any tracker."""


def _rise_scale(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    step: np.ndarray,
    target: float,
    reach: float,
) -> float:
    """How far (m, along ``step`` of one physical metre) the cost rises by ``target``
    over the state's: the width of the cost's well along a direction whose curvature
    says nothing of it (the fourth-power rise of a direction seen at second order).
    Bisection in log on strided samples (the rise scaled to all of them); the reach
    when even that far does not rise so much."""
    sub = problem.strided(QUADRATIC_CHECK_PER_JOINT)
    ssr0 = sum_of_squares(state, layout, sub)
    per = problem.samples / max(sub.samples, 1)

    def rise(t: float) -> float:
        return per * (sum_of_squares(apply_step(state, layout, t * step), layout, sub) - ssr0)

    lo, hi = math.log(RISE_SCALE_MIN), math.log(reach)
    if rise(reach) < target:
        return reach
    for _ in range(RISE_SCALE_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rise(math.exp(mid)) < target else (lo, mid)
    return math.exp(hi)


def _profile_point(
    start: ChainState,
    layout: Layout,
    held: Layout,
    problem: Problem,
    lead: int,
    step: float,
    ssr0: float,
) -> tuple[float, ChainState]:
    """The profile one step on: ``lead`` moved by ``step`` from ``start`` and held, the
    rest refined; the rise of the squared sum over ``ssr0`` (m^2) and the state."""
    move = np.zeros(layout.size)
    move[lead] = step
    sol = _solve(
        apply_step(start, layout, move),
        held,
        problem,
        "linear",
        None,
        find_null=False,
        max_iterations=PROFILE_SOLVE_ITERATIONS,
        newton=False,
    )
    return sol.normal.ssr - ssr0, sol.state


def problem_reach(problem: Problem) -> float:
    """The recording's size (m): the largest extent of a joint's samples, the length
    by which angles become displacements (see :func:`physical_scale`)."""
    ext = [
        float(np.linalg.norm(np.ptp(p[:: max(1, len(p) // 1000)], axis=0))) for p in problem.points
    ]
    return max(max(ext, default=0.0), 1e-3)


def _scaled(h: np.ndarray, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    sub = h[np.ix_(free, free)]
    d = np.sqrt(np.maximum(np.diag(sub), 1e-300))
    return sub / d[:, None] / d[None, :], d


# --- the solver -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Solution:
    """A converged (or stopped) refinement."""

    state: ChainState
    layout: Layout
    normal: Normal
    """The normal equations at the solution (for the covariance); along ``weak``
    directions ``h`` holds the exact curvature (see :func:`exact_curvature`)."""
    weak: tuple[str, ...]
    """The parameter leading each direction that the data determine only at second
    order at this recording pose (Gauss-Newton's curvature replaced there)."""
    initial_ssr: float
    """Sum of squared residuals at the start (m^2)."""
    iterations: int
    converged: bool
    loss: RobustLoss
    scale: float
    """The robust loss's scale (m); the noise estimate it came from x ROBUST_SCALE_SIGMAS."""
    samples: int
    extra_held: tuple[str, ...]
    """Parameters held because the data leave them undetermined (null directions)."""


def robust_scale(state: ChainState, layout: Layout, problem: Problem) -> float:
    """Robust noise estimate (MAD of the residual components) x ROBUST_SCALE_SIGMAS."""
    r = np.concatenate([x.ravel() for x in residuals(state, layout, problem)])
    sigma = MAD_TO_SIGMA * float(np.median(np.abs(r - np.median(r))))
    return ROBUST_SCALE_SIGMAS * max(sigma, 1e-12)


def sum_of_squares(state: ChainState, layout: Layout, problem: Problem) -> float:
    """Plain sum of squared residuals (m^2), with the held-pose prior's penalty where the
    layout has one (the linear loss's cost): one light pass, no Jacobian."""
    total = pose_penalty(state, layout)
    for pts, jt, terms in zip(
        problem.points,
        problem.joint_types,
        poses_and_locals(state, layout, problem.joint_types),
        strict=True,
    ):
        v = terms.local
        rho = math.hypot(v[0], v[1])
        for chunk, block in _chunks(pts, 4):
            x, y, z = _local_rows(terms, chunk, block[:3])
            if jt == "R":
                np.multiply(x, x, out=block[3])
                y *= y
                block[3] += y
                np.sqrt(block[3], out=block[3])
                block[3] -= rho
                z -= v[2]
                total += float(block[3] @ block[3] + z @ z)
            else:
                x -= v[0]
                y -= v[1]
                total += float(x @ x + y @ y)
    return total


def solve(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    loss: RobustLoss = "linear",
    scale: float | None = None,
    *,
    subsample: int | None = None,
    keep_free: Sequence[str] = (),
    find_null: bool = True,
    newton: bool = True,
    curvature: bool = True,
    stop_walks: bool = False,
) -> Solution:
    """Levenberg-Marquardt on the Jacobi-scaled normal equations, from ``state``.

    Long recordings are refined on strided samples first (``subsample`` per joint),
    then on all of them, to the same convergence test (see SUBSAMPLE_PER_JOINT).
    ``find_null``: look for null directions of the normal matrix first and hold them
    (off where the layout already holds a solve's: a refit of the same chain);
    ``newton``: measure the exact curvature along weak directions (off for a refit of
    a chain whose solve found none); ``curvature``: end with the exact curvature for
    the covariance (see :func:`_solve`); a caller that uses only the state and its cost
    (a held-out fold) goes without; ``stop_walks``: end unconverged on a walk along a
    flat valley (see WALK_STEPS), for a caller with a fallback.
    """
    subsample = SUBSAMPLE_PER_JOINT if subsample is None else subsample
    if max(len(p) for p in problem.points) <= subsample:
        return _solve(
            state,
            layout,
            problem,
            loss,
            scale,
            keep_free=keep_free,
            find_null=find_null,
            newton=newton,
            curvature=curvature,
            stop_walks=stop_walks,
        )
    coarse_problem = problem.strided(subsample)
    if loss != "linear" and scale is None:
        scale = robust_scale(state, layout, coarse_problem)
    # The coarse solve's curvature would be discarded: only its state and layout go on.
    coarse = _solve(
        state,
        layout,
        coarse_problem,
        loss,
        scale,
        keep_free=keep_free,
        find_null=find_null,
        newton=newton,
        curvature=False,
        stop_walks=stop_walks,
    )
    initial = sum_of_squares(state, layout, problem)
    fine = _solve(
        coarse.state,
        coarse.layout,
        problem,
        loss,
        scale,
        find_null=False,
        newton=newton,
        curvature=curvature,
        light_first=False,
        stop_walks=stop_walks,
    )
    return replace(
        fine,
        initial_ssr=initial,
        iterations=coarse.iterations + fine.iterations,
        extra_held=coarse.extra_held,
        converged=coarse.converged and fine.converged,
    )


def _predicted_drop(h: np.ndarray, g: np.ndarray, step: np.ndarray) -> float:
    """The decrease of the cost sum r^2 along ``step`` that its quadratic model predicts:
    -(2 g . step + step^T h step), with ``h`` = J^T J and ``g`` = J^T r."""
    return float(-2.0 * (g @ step) - step @ h @ step)


def _solve(
    state: ChainState,
    layout: Layout,
    problem: Problem,
    loss: RobustLoss,
    scale: float | None,
    *,
    find_null: bool = True,
    max_iterations: int = MAX_ITERATIONS,
    newton: bool = True,
    keep_free: Sequence[str] = (),
    curvature: bool = True,
    light_first: bool = True,
    stop_walks: bool = False,
) -> Solution:
    """Levenberg-Marquardt from ``state`` on ``problem`` (see :func:`solve`).

    ``find_null``: hold the normal matrix's null directions first; ``max_iterations``:
    stop there; ``newton``: measure the exact curvature along weak directions when
    Gauss-Newton stalls, and at the end for the covariance (a profile's nested solves
    go without: they need the cost, not the curvature); ``curvature``: False skips only
    that last measurement (the iterations, so the state, are the same; the returned
    ``normal.h`` is then Gauss-Newton's, ``weak`` empty unless the iterations measured);
    ``light_first``: False skips the light refusal check (LIGHT_REFUSAL) on the first
    trial step: on all samples after a converged coarse solve that step is the coarse
    optimum's small last correction, taken in practice every time, and the light pass
    would be one more pass over every sample. The decisions are the same either way
    (the check and the normal equations' cost are the same sum, to rounding): only a
    refused step costs its normal equations instead of a light pass. ``stop_walks``:
    see WALK_STEPS.
    """
    if loss != "linear" and scale is None:
        scale = robust_scale(state, layout, problem)
    sc = 1.0 if scale is None else scale
    cur = normal_equations(state, layout, problem, loss, sc)
    initial_ssr = cur.ssr
    extra: list[str] = []
    reach = problem_reach(problem)
    if find_null:
        layout, extra = hold_null_directions(layout, cur.h, keep_free, reach)
    free = np.flatnonzero(layout.free)
    weak: tuple[str, ...] = ()
    h, trusted = cur.h, math.inf
    # sigma^2 x PREDICTED_DROP_TOLERANCE, sigma^2 estimated from the residuals at the start
    # (a refinement lowers it by far less than the tolerance's own slack).
    drop_floor = PREDICTED_DROP_TOLERANCE * cur.ssr / max(2 * problem.samples - len(free), 1)
    exact = newton  # may the solver measure the exact curvature at all
    newton = False  # exact curvature along weak directions, once Gauss-Newton stalls
    refused = 0
    lam = INITIAL_DAMPING
    converged = False
    walk, last_step, last_drop = 0, None, 0.0
    it = 0
    for it in range(1, max_iterations + 1):
        if refused >= NEWTON_AFTER_REFUSALS and not newton and exact:
            newton = True
            h, weak, trusted = exact_curvature(state, layout, problem, cur, loss, sc, reach)
        hs, d = _scaled(h, free)
        gs = cur.g[free] / d
        try:
            step_s = np.linalg.solve(hs + lam * np.eye(len(free)), -gs)
        except np.linalg.LinAlgError:
            lam *= 10
            continue
        step = np.zeros(layout.size)
        step[free] = step_s / d
        if np.abs(step).max() < STEP_TOLERANCE or (
            loss == "linear" and _predicted_drop(h, cur.g, step) < drop_floor
        ):
            # The (nearly Gauss-Newton) step is below any measurable size, or below what
            # the noise lets the data tell: converged. Evaluating it would only compare
            # costs that differ by rounding, or by a negligible fraction of sigma^2.
            converged = True
            break
        trial_state = apply_step(state, layout, step)
        trial = None
        light = loss == "linear" and (light_first or it > 1)
        if not (
            light and sum_of_squares(trial_state, layout, problem) > (1 + LIGHT_REFUSAL) * cur.cost
        ):
            trial = normal_equations(trial_state, layout, problem, loss, sc)
        if trial is not None and trial.cost <= cur.cost:
            drop = cur.cost - trial.cost
            state, cur = trial_state, trial
            refused = 0
            h = cur.h
            if newton:
                h, weak, trusted = exact_curvature(
                    state, layout, problem, cur, loss, sc, reach, trusted
                )
            lam = max(lam / 10, 1e-12)
            if drop <= COST_TOLERANCE * cur.cost:
                converged = True
                break
            if stop_walks:
                along = last_step is not None and float(step_s @ last_step) > WALK_COSINE * float(
                    np.linalg.norm(step_s) * np.linalg.norm(last_step)
                )
                walk = walk + 1 if along and drop >= (1 - WALK_SLACK) * last_drop else 0
                last_step, last_drop = step_s, drop
                if walk >= WALK_STEPS:
                    break  # unconverged: a walk, not a convergence (WALK_STEPS)
        else:
            refused += 1
            lam *= 10
            if lam > 1e8:
                converged = bool(np.abs(step).max() < 1e3 * STEP_TOLERANCE)
                break
    if not newton and exact and curvature:
        # The covariance wants the exact curvature even where the iterations did not.
        h, weak, _ = exact_curvature(state, layout, problem, cur, loss, sc, reach)
    return Solution(
        state=state,
        layout=layout,
        normal=replace(cur, h=h),
        weak=weak,
        initial_ssr=initial_ssr,
        iterations=it,
        converged=converged,
        loss=loss,
        scale=sc if loss != "linear" else 0.0,
        samples=problem.samples,
        extra_held=tuple(extra),
    )


# --- from and to the identification's terms ----------------------------------------------


def state_from_table(
    table: DHTable, home: np.ndarray, point: np.ndarray, own: Sequence[int] = ()
) -> ChainState:
    """The model's state from a DH table (robot joint values) and the recording pose."""
    rows = np.zeros((table.n, N_ROW))
    rows[:, :4] = table.as_array()
    for i, jt in enumerate(table.joint_types):
        rows[i, 3 if jt == "R" else 2] += home[i]
    return ChainState(
        rows,
        table.base.copy(),
        np.asarray(point, float),
        {j: np.asarray(point, float).copy() for j in own},
    )


def table_from_state(state: ChainState, joint_types: str, home: np.ndarray) -> DHTable:
    """The DH table (robot joint values) of a state; beta is dropped (see :func:`hayati_rows`)."""
    rows = []
    for i, (jt, r) in enumerate(zip(joint_types, state.rows, strict=True)):
        a, alpha, d, theta = r[:4]
        if jt == "R":
            theta = theta - home[i]
        else:
            d = d - home[i]
        rows.append(DHRow(float(a), float(wrap_angle(alpha)), float(d), float(wrap_angle(theta))))
    return DHTable(tuple(rows), joint_types, state.base.copy())


def hayati_rows(state: ChainState, joint_types: str, home: np.ndarray) -> np.ndarray:
    """(n, 5) a, alpha, d, theta, beta in the robot's joint values."""
    rows = state.rows.copy()
    for i, jt in enumerate(joint_types):
        rows[i, 3 if jt == "R" else 2] -= home[i]
    rows[:, [1, 3, 4]] = wrap_angle(rows[:, [1, 3, 4]])
    return rows


def _config_factors(state: ChainState, q_pose: np.ndarray, joint_types: str) -> list[np.ndarray]:
    """Per row its 5 factors, each (M, 4, 4), at displacements q_pose (M, n) from home."""
    m = len(q_pose)
    out = []
    for i, (jt, r) in enumerate(zip(joint_types, state.rows, strict=True)):
        a, alpha, d, theta, beta = r
        th = theta + (q_pose[:, i] if jt == "R" else 0.0)
        dd = d + (q_pose[:, i] if jt == "P" else 0.0)
        rz = np.zeros((m, 4, 4))
        c, s = np.cos(th), np.sin(th)
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1] = c, -s, s, c
        rz[:, 2, 2] = rz[:, 3, 3] = 1.0
        tz = np.broadcast_to(np.eye(4), (m, 4, 4)).copy()
        tz[:, 2, 3] = dd
        out += [rz, tz] + [
            np.broadcast_to(x, (m, 4, 4)) for x in (_trans(0, a), _rot(0, alpha), _rot(1, beta))
        ]
    return out


def point_world(state: ChainState, q_pose: np.ndarray, joint_types: str) -> np.ndarray:
    """The tracked point in the world (M, 3) at joint displacements ``q_pose`` (M, n) from
    the recording pose (R: added to theta, P: to d)."""
    q_pose = np.atleast_2d(np.asarray(q_pose, float))
    v = np.broadcast_to(np.append(state.point, 1.0), (len(q_pose), 4))
    for f in reversed(_config_factors(state, q_pose, joint_types)):
        v = (f @ v[..., None])[..., 0]
    return (v @ state.base.T)[:, :3]


def point_jacobian(
    state: ChainState, layout: Layout, q_pose: np.ndarray, joint_types: str
) -> tuple[np.ndarray, np.ndarray]:
    """Tracked point (M, 3) and its Jacobian (M, 3, P) at displacements from the recording pose.

    Vectorised over configurations: prefix products of the factors; a generator
    inserted after factor k moves the point along that prefix's axis (translation) or
    about it through the prefix's origin (rotation: the axis crossed with the arm from
    that origin to the point), so no product with the generator is formed.
    """
    q_pose = np.atleast_2d(np.asarray(q_pose, float))
    m = len(q_pose)
    factors: list[np.ndarray] = [
        np.broadcast_to(state.base, (m, 4, 4)),
        np.broadcast_to(np.eye(4), (m, 4, 4)),
    ]
    gens: list[list[tuple[int, int]]] = [[], [(k, k) for k in range(6)]]
    factors += _config_factors(state, q_pose, joint_types)
    for i in range(len(joint_types)):
        gens += [[(layout.row(i, ROW[p]), g)] for g, p in _ROW_FACTORS]
    prefix = [factors[0]]
    for f in factors[1:]:
        prefix.append(prefix[-1] @ f)
    point = prefix[-1][:, :3, :3] @ state.point + prefix[-1][:, :3, 3]
    jac = np.zeros((m, 3, layout.size))
    for k in range(len(factors)):
        if not gens[k]:
            continue
        rot, arm = prefix[k][:, :3, :3], point - prefix[k][:, :3, 3]
        for p, g in gens[k]:
            # _GEN: 0-2 translation along x, y, z; 3-5 rotation about x, y, z.
            axis = rot[:, :, g % 3]
            jac[:, :, p] = axis if g < 3 else _cross(axis, arm)
    jac[:, :, layout.point : layout.point + 3] = prefix[-1][:, :3, :3]
    return point, jac


__all__ = [
    "COST_TOLERANCE",
    "INITIAL_DAMPING",
    "MAX_ITERATIONS",
    "NULL_TOLERANCE",
    "ROBUST_SCALE_SIGMAS",
    "STEP_TOLERANCE",
    "SUBSAMPLE_PER_JOINT",
    "ChainState",
    "JointTerms",
    "Layout",
    "Normal",
    "Problem",
    "RobustLoss",
    "Solution",
    "apply_step",
    "gauge_layout",
    "hayati_rows",
    "hold_null_directions",
    "joint_residuals",
    "joint_terms",
    "joint_values",
    "likelihood_curvature",
    "normal_equations",
    "point_jacobian",
    "point_world",
    "poses_and_locals",
    "quadratic_along",
    "residuals",
    "robust_scale",
    "robust_weights",
    "se3_exp",
    "solve",
    "state_from_table",
    "sum_of_squares",
    "table_from_state",
]
