"""Axis signs the positions cannot settle: from a joint log, a nominal, or refused.

A joint's positive direction comes from its motion: the longest one-way sweep is taken
as positive (:func:`identify.fits.longest_sweep`). A take that goes out and back by
equal amounts (home -> +60 deg -> home) has two such sweeps, opposite ways: which one
was positive is not in the positions, and a wrong guess reverses the joint (hundreds of
mm at the end effector). Such a sign is settled, in this order, by

1. the joint's own values (a joint log: :func:`identify.fits.sign_by_joint_values`,
   done in the fit);
2. a nominal (a robot, a nominal table, a URDF): the nominal's axes at the recording
   pose are moved as one rigid body onto the measured axes, for every choice of the
   unsettled signs; the choice the nominal fits is taken when the other sign of each
   joint fits clearly worse (both misfits are reported);
3. nothing: the identification is refused in one line naming the joints and what
   settles them, unless the user accepts the guess (then a top-level warning says so).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from dhscope.identify.errors import InputError
from dhscope.identify.geometry.fits import (
    ANGLE_SAMPLES,
    SWEEP_HYSTERESIS,
    AxisFit,
    JointAxis,
    joint_coordinate,
    longest_sweep,
)
from dhscope.identify.io.recording import as_joint_type

LINE_DISTANCE_SCALE = 0.1
"""Metres of distance between a nominal axis and a measured one that weigh like one
radian between their directions: an arm's axes are some 0.1-1 m apart, so a nominal
of the right robot misfits by millimetres and milliradians, a reversed axis by ~2 rad."""

NOMINAL_AGREEMENT = 0.2
"""The nominal's axes, moved as one onto the measured ones, must fit within this RMS
misfit per axis (rad; distances counted per :data:`LINE_DISTANCE_SCALE`): beyond it
(11 deg, or 20 mm) the nominal is not this robot at this pose, and settles nothing."""

SIGN_MARGIN = 0.4
"""A joint's sign follows the nominal when the best fit with the other sign misfits by
at least this much more (RMS per axis, as :data:`NOMINAL_AGREEMENT`): one reversed axis
of six that the rigid motion cannot absorb adds 2 / sqrt(6) = 0.8."""

MAX_UNSETTLED = 10
"""Most unsettled joints tried against the nominal (2^10 sign choices, each a small
least-squares fit; arms have at most 7 joints)."""

PARALLEL_RANK_TOL = 1e-6
"""Singular value under which the measured directions count as all parallel (unit
vectors: 1e-6 rad apart is parallel for any tracker)."""

PARALLEL_STARTS = 4
"""Starting turns (quarter turns) about the common direction when every axis is
parallel: the directions alone then leave that turn free."""

AMBIGUOUS_WARNING_MARK = "opposite ways"
"""The words of the fit's warning about equal opposite sweeps (:mod:`identify.fits`),
dropped once the sign is settled."""


@dataclass(frozen=True)
class SignNames:
    """How a front door spells what settles an axis sign, for the refusal."""

    joint_log: str
    """The joint log option (``--joint-log``)."""
    nominal: str
    """The nominal option (``--nominal``)."""
    robot: str
    """The robot option (``--robot``)."""
    accept: str
    """The option that accepts unsettled signs (``--accept-unsigned-axes``)."""


@dataclass(frozen=True)
class LineMisfit:
    """How well nominal axes, moved as one rigid body, lie on the measured axes."""

    cost: float
    """Half the sum of squared residuals (directions in rad, distances per scale)."""
    angle: float
    """RMS angle between the directions (rad)."""
    distance: float
    """RMS distance of the nominal's axis points from the measured revolute axes (m)."""

    def rms(self, n: int) -> float:
        """RMS misfit per axis (rad-equivalent)."""
        return math.sqrt(2.0 * self.cost / max(n, 1))


def sign_is_unsettled(fit: AxisFit) -> bool:
    """The positions cannot say which way the joint turned positively: its two longest
    one-way sweeps go opposite ways by similar amounts (and no joint log signed it)."""
    if fit.direction_source == "joint-log":
        return False
    if fit.sweep_ambiguous is not None:
        return fit.sweep_ambiguous  # the fit's own test, on the same samples
    noise = fit.rms_radial / fit.radius if fit.axis.joint_type == "R" else fit.rms_radial
    if not math.isfinite(noise):
        noise = 0.0
    sweep = longest_sweep(
        joint_coordinate(fit, sweep_samples(fit.points)), SWEEP_HYSTERESIS * noise
    )
    return sweep.ambiguous


