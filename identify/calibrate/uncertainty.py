"""How well a refined chain is known: noise, parameter errors, predicted FK error.

From the refined problem's normal matrix ``H = J^T W J`` (held parameters left out,
so the gauge the conventions chose stays fixed) and the noise estimate ``sigma``:
covariance ``sigma^2 H^-1``, standard deviations, correlations, the condition number
of the Jacobi-scaled Jacobian, flags for parameters the data barely determine, and
the tracked point's forward-kinematics error over random configurations by
propagating the covariance (RMS exactly, 95th percentile by sampling the
propagated Gaussians). The same numbers for a protocol without data come from a
noise-free simulation (:mod:`identify.plan`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dhscope.identify.calibrate.noise_model import (
    JointNoise,
    NoiseKind,
    NoiseModel,
    block_jackknife,
    loewner_upper_bound,
    measure_noise,
    needs_correlated_model,
    noise_warnings,
    sandwich_covariance,
    sandwich_sums,
)
from dhscope.identify.calibrate.solver import (
    ROBUST_SCALE_SIGMAS,
    ChainState,
    Layout,
    Normal,
    Problem,
    Solution,
    likelihood_curvature,
    point_jacobian,
    robust_scale,
)

BARELY_LENGTH = 1e-3
"""A length whose standard deviation exceeds 1 mm is flagged: the data barely fix it
(a near-parallel pair's d, a prismatic axis's offsets)."""

BARELY_ANGLE = math.radians(0.1)
"""An angle whose standard deviation exceeds 0.1 deg is flagged (0.2 mm at 100 mm)."""

UNDETERMINED_LENGTH = 1.0
"""A length whose standard deviation exceeds 1 m is said to be not determined, with no
figure: a metre's spread says nothing of an arm's dimension, and the near-null
direction of a recording without noise gives standard deviations of 1e100 m."""

UNDETERMINED_ANGLE = math.pi / 2
"""Likewise an angle whose standard deviation exceeds 90 deg."""

STRONG_CORRELATION = 0.999
"""|correlation| above this: two parameters trade off almost freely; flagged."""

FK_CONFIGURATIONS = 256
"""Random configurations for the predicted forward-kinematics error: the RMS over
them is a mean of a smooth function of q, within ~5 % of its limit at this count."""

FK_SEED = 0
"""Their seed, so that reports are reproducible."""

FK_DRAWS = 32
"""Gaussian draws per configuration for the 95th percentile of the error's norm."""

PRISMATIC_RANGE = 0.1
"""Random prismatic displacements are drawn within +-0.1 m (as the nominal comparison)."""


ANGLE_PREFIXES = ("alpha", "theta", "beta", "base.r")
"""Parameter names that are angles (rad); the others are lengths (m)."""

NUISANCE_PREFIX = "pose"
"""Parameter names of the held pose per sweep's offsets (``pose3.q5``): nuisance
parameters, marginalised in the covariance (its free block includes them) and never
flagged (a held joint whose offset a sweep cannot see keeps its prior's std)."""


@dataclass(frozen=True)
class Uncertainty:
    """The refined parameters' uncertainty."""

    noise: float
    """Noise estimate: standard deviation per coordinate (m), sqrt(SSR / (2N - p))."""
    noise_joint: tuple[float, ...]
    """The same per joint's samples (m), sqrt(SSR_j / (2 N_j))."""
    names: tuple[str, ...]
    """Every parameter's name (``base.tx``.., ``a1``, ``alpha1``, ``d1``, ``theta1``,
    ``beta1``.., ``point.x``..)."""
    std: np.ndarray
    """(P,) standard deviations (m, rad); 0 for held parameters."""
    free: np.ndarray
    """(P,) bool: estimated (not held)."""
    covariance: np.ndarray
    """(F, F) covariance of the free parameters."""
    correlation: np.ndarray
    """(F, F) their correlation matrix."""
    condition_number: float
    """Of the Jacobi-scaled Jacobian (sqrt of the normal matrix's eigenvalue ratio)."""
    flags: tuple[str, ...]
    """Parameters the data barely determine, in words."""
    fk_rms: float
    """Predicted RMS error (m) of the tracked point over random configurations."""
    fk_p95: float
    """Predicted 95th percentile of that error (m)."""
    second_order: tuple[str, ...] = ()
    """Parameters leading a direction the recording pose shows only at second order:
    their std is not linear in the noise (a quartic cost: it grows as sqrt(sigma)), so
    neither is the predicted FK error."""
    noise_model: NoiseModel | None = None
    """The noise model the covariance assumes, and what the residuals said of it
    (see identify.noise_model); None where not measured."""
    fk_rms_within: float = math.nan
    """Predicted RMS error (m) of the tracked point with the sweeps' held poses as they
    were (the noise's share alone, without the held pose per sweep's random effect):
    what two halves of one recording, which share their sweeps' poses, differ by.
    :attr:`fk_rms` without a held pose per sweep."""

    @property
    def free_names(self) -> tuple[str, ...]:
        return tuple(n for n, f in zip(self.names, self.free, strict=True) if f)

    def std_of(self, name: str) -> float:
        return float(self.std[self.names.index(name)])


