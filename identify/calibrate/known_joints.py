"""The classic calibration when every sample's joint values are known (a joint log).

Mooring, Roth and Driels' known-joint-value calibration: sample k is the tracked point
``base . A_1(q_k1) .. A_n(q_kn) . t`` plus noise, with every ``q_k`` read from the
robot's joint log at the sample's time, so each sample gives three equations and no
unknown of its own (Hollerbach and Wampler's calibration index C = 3 - 0 = 3; the sweep
model of :mod:`identify.calibrate.solver`, which eliminates the moving joint's unknown
value, has C = 3 - 1 = 2, and uses neither the joint values' scale nor their zero).
Least squares on the 3D residuals is the maximum-likelihood estimate of the base, the DH
rows with their joint offsets (theta of a revolute row, d of a prismatic one), the
tracked point in frame n and the offset between the log's clock and the tracker's (the
split aligns the first motions, which two speed thresholds see some samples apart).

The chain, its forward kinematics and its Jacobian are the refinement's
(:func:`identify.calibrate.solver.point_jacobian`: the same rows, the same base twist),
and so is the gauge (:func:`identify.calibrate.solver.gauge_layout`, the layout the
sweep refinement used, plus any direction these samples leave undetermined). The
uncertainty is the Jacobian's, under white noise, or under the AR(1) model of
:mod:`identify.calibrate.noise_model` per sweep and coordinate when the residuals are
correlated along the sweeps (the sandwich ``H^-1 J^T Sigma J H^-1``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dhscope.identify.calibrate.noise_model import (
    WARN_FACTOR,
    ar1_factor,
    ar1_weighted_gram,
    series_ar1,
)
from dhscope.identify.calibrate.solver import (
    PREDICTED_DROP_TOLERANCE,
    ChainState,
    Layout,
    apply_step,
    hold_null_directions,
    physical_scale,
    point_jacobian,
    point_world,
    table_from_state,
)
from dhscope.identify.calibrate.uncertainty import (
    predicted_fk_error,
    random_configurations,
    scaled_inverse,
)
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.io.recording import JointLog, Recording

if TYPE_CHECKING:
    from scipy.interpolate import CubicSpline

Estimator = Literal["known-joints", "sweep-geometry"]
"""``known-joints``: every sample's joint values from the joint log (this module);
``sweep-geometry``: the sweeps' circles and lines, refined with the moving joint's
value eliminated (the paper's method and :mod:`identify.calibrate.refinement`)."""

ESTIMATOR_NAMES: dict[Estimator, str] = {
    "known-joints": "known joint values (Mooring-Roth-Driels)",
    "sweep-geometry": "sweep geometry",
}
"""How a report names each estimator."""

CALIBRATION_INDEX: dict[Estimator, int] = {"known-joints": 3, "sweep-geometry": 2}
"""Hollerbach and Wampler's calibration index C = p - q: equations per sample (3
coordinates of a point) minus the unknowns each sample brings (none with the joint
values known; the moving joint's value in the sweep model)."""

MAX_ITERATIONS = 50
"""Gauss-Newton (Levenberg-Marquardt) iterations: a start from the sweep refinement
needs 3-5; a clock offset off by a tenth of a second a few more."""

STEP_TOLERANCE = 1e-11
"""Converged when no parameter moves more than this (m, rad or s): far below any
tracker's noise, so a noise-free take ends exact (the tests ask for 1 um)."""

COST_TOLERANCE = 1e-15
"""... or when the cost falls by less than this fraction of itself (rounding)."""

INITIAL_DAMPING = 1e-6
"""Levenberg-Marquardt's first damping, relative to the normal matrix's diagonal: a
start from the sweep refinement is close, so nearly Gauss-Newton."""

MAX_DAMPING = 1e12
"""Damping beyond which no step lowers the cost: stop (at a minimum up to rounding)."""

MAX_SAMPLES = 40_000
"""Samples fitted at most (evenly strided beyond): the Jacobian is built whole, 3 rows
of ~40 columns per sample plus the chain's products (~4 kB per sample), so 40,000
samples hold ~200 MB; a longer take adds nothing the strided samples do not say."""

TRUST_FACTOR = 2.0
"""The joint values are used only when the fit explains the samples within this factor
of the noise the sweep model measures (per coordinate): both estimate the same tracker
noise (within a few per cent on a take), so twice it means the joint values do not
describe the samples (another robot's log, degrees read as radians, a clock that
drifts) and the sweep geometry is kept, with a warning."""

TRUST_FLOOR = 1e-6
"""...of at least this noise (m): a noise-free simulation's sweeps fit to rounding
(1e-15 m) while its log, written to 9 decimals, leaves nanometres; 1 um is below any
tracker's noise and far above such rounding."""

MIN_MOVING_RATE = 1e-9
"""Joint speeds (rad/s, m/s) below this are still: the clock offset is undetermined
by a take in which nothing moves."""

ROUNDING_RESIDUAL = 1e-9
"""Residual RMS (m) below which a take is noise-free (explained to rounding: a log written
to 9 decimals leaves ~0.1 nm; the best laser tracker is a thousand times noisier):
its residuals' correlation is that of rounding, so the white model is kept, unwarned."""


@dataclass(frozen=True)
class KnownJointSamples:
    """The samples of a take with every joint's value known, in time order per sweep."""

    points: np.ndarray
    """(M, 3) tracked point (m, base frame)."""
    times: np.ndarray
    """(M,) sample times on the take's clock (s)."""
    sweep: np.ndarray
    """(M,) 0-based joint whose sweep each sample is in."""
    log: JointLog
    """The joint log, its times on the take's clock (the split's alignment)."""
    strided: int = 1
    """Every ``strided``-th sample was kept (see MAX_SAMPLES)."""

    @cached_property
    def _spline(self) -> CubicSpline:
        # scipy on first use only: an identification without a joint log never loads it.
        from scipy.interpolate import CubicSpline

        return CubicSpline(self.log.times, self.log.values, axis=0)

    def joint_values(self, clock: float) -> tuple[np.ndarray, np.ndarray]:
        """(M, n) joint values at the samples and their derivatives with respect to
        ``clock``, with the log's clock moved by ``clock`` seconds (the log's sample at
        time t is read at t + clock).

        Read from a cubic spline through the log: a controller logs slower than a
        tracker samples (a ROS driver at 50 Hz under a 100 Hz tracker), and linear
        interpolation between its samples is off by ``q'' h^2 / 8`` (0.1 mrad at 20 ms
        and 2 rad/s^2: 0.05 mm at half a metre); the spline's error is ``h^4`` small.
        Outside the log, its end values."""
        lt = self.log.times
        t = np.clip(self.times - clock, lt[0], lt[-1])
        inside = ((self.times - clock) >= lt[0]) & ((self.times - clock) <= lt[-1])
        q = self._spline(t)
        rate = self._spline(t, 1) * inside[:, None]
        return q, -rate


def known_joint_samples(
    recording: Recording, outliers: tuple[np.ndarray, ...] = ()
) -> KnownJointSamples | None:
    """The samples of a recording whose every sample has its joint values (a take split
    by a joint log: ``--joint-log``, a take folder's log, a ROS bag's joint states);
    None otherwise (per-joint files, a take split by its motion, edited sweeps).

    Args:
        recording: The recording as split (its sweeps and the aligned log).
        outliers: Per joint, the samples its fit set aside (left out here too).
    """
    log = recording.sample_joint_log
    if log is None or any(jr.times is None for jr in recording.joints):
        return None
    if log.values.shape[1] != recording.n_joints:
        return None
    # A spline needs increasing times: a bag's stamps may repeat (or come out of order).
    times_log, first = np.unique(log.times, return_index=True)
    if len(times_log) < 2:
        return None
    log = replace(log, times=times_log, values=log.values[first])
    pts, times, sweep = [], [], []
    for j, jr in enumerate(recording.joints):
        assert jr.times is not None
        keep = _not_in(jr.points, outliers[j] if j < len(outliers) else np.empty((0, 3)))
        pts.append(jr.points[keep])
        times.append(np.asarray(jr.times, float)[keep])
        sweep.append(np.full(int(keep.sum()), j))
    points = np.concatenate(pts)
    stride = max(1, -(-len(points) // MAX_SAMPLES))
    return KnownJointSamples(
        points[::stride],
        np.concatenate(times)[::stride],
        np.concatenate(sweep)[::stride],
        log,
        stride,
    )


def _not_in(points: np.ndarray, excluded: np.ndarray) -> np.ndarray:
    """(N,) True where a row of ``points`` is not a row of ``excluded`` (exact copies)."""
    if len(excluded) == 0:
        return np.ones(len(points), bool)

    def rows(a: np.ndarray) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=float)
        return a.view(np.dtype((np.void, a.dtype.itemsize * 3))).ravel()

    return ~np.isin(rows(points), rows(excluded))


@dataclass(frozen=True)
class JointResidualNoise:
    """What one sweep's residuals (x, y, z, in time order) say of the noise."""

    joint: int
    """1-based joint whose sweep it is."""
    samples: int
    scale: tuple[float, float, float]
    """Standard deviation of each coordinate's residual (m)."""
    lag1: tuple[float, float, float]
    """Lag-1 autocorrelation of each coordinate along the sweep, as measured."""
    rho: tuple[float, float, float]
    """The AR(1) lag-1 used (0 where not significant; noise_model.series_ar1)."""
    std_factor: float
    """``sqrt((1 + rho) / (1 - rho))`` of the most correlated coordinate."""


@dataclass(frozen=True)
class KnownJointCalibration:
    """What the known-joint-value calibration found."""

    table: DHTable
    """The calibrated DH table (robot joint values; theta / d carry the joint offsets)."""
    tracked_point: np.ndarray
    """(3,) the tracked point in frame n (m)."""
    clock_offset: float
    """Seconds the joint log's clock was moved against the split's alignment."""
    clock_offset_std: float
    residual_rms: float
    """RMS over every coordinate of every sample (m)."""
    initial_residual_rms: float
    """The same for the start (the sweep estimator's table, the split's alignment)."""
    sweep_noise: float
    """The noise per coordinate the sweep model measures on the same recording (m)."""
    samples: int
    strided: int
    """Every ``strided``-th sample was fitted (1: all)."""
    iterations: int
    converged: bool
    names: tuple[str, ...]
    """Parameter names (the refinement's layout, then ``clock``)."""
    std: np.ndarray
    """(P + 1,) standard deviations (m, rad, s); 0 where held."""
    held: tuple[str, ...]
    """Parameters held (the gauge, and what these samples leave undetermined)."""
    noise_kind: Literal["white", "ar1"]
    """What the std assumes: independent white noise, or AR(1) along each sweep."""
    noise: tuple[JointResidualNoise, ...]
    fk_rms: float
    """Predicted FK error of the tracked point over random configurations, RMS (m)."""
    fk_p95: float
    condition_number: float
    """Of the identification Jacobian of the chain's free parameters, angles counted as
    displacements at the take's reach (solver.physical_scale)."""
    observability: float
    """Borm and Menq's index O1: the geometric mean of that Jacobian's singular values
    over sqrt(samples) (dimensionless: metres of sample displacement per metre of
    parameter error, angles counted at the take's reach); larger is better."""
    fk_change_rms: float
    """Tracked-point distance between this chain and the sweep estimator's over random
    configurations (m)."""
    fk_change_max: float
    state: ChainState
    layout: Layout
    warnings: tuple[str, ...]

    @property
    def calibration_index(self) -> int:
        """Hollerbach's calibration index of the known-joint model (see CALIBRATION_INDEX)."""
        return CALIBRATION_INDEX["known-joints"]

    def std_of(self, name: str) -> float:
        return float(self.std[self.names.index(name)])

    def row_std(self, i: int) -> dict[str, float]:
        """Standard deviations of row i (1-based): a, alpha, d, theta (m, rad)."""
        return {k: self.std_of(f"{k}{i}") for k in ("a", "alpha", "d", "theta")}

    def document(self) -> dict[str, Any]:
        """The JSON document's ``known_joints`` block (SI)."""
        return {
            "residual_rms": self.residual_rms,
            "initial_residual_rms": self.initial_residual_rms,
            "sweep_noise": self.sweep_noise,
            "samples": self.samples,
            "strided": self.strided,
            "iterations": self.iterations,
            "converged": bool(self.converged),
            "clock_offset": self.clock_offset,
            "clock_offset_std": self.clock_offset_std,
            "held": list(self.held),
            "noise_model": self.noise_kind,
            "noise_joint": [
                {
                    "joint": jn.joint,
                    "samples": jn.samples,
                    "scale": list(jn.scale),
                    "lag1": list(jn.lag1),
                    "rho": list(jn.rho),
                    "std_factor": jn.std_factor,
                }
                for jn in self.noise
            ],
            "calibration_index": self.calibration_index,
            "condition_number": self.condition_number,
            "observability": self.observability,
            "fk_change": {"rms": self.fk_change_rms, "max": self.fk_change_max},
            "base_std": {k: self.std_of(f"base.{k}") for k in ("tx", "ty", "tz", "rx", "ry", "rz")},
            "tracked_point_std": [self.std_of(f"point.{c}") for c in "xyz"],
        }

    def text_lines(self) -> list[str]:
        """The text report's section (mm, ms)."""
        strided = f", every {self.strided}th" if self.strided > 1 else ""
        return [
            "",
            f"known joint values ({self.samples} samples{strided}, {self.iterations} iterations"
            f"{'' if self.converged else ', NOT converged'}): residual RMS per coordinate "
            f"{self.initial_residual_rms * 1e3:.4f} -> {self.residual_rms * 1e3:.4f} mm (the "
            f"sweeps' noise {self.sweep_noise * 1e3:.4f} mm)",
            f"  joint log clock moved by {self.clock_offset * 1e3:.3f} ± "
            f"{self.clock_offset_std * 1e3:.3f} ms from the split's alignment",
            f"  tracked point moved from the sweep estimate: RMS {self.fk_change_rms * 1e3:.4f} "
            f"mm, max {self.fk_change_max * 1e3:.4f} mm over random configurations",
            f"  predicted FK error of the tracked point: RMS {self.fk_rms * 1e3:.4f} mm, 95 % "
            f"{self.fk_p95 * 1e3:.4f} mm ({self.noise_kind} noise); condition number "
            f"{self.condition_number:.1f}, observability index {self.observability:.4f}",
        ]


def _offset_columns(layout: Layout, joint_types: str) -> list[int]:
    """Per joint, the parameter its value adds to (theta for R, d for P)."""
    return [layout.row(i, "theta" if jt == "R" else "d") for i, jt in enumerate(joint_types)]


def _evaluate(
    state: ChainState,
    layout: Layout,
    samples: KnownJointSamples,
    clock: float,
    home: np.ndarray,
    joint_types: str,
    jacobian: bool = True,
) -> tuple[np.ndarray, np.ndarray | None]:
    """Residuals (M, 3) and, when asked, their Jacobian (M, 3, P + 1; the last column the
    clock offset's)."""
    q, rate = samples.joint_values(clock)
    if not jacobian:
        return point_world(state, q - home, joint_types) - samples.points, None
    point, jac = point_jacobian(state, layout, q - home, joint_types)
    cols = _offset_columns(layout, joint_types)
    clock_col = np.einsum("mcj,mj->mc", jac[:, :, cols], rate)
    return point - samples.points, np.concatenate([jac, clock_col[..., None]], axis=2)


def calibrate_known_joints(
    samples: KnownJointSamples,
    state: ChainState,
    layout: Layout,
    joint_types: str,
    home: np.ndarray,
    *,
    sweep_noise: float,
) -> KnownJointCalibration:
    """The known-joint-value calibration from a start (the sweep estimator's chain).

    Args:
        samples: The samples and the aligned joint log.
        state: The start: the chain at the recording pose (solver.ChainState).
        layout: Its gauge (the sweep refinement's: solver.gauge_layout and its holds).
        joint_types: R/P per joint.
        home: Recording pose (rad, m): the chain's rows include it.
        sweep_noise: The noise per coordinate the sweep model measured (m), for
            TRUST_FACTOR's check.
    """
    home = np.asarray(home, float)
    start = state
    m = len(samples.points)
    size = layout.size + 1
    res, jac = _evaluate(state, layout, samples, 0.0, home, joint_types)
    assert jac is not None
    initial_ssr = float((res**2).sum())
    moving = np.abs(samples.joint_values(0.0)[1]).max() > MIN_MOVING_RATE
    # Hold what the samples do not see, in displacement units (as the refinement does),
    # angles at the take's reach (as the figures below count them).
    h_full = np.einsum("mcp,mcq->pq", jac[:, :, :-1], jac[:, :, :-1])
    reach = float(np.linalg.norm(samples.points - samples.points.mean(axis=0), axis=1).max())
    layout, extra_held = hold_null_directions(layout, h_full, reach=max(reach, 1e-9))
    free = np.append(layout.free, moving)
    idx = np.flatnonzero(free)
    clock = 0.0
    ssr, lam, converged, iterations = initial_ssr, INITIAL_DAMPING, False, 0
    while iterations < MAX_ITERATIONS:
        iterations += 1
        jf = jac[:, :, idx].reshape(3 * m, -1)
        r = res.reshape(-1)
        h, g = jf.T @ jf, jf.T @ r
        accepted = False
        while lam <= MAX_DAMPING:
            step_free = np.linalg.solve(h + lam * np.diag(np.diag(h)), -g)
            step = np.zeros(size)
            step[idx] = step_free
            trial = apply_step(state, layout, step[:-1])
            # With its Jacobian: a start this close accepts nearly every step.
            t_res, t_jac = _evaluate(trial, layout, samples, clock + step[-1], home, joint_types)
            t_ssr = float((t_res**2).sum())
            if t_ssr <= ssr:
                accepted = True
                break
            lam *= 10.0
        if not accepted:
            converged = True  # no step lowers the cost: at the minimum up to rounding
            break
        small = float(np.abs(step_free).max()) < STEP_TOLERANCE
        flat = ssr - t_ssr <= COST_TOLERANCE * ssr
        # The step taken moved no parameter by more than 1 % of its std (as the
        # refinement's solver stops: PREDICTED_DROP_TOLERANCE).
        flat |= float(step_free @ h @ step_free) < PREDICTED_DROP_TOLERANCE * t_ssr / (3 * m)
        state, clock, ssr = trial, clock + float(step[-1]), t_ssr
        lam = max(lam / 10.0, 1e-12)
        res, jac = t_res, t_jac
        assert jac is not None
        if small or flat:
            converged = True
            break
    jf3 = jac[:, :, idx]
    jf = jf3.reshape(3 * m, -1)
    h = jf.T @ jf
    h_inv = scaled_inverse(h)
    dof = max(3 * m - len(idx), 1)
    sigma2 = ssr / dof
    noise = _sweep_noise(res, samples, dof / (3 * m))
    rounding = math.sqrt(ssr / (3 * m)) < ROUNDING_RESIDUAL
    correlated = not rounding and any(r > 0 for jn in noise for r in jn.rho)
    if correlated:
        meat = np.zeros_like(h)
        for jn in noise:
            rows = samples.sweep == jn.joint - 1
            for c in range(3):
                meat += jn.scale[c] ** 2 * ar1_weighted_gram(jf3[rows, c, :].T, jn.rho[c])
        cov = h_inv @ meat @ h_inv
        cov = 0.5 * (cov + cov.T)
    else:
        cov = sigma2 * h_inv
    std = np.zeros(size)
    std[idx] = np.sqrt(np.maximum(np.diag(cov), 0.0))
    names = (*layout.names(), "clock")
    # Figures of the identification Jacobian of the chain's parameters (the clock is
    # the log's, not the robot's), angles scaled to displacements at the take's reach.
    chain_idx = np.flatnonzero(layout.free)
    units = physical_scale(layout, max(reach, 1e-9))[chain_idx]
    sv = np.linalg.svd(jac[:, :, chain_idx].reshape(3 * m, -1) * units[None, :], compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    observability = float(np.exp(np.log(np.maximum(sv, 1e-300)).mean()) / math.sqrt(m))
    n_chain = int(layout.free.sum())
    cov_chain = cov[:n_chain, :n_chain]
    q_rand = random_configurations(joint_types)
    fk_rms, fk_p95 = predicted_fk_error(state, layout, cov_chain, joint_types, home, q_rand)
    change = np.linalg.norm(
        point_world(state, q_rand - home, joint_types)
        - point_world(start, q_rand - home, joint_types),
        axis=1,
    )
    warnings: list[str] = []
    if not converged:
        warnings.append(f"did not converge in {iterations} iterations")
    if extra_held:
        warnings.append("not determined by the joint values, held: " + ", ".join(extra_held))
    for jn in noise:
        if correlated and jn.std_factor > WARN_FACTOR:
            worst = int(np.argmax(jn.rho))
            warnings.append(
                f"residuals along joint {jn.joint} are correlated, lag-1 "
                f"{jn.lag1[worst]:.2f} ({'xyz'[worst]}): the white-noise std would understate "
                f"the uncertainty about {jn.std_factor:.1f}x (AR(1) used)"
            )
    rms = math.sqrt(ssr / (3 * m))
    return KnownJointCalibration(
        table=table_from_state(state, joint_types, home),
        tracked_point=state.point.copy(),
        clock_offset=clock,
        clock_offset_std=float(std[-1]),
        residual_rms=rms,
        initial_residual_rms=math.sqrt(initial_ssr / (3 * m)),
        sweep_noise=sweep_noise,
        samples=m,
        strided=samples.strided,
        iterations=iterations,
        converged=converged,
        names=names,
        std=std,
        held=tuple(nm for nm, f in zip(names, free, strict=True) if not f),
        noise_kind="ar1" if correlated else "white",
        noise=noise,
        fk_rms=fk_rms,
        fk_p95=fk_p95,
        condition_number=cond,
        observability=observability,
        fk_change_rms=math.sqrt(float((change**2).mean())),
        fk_change_max=float(change.max()),
        state=state,
        layout=layout,
        warnings=tuple(warnings),
    )


def _sweep_noise(
    res: np.ndarray, samples: KnownJointSamples, dof: float
) -> tuple[JointResidualNoise, ...]:
    """Per sweep, each coordinate's residual scale (with the degrees-of-freedom factor
    ``dof`` = (3M - F) / 3M, so that white noise gives the white covariance) and AR(1)."""
    out = []
    for j in np.unique(samples.sweep):
        r = res[samples.sweep == j]
        n = len(r)
        fits = [series_ar1(r[:, c]) for c in range(3)]
        scale = [math.sqrt(float(r[:, c] @ r[:, c]) / max(n, 1) / dof) for c in range(3)]
        rho = [f[2] for f in fits]
        out.append(
            JointResidualNoise(
                joint=int(j) + 1,
                samples=n,
                scale=(scale[0], scale[1], scale[2]),
                lag1=(fits[0][0], fits[1][0], fits[2][0]),
                rho=(rho[0], rho[1], rho[2]),
                std_factor=ar1_factor(max(rho), n),
            )
        )
    return tuple(out)


def distrust(cal: KnownJointCalibration) -> str | None:
    """Why the joint values are not used (see TRUST_FACTOR), or None when they are."""
    if cal.residual_rms <= TRUST_FACTOR * max(cal.sweep_noise, TRUST_FLOOR):
        return None
    return (
        f"joint values not used: with them the samples are {cal.residual_rms * 1e3:.4f} mm "
        f"RMS off the chain, {cal.residual_rms / max(cal.sweep_noise, 1e-300):.1f}x the noise the "
        f"sweeps show ({cal.sweep_noise * 1e3:.4f} mm): is the joint log this take's, in "
        "radians (metres), on a steady clock? The sweep geometry is kept"
    )


def describe_estimator(estimator: Estimator) -> str:
    """The estimator's name and calibration index, one line for a report."""
    return (
        f"estimator: {ESTIMATOR_NAMES[estimator]}, calibration index {CALIBRATION_INDEX[estimator]}"
    )


__all__ = [
    "CALIBRATION_INDEX",
    "ESTIMATOR_NAMES",
    "MAX_SAMPLES",
    "TRUST_FACTOR",
    "TRUST_FLOOR",
    "Estimator",
    "JointResidualNoise",
    "KnownJointCalibration",
    "KnownJointSamples",
    "calibrate_known_joints",
    "describe_estimator",
    "distrust",
    "known_joint_samples",
]