def sweep_samples(points: np.ndarray) -> np.ndarray:
    """The samples the fit's own sweep test ran on (:func:`identify.fits.fit_circle`,
    :func:`identify.fits.fit_line`): every ``len // ANGLE_SAMPLES``-th and the last, so
    that the refusal and the fit's warning judge the same sweeps (and a million-sample
    joint costs 20,000 steps of the zigzag filter, not a million)."""
    stride = max(1, len(points) // ANGLE_SAMPLES)
    if stride == 1:
        return points
    kept = points[::stride]
    return kept if (len(points) - 1) % stride == 0 else np.vstack([kept, points[-1:]])


def reference_axes_of_poses(poses: np.ndarray, joint_types: str) -> tuple[JointAxis, ...]:
    """Joint axes 1..n of a DH chain from its frame poses 0..n (axis i is z of frame i-1)."""
    return tuple(
        JointAxis(as_joint_type(t), poses[i, :3, 3].copy(), poses[i, :3, 2].copy())
        for i, t in enumerate(joint_types)
    )


def _kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The proper rotation taking ``source`` directions closest to ``target``'s."""
    u, _, vt = np.linalg.svd(source.T @ target)
    flip = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    return vt.T @ np.diag([1.0, 1.0, flip]) @ u.T


def line_misfit(reference: Sequence[JointAxis], measured: Sequence[JointAxis]) -> LineMisfit:
    """The best rigid motion of the reference axes onto the measured ones, and its misfit.

    Directions must agree (signed); revolute axes must also coincide as lines (a
    prismatic axis may sit anywhere along its direction, so only its direction counts).
    """
    # Imported here: only takes with unsettled signs and a nominal pay for scipy.optimize.
    from scipy.optimize import least_squares
    from scipy.spatial.transform import Rotation

    ref_d = np.array([a.direction for a in reference], dtype=float)
    ref_p = np.array([a.point for a in reference], dtype=float)
    dirs = np.array([a.direction for a in measured], dtype=float)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pts = np.array([a.point for a in measured], dtype=float)
    revolute = np.array([a.joint_type == "R" for a in measured])
    projector = np.eye(3) - dirs[:, :, None] * dirs[:, None, :]  # onto each line's normal plane

    def residuals(x: np.ndarray, start: np.ndarray) -> np.ndarray:
        rot = Rotation.from_rotvec(x[:3]).as_matrix() @ start
        r_dir = ref_d @ rot.T - dirs
        off = np.einsum("nij,nj->ni", projector, ref_p @ rot.T + x[3:] - pts)
        off[~revolute] = 0.0
        return np.concatenate([r_dir.ravel(), off.ravel() / LINE_DISTANCE_SCALE])

    start0 = _kabsch(ref_d, dirs)
    # Directions in two or more directions fix the rotation (Kabsch, closed form): the
    # misfit of a wrong sign is then plain, and 2^k choices cost microseconds each. All
    # parallel, the turn about them is free: it is found by a small fit from four starts.
    parallel = np.linalg.matrix_rank(dirs, tol=PARALLEL_RANK_TOL) < 2
    starts = [start0]
    if parallel:
        axis = dirs[0]
        starts = [
            Rotation.from_rotvec(axis * k * math.pi / 2).as_matrix() @ start0
            for k in range(PARALLEL_STARTS)
        ]
    best: tuple[float, np.ndarray] | None = None
    for start in starts:
        mapped = ref_p @ start.T
        lhs = projector[revolute].sum(axis=0) if revolute.any() else np.eye(3)
        rhs = np.einsum("nij,nj->i", projector[revolute], (pts - mapped)[revolute])
        shift = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        x0 = np.concatenate([np.zeros(3), shift])
        if parallel:
            found = least_squares(residuals, x0, args=(start,), method="lm")
            r, cost = found.fun, float(found.cost)
        else:
            r = residuals(x0, start)
            cost = 0.5 * float(r @ r)
        if best is None or cost < best[0]:
            best = (cost, r)
    assert best is not None
    n = len(measured)
    r = best[1]
    r_dir = r[: 3 * n].reshape(n, 3)
    r_off = r[3 * n :].reshape(n, 3)[revolute] * LINE_DISTANCE_SCALE
    angle = float(np.sqrt(np.mean(np.sum(r_dir**2, axis=1))))
    distance = float(np.sqrt(np.mean(np.sum(r_off**2, axis=1)))) if len(r_off) else 0.0
    return LineMisfit(best[0], angle, distance)


def _flipped(fit: AxisFit, note: str) -> AxisFit:
    axis = fit.axis
    return replace(
        fit,
        axis=JointAxis(axis.joint_type, axis.point, -axis.direction),
        direction_source="nominal",
        notes=(*fit.notes, note),
        warnings=tuple(w for w in fit.warnings if AMBIGUOUS_WARNING_MARK not in w),
    )


def _kept(fit: AxisFit, note: str) -> AxisFit:
    return replace(
        fit,
        direction_source="nominal",
        notes=(*fit.notes, note),
        warnings=tuple(w for w in fit.warnings if AMBIGUOUS_WARNING_MARK not in w),
    )


def _joint_list(indices: Sequence[int]) -> str:
    numbers = [str(j + 1) for j in indices]
    return ("joint " if len(numbers) == 1 else "joints ") + ", ".join(numbers)


def _misfit_words(misfit: LineMisfit) -> str:
    return f"{math.degrees(misfit.angle):.2f} deg, {misfit.distance * 1e3:.1f} mm RMS"


def signs_from_reference(
    fits: Sequence[AxisFit],
    unsettled: Sequence[int],
    reference: Sequence[JointAxis],
    name: str = "the nominal",
) -> tuple[list[AxisFit], list[int], str]:
    """Settle the ``unsettled`` joints' signs (0-based) by the reference axes (``name``:
    what they are, for the notes: ``the nominal``, ``the URDF``).

    Returns:
        The fits (settled ones signed, with a note giving both misfits), the joints
        still unsettled, and why they are (empty when none is).
    """
    out = list(fits)
    n = len(fits)
    if len(reference) != n or not unsettled:
        return out, list(unsettled), f"{name} has another number of joints"
    if len(unsettled) > MAX_UNSETTLED:
        return out, list(unsettled), f"over {MAX_UNSETTLED} joints to try"
    base = [f.axis for f in fits]
    tried: dict[tuple[int, ...], LineMisfit] = {}
    for signs in itertools.product((1, -1), repeat=len(unsettled)):
        axes = list(base)
        for j, s in zip(unsettled, signs, strict=True):
            if s < 0:
                axes[j] = JointAxis(base[j].joint_type, base[j].point, -base[j].direction)
        tried[signs] = line_misfit(reference, axes)
    best_signs = min(tried, key=lambda s: tried[s].cost)
    best = tried[best_signs]
    if best.rms(n) > NOMINAL_AGREEMENT:
        return (
            out,
            list(unsettled),
            (
                f"{name}'s axes do not fit the measured ones either way (best "
                f"{_misfit_words(best)}): is it this robot, at these initial positions?"
            ),
        )
    left: list[int] = []
    for k, j in enumerate(unsettled):
        others = [m for s, m in tried.items() if s[k] != best_signs[k]]
        other = min(others, key=lambda m: m.cost)
        if other.rms(n) - best.rms(n) < SIGN_MARGIN:
            left.append(j)
            continue
        note = (
            f"positive direction from {name}'s axis ({name} fits "
            f"{_misfit_words(best)} with it, {_misfit_words(other)} with the other sign)"
        )
        out[j] = _flipped(fits[j], note) if best_signs[k] < 0 else _kept(fits[j], note)
    why = (
        f"{name} fits {_joint_list(left)} either way (within {SIGN_MARGIN} rad RMS)" if left else ""
    )
    return out, left, why


def settle_axis_signs(
    fits: Sequence[AxisFit],
    reference: Sequence[JointAxis] | None,
    *,
    reference_name: str = "the nominal",
    accept: bool,
    names: SignNames,
    sources: Sequence[str],
) -> tuple[tuple[AxisFit, ...], tuple[str, ...]]:
    """Every axis sign settled: by the positions, a joint log, the reference, or refused.

    Args:
        fits: The fits, signed by their motion (and joint values, where a log gave them).
        reference: The nominal's (or URDF's) joint axes at the recording pose, in its
            own base frame; None when there is none.
        reference_name: What the reference is, for the notes and the refusal.
        accept: Keep the guessed signs of unsettled joints (with a top-level warning).
        names: The front door's words for the options that settle a sign.
        sources: Per joint, the file its points came from (the refusal names the
            first unsettled joint's).

    Returns:
        The fits, and the top-level warnings (unsettled signs accepted).

    Raises:
        InputError: Joints whose sign nothing settles, and not accepted.
    """
    unsettled = [j for j, fit in enumerate(fits) if sign_is_unsettled(fit)]
    if not unsettled:
        return tuple(fits), ()
    out = list(fits)
    why = ""
    if reference is not None:
        out, unsettled, why = signs_from_reference(fits, unsettled, reference, reference_name)
        if not unsettled:
            return tuple(out), ()
    which = _joint_list(unsettled)
    problem = (
        f"{which}: which way is positive is not in the positions (the sweep goes out "
        "and back by similar amounts)" + (f"; {why}" if why else "")
    )
    if accept:
        return tuple(out), (
            f"{problem}: the longer sweep was taken as positive ({names.accept}), so "
            "those joints may be reversed (theta and the kinematics with them); a joint "
            "log or a nominal settles it",
        )
    settle = (
        f"give a joint log ({names.joint_log}), a take that goes one way first"
        if reference is not None
        else f"give a joint log ({names.joint_log}), a nominal ({names.nominal} or "
        f"{names.robot}), or a take that goes one way first"
    )
    raise InputError(
        f"{problem}: {settle}; or accept the guess ({names.accept})", sources[unsettled[0]]
    )


__all__ = [
    "LINE_DISTANCE_SCALE",
    "NOMINAL_AGREEMENT",
    "SIGN_MARGIN",
    "LineMisfit",
    "SignNames",
    "line_misfit",
    "reference_axes_of_poses",
    "settle_axis_signs",
    "sign_is_unsettled",
    "signs_from_reference",
]