def random_configurations(
    joint_types: str, count: int = FK_CONFIGURATIONS, seed: int = FK_SEED
) -> np.ndarray:
    """(count, n) joint values: revolute uniform in +-pi, prismatic in +-PRISMATIC_RANGE."""
    rng = np.random.default_rng(seed)
    lo = np.array([-math.pi if t == "R" else -PRISMATIC_RANGE for t in joint_types])
    return rng.uniform(lo, -lo, size=(count, len(joint_types)))


def scaled_inverse(h: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """``scale`` x H^-1 through H's Jacobi-scaled eigen-decomposition (pseudo-inverse past
    rank loss: eigenvalues under 1e-15 of the largest, rounding's, are left out)."""
    d = np.sqrt(np.maximum(np.diag(h), 1e-300))
    vals, vecs = np.linalg.eigh(h / d[:, None] / d[None, :])
    keep = vals > 1e-15 * vals[-1]
    inv = (vecs[:, keep] / vals[keep]) @ vecs[:, keep].T
    return scale * inv / d[:, None] / d[None, :]


def covariance_of(normal: Normal, layout: Layout, sigma: float) -> np.ndarray:
    """sigma^2 H^-1 over the free parameters (pseudo-inverse past rank loss)."""
    free = np.flatnonzero(layout.free)
    return scaled_inverse(normal.h[np.ix_(free, free)], sigma**2)


def predicted_fk_error(
    solution_state: ChainState,
    layout: Layout,
    cov: np.ndarray,
    joint_types: str,
    home: np.ndarray,
    q: np.ndarray,
) -> tuple[float, float]:
    """RMS and 95th percentile (m) of the tracked point's error over configurations q."""
    free = np.flatnonzero(layout.free)
    _, jac = point_jacobian(solution_state, layout, q - home, joint_types)
    jf = jac[:, :, free]
    cov_p = (jf @ cov) @ jf.transpose(0, 2, 1)
    # max: a covariance's share (``fk_rms_within``) may lose a rounding's worth of its
    # positive definiteness.
    rms = math.sqrt(max(float(np.trace(cov_p, axis1=1, axis2=2).mean()), 0.0))
    rng = np.random.default_rng(FK_SEED)
    vals, vecs = np.linalg.eigh(cov_p)
    root = vecs * np.sqrt(np.maximum(vals, 0.0))[:, None, :]
    draws = rng.standard_normal((len(q), FK_DRAWS, 3)) @ root.transpose(0, 2, 1)
    p95 = float(np.percentile(np.linalg.norm(draws, axis=-1), 95))
    return rms, p95


def axis_direction_std(
    solution: Solution,
    joint_types: str,
    sigma: float,
    covariance: np.ndarray | None = None,
) -> np.ndarray:
    """(n,) each joint axis's direction uncertainty at the recording pose (rad): the
    largest standard deviation of its tilt (the axis is z of frame j-1; a tilt is the
    rotation twist's x and y in that frame), from ``covariance`` (the free parameters',
    e.g. :attr:`Uncertainty.covariance`, which carries the measured noise model), else
    the white-noise covariance at ``sigma``."""
    from dhscope.identify.calibrate.solver import joint_terms

    layout = solution.layout
    free = np.flatnonzero(layout.free)
    cov = covariance_of(solution.normal, layout, sigma) if covariance is None else covariance
    out = np.zeros(len(joint_types))
    for j, jt in enumerate(joint_types):
        tilt = joint_terms(solution.state, layout, j, jt).jac[3:5, free]
        out[j] = math.sqrt(max(float(np.linalg.eigvalsh(tilt @ cov @ tilt.T)[-1]), 0.0))
    return out


def _flags(names: list[str], std: np.ndarray, free: np.ndarray, corr: np.ndarray) -> list[str]:
    out = []
    for k, (name, s) in enumerate(zip(names, std, strict=True)):
        if not free[k] or name.startswith(NUISANCE_PREFIX):
            continue
        angle = name.startswith(ANGLE_PREFIXES)
        if s > (UNDETERMINED_ANGLE if angle else UNDETERMINED_LENGTH):
            bound = (
                f"{math.degrees(UNDETERMINED_ANGLE):g} deg"
                if angle
                else f"{UNDETERMINED_LENGTH:g} m"
            )
            out.append(f"{name} not determined by the data: std over {bound}")
        elif angle and s > BARELY_ANGLE:
            out.append(f"{name} barely determined: std {math.degrees(s):.3f} deg")
        elif not angle and s > BARELY_LENGTH:
            out.append(f"{name} barely determined: std {s * 1e3:.3f} mm")
    fn = [n for n, f in zip(names, free, strict=True) if f]
    iu = np.argwhere(np.triu(np.abs(corr) > STRONG_CORRELATION, 1))
    for a, b in iu:
        if fn[a].startswith(NUISANCE_PREFIX) or fn[b].startswith(NUISANCE_PREFIX):
            continue
        out.append(
            f"{fn[a]} and {fn[b]} correlated {corr[a, b]:+.4f}: the data barely tell them apart"
        )
    return out


def _second_order_flags(
    second_order: tuple[str, ...], std: np.ndarray, names: list[str]
) -> list[str]:
    """The directions the recording pose shows only at second order (see
    identify.refine.exact_curvature and likelihood_curvature), by their leading parameter."""
    out = []
    for name in second_order:
        s = float(std[names.index(name)])
        size = (
            f"{math.degrees(s):.3f} deg" if name.startswith(ANGLE_PREFIXES) else f"{s * 1e3:.3f} mm"
        )
        out.append(
            f"{name} is seen only at second order from this recording pose (the sweeps' "
            f"circles all run along it, as for a tracked point in line with parallel axes): "
            f"std {size} from the cost's exact curvature or profile, not Gaussian: the mirrored "
            "value may fit as well. Record from a bent pose to determine it"
        )
    return out


def noise_estimate(solution: Solution, problem: Problem) -> float:
    """The noise standard deviation (m) a refinement's residuals show, per coordinate,
    corrected for the free parameters (the residual sum over m - p degrees of freedom).

    Args:
        solution: The refined problem.
        problem: Its data.
    """
    p = int(solution.layout.free.sum())
    m = 2 * problem.samples
    if solution.loss == "linear":
        return math.sqrt(solution.normal.ssr / max(m - p, 1))
    # Outliers would inflate the plain estimate, and weights bias a weighted one
    # low: the residual components' median absolute deviation is robust to both.
    raw = robust_scale(solution.state, solution.layout, problem) / ROBUST_SCALE_SIGMAS
    return raw * math.sqrt(m / max(m - p, 1))


def uncertainty(
    solution: Solution,
    problem: Problem,
    home: np.ndarray,
    *,
    sigma: float | None = None,
    q: np.ndarray | None = None,
    fk: bool = True,
    noise_free: bool = False,
) -> Uncertainty:
    """The uncertainty of a refinement.

    Args:
        solution: The refined problem.
        problem: Its data (per-joint sample counts).
        home: Recording pose (rad, m).
        sigma: Noise standard deviation to use (plan: the tracker's); default the
            estimate from the residuals.
        q: Configurations for the predicted FK error (default random ones).
        fk: Predict the FK error (else its fields are NaN).
        noise_free: The data are a plan's noise-free simulation: the checks for
            directions seen only at second order take the cost a recording at noise
            ``sigma`` would have (see identify.refine.likelihood_curvature).
    """
    layout, normal = solution.layout, solution.normal
    free = layout.free
    est = noise_estimate(solution, problem)
    noise_joint = tuple(
        math.sqrt(s / max(2 * len(pts), 1))
        for s, pts in zip(normal.ssr_joint, problem.points, strict=True)
    )
    sig = est if sigma is None else sigma
    h, widened = likelihood_curvature(solution, problem, sig, noise_free=noise_free)
    normal = replace(normal, h=h)
    cov = covariance_of(normal, layout, sig)
    cov_white = cov
    kind: NoiseKind = "white"
    joints: tuple[JointNoise, ...] = ()
    h_inverse = None  # H^-1, computed once where the held pose or the noise model needs it
    share = None
    if layout.pose_weight is not None:
        # The random effect's share of the covariance: sigma^2 H^-1 (prior) H^-1; the
        # rest is the noise's, the covariance given the sweeps' poses.
        h_inverse = covariance_of(normal, layout, 1.0)
        pose = np.flatnonzero(free) >= layout.pose_start
        weight = layout.pose_weight[np.flatnonzero(free)[pose] - layout.pose_start]
        share = sig**2 * (h_inverse[:, pose] * weight) @ h_inverse[pose, :]
    cov_ar1 = None
    runs = 0
    if sigma is None and solution.loss == "linear":
        # A recording: its residuals say whether white noise describes it.
        joints = measure_noise(solution, problem)
        if needs_correlated_model(joints):
            kind = "ar1"
            if h_inverse is None:
                h_inverse = covariance_of(normal, layout, 1.0)
            sums = sandwich_sums(solution, problem, joints)
            cov = cov_ar1 = sandwich_covariance(cov_white, h_inverse, sums, layout, sig)
            # The fit's own H^-1 (not widened), the same one unless a direction was.
            widened_h = normal.h is not solution.normal.h
            fit_inverse = covariance_of(solution.normal, layout, 1.0) if widened_h else h_inverse
            jack = block_jackknife(solution, problem, fit_inverse)
            if jack is not None:
                # What the fit absorbed (and the residuals cannot show) counts too; added
                # as the AR(1) sandwich is, as the excess over the white covariance.
                meat, runs = jack
                cov_jack = sandwich_covariance(cov_white, h_inverse, (meat, sums[1]), layout, sig)
                cov = loewner_upper_bound(cov, cov_jack)
    cov_within = cov
    if share is not None:
        vals, vecs = np.linalg.eigh(0.5 * ((cov - share) + (cov - share).T))
        # The noise's share is a covariance: a direction the profile likelihood widened
        # (not by the prior) may leave it a little indefinite; those parts are clipped.
        cov_within = (vecs * np.maximum(vals, 0.0)) @ vecs.T
    std = np.zeros(layout.size)
    std[free] = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sd = std[free]
    corr = cov / np.where(sd > 0, sd, 1.0)[:, None] / np.where(sd > 0, sd, 1.0)[None, :]
    idx = np.flatnonzero(free)
    sub = normal.h[np.ix_(idx, idx)]
    dd = np.sqrt(np.maximum(np.diag(sub), 1e-300))
    eig = np.linalg.eigvalsh(sub / dd[:, None] / dd[None, :])
    cond = math.sqrt(eig[-1] / eig[0]) if eig[0] > 0 else math.inf
    names = layout.names()
    qq = random_configurations(problem.joint_types) if q is None else q
    fk_rms, fk_p95 = (
        predicted_fk_error(solution.state, layout, cov, problem.joint_types, home, qq)
        if fk
        else (math.nan, math.nan)
    )
    fk_white = (
        predicted_fk_error(solution.state, layout, cov_white, problem.joint_types, home, qq)[0]
        if fk and kind == "ar1"
        else fk_rms
    )
    fk_within = (
        predicted_fk_error(solution.state, layout, cov_within, problem.joint_types, home, qq)[0]
        if fk and cov_within is not cov
        else fk_rms
    )
    fk_ar1 = (
        predicted_fk_error(solution.state, layout, cov_ar1, problem.joint_types, home, qq)[0]
        if fk and cov_ar1 is not None and cov_ar1 is not cov
        else (fk_rms if cov_ar1 is not None else math.nan)
    )
    noise_model = NoiseModel(
        kind,
        joints,
        fk_white,
        tuple(noise_warnings(joints)),
        fk_rms_ar1=fk_ar1,
        jackknife_runs=runs,
    )
    # Led by the solver's Newton directions or widened by their profile likelihood.
    second_order = tuple(dict.fromkeys((*solution.weak, *widened)))
    return Uncertainty(
        noise=est,
        noise_joint=noise_joint,
        names=tuple(names),
        std=std,
        free=free.copy(),
        covariance=cov,
        correlation=corr,
        condition_number=cond,
        flags=tuple(_flags(names, std, free, corr) + _second_order_flags(second_order, std, names)),
        fk_rms=fk_rms,
        fk_p95=fk_p95,
        second_order=second_order,
        noise_model=noise_model,
        fk_rms_within=fk_within,
    )


__all__ = [
    "BARELY_ANGLE",
    "BARELY_LENGTH",
    "FK_CONFIGURATIONS",
    "NUISANCE_PREFIX",
    "STRONG_CORRELATION",
    "UNDETERMINED_ANGLE",
    "UNDETERMINED_LENGTH",
    "Uncertainty",
    "axis_direction_std",
    "covariance_of",
    "noise_estimate",
    "predicted_fk_error",
    "random_configurations",
    "scaled_inverse",
    "uncertainty",
]
