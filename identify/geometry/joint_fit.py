"""One joint's recording to its axis: outliers set aside, the circle or line fitted, the
direction taken from the end effector's orientation or signed by the joint log.

The fits themselves are :mod:`dhscope.identify.geometry.fits` (paper section II); the
orientation axis is :mod:`dhscope.identify.geometry.orientation`, which builds on those fits.
This module sits above both, so that neither imports the other's caller.

**Flagged joints.** An arc too short for its noise has no plane of its own
(:class:`identify.geometry.fits.ShortArcError`): the geometric step cannot fit that
joint, but the whole chain may, since every other joint's sweep and the tracked point
constrain it too. With a nominal (a robot, a nominal table, a URDF) and the
refinement on, such a joint is seeded instead of refused: the nominal's axes at the
recording pose are moved as one rigid body onto the other joints' fitted axes
(:func:`seed_directions`), the moved nominal axis gives the joint's direction, and its
own samples give the circle in the plane normal to it (:func:`fit_seeded`). The fit is
marked (``AxisFit.flagged``): only the refinement fits it, and its std says how little
is known. Without a nominal, with the refinement off, or under the paper's preset
(which refuses as the paper did), the refusal stands and says what would allow the
flagged answer (:func:`flag_blocker`, :func:`short_arc_refusal`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

import numpy as np

from dhscope.identify.errors import GeometryError
from dhscope.identify.geometry.conventions import CircleFit, Conventions, DirectionRule
from dhscope.identify.geometry.fits import (
    SWEEP_HYSTERESIS,
    AxisFit,
    JointAxis,
    ShortArcError,
    _circle_algebraic,
    _locus_distances,
    _plane_basis,
    fit_circle,
    fit_line,
    longest_sweep,
    robust_inliers,
    sign_by_joint_values,
)
from dhscope.identify.geometry.orientation import axis_from_orientations
from dhscope.identify.io.recording import JointType


def fit_joint(
    points: np.ndarray,
    joint_type: JointType,
    method: CircleFit = "algebraic",
    direction_rule: DirectionRule = "robust",
    source: str = "",
    *,
    robust: bool = True,
    joint_values: np.ndarray | None = None,
    orientations: np.ndarray | None = None,
    seed: np.ndarray | None = None,
) -> AxisFit:
    """Fit one joint's recording by its type (R: circle, P: line).

    Args:
        points: (N, 3) samples (m), in recording order.
        joint_type: R or P.
        method, direction_rule: As :func:`fit_circle`.
        source: Name for error messages.
        robust: Set aside outliers first (:func:`robust_inliers`); a recording
            without any fits exactly as without this.
        joint_values: (N,) the joint's own values per sample (a joint log): the
            axis is signed so that they increase positively about / along it.
        orientations: (N, 4) end-effector quaternions (x, y, z, w), base frame:
            a revolute axis's direction then comes from the relative rotations
            (:mod:`identify.orientation`), independent of the radius.
        seed: (3,) a revolute axis's direction to use when its arc is too short for
            its noise (:class:`ShortArcError`): the fit is then :func:`fit_seeded`'s,
            flagged; None: that refusal is raised.

    Raises:
        GeometryError: when what remains after the outliers cannot be fitted.
    """
    found = robust_inliers(points, joint_type) if robust else None
    kept = points
    if found is not None:
        mask = found[0]
        kept = points[mask]
        if len(kept) < 3:
            raise GeometryError(
                f"only {len(kept)} of {len(points)} samples lie on one "
                f"{'line' if joint_type == 'P' else 'circle'}: nothing left to fit",
                source,
            )
        joint_values = None if joint_values is None else np.asarray(joint_values)[mask]
        orientations = None if orientations is None else np.asarray(orientations)[mask]
    if joint_type == "P":
        fit = fit_line(kept, source, direction_rule)
    else:
        try:
            fit = fit_circle(kept, method, direction_rule, source)
        except ShortArcError as exc:
            if seed is None:
                raise
            fit = fit_seeded(kept, seed, exc.problem)
        else:
            if orientations is not None:
                fit = axis_from_orientations(fit, orientations)
    if joint_values is not None:
        fit = sign_by_joint_values(fit, joint_values)
    if found is not None:
        outliers = points[~found[0]]
        distance = _axis_distances(outliers, fit)
        note = _outlier_note(outliers, len(points), distance, found[1])
        fit = replace(fit, outliers=outliers, warnings=(note, *fit.warnings))
    return fit


def _axis_distances(points: np.ndarray, fit: AxisFit) -> np.ndarray:
    axis = fit.axis
    if axis.joint_type == "P":
        return _locus_distances(points, (axis.point, axis.direction))
    return _locus_distances(points, (axis.point, axis.direction, fit.radius))


def _outlier_note(outliers: np.ndarray, total: int, distance: np.ndarray, threshold: float) -> str:
    return (
        f"{len(outliers)} of {total} samples set aside as outliers "
        f"({distance.min() * 1e3:.1f}-{distance.max() * 1e3:.1f} mm off, median "
        f"{np.median(distance) * 1e3:.1f} mm; threshold {threshold * 1e3:.2f} mm)"
    )


SEED_AGREEMENT = math.radians(5.0)
"""The nominal's axes, moved as one rigid body onto the other joints' fitted axes,
must agree with them within this RMS angle to seed a joint: a nominal of this robot
at this pose agrees within a fraction of a degree; beyond 5 deg it is not this robot
(or not at these initial positions), and its axis would seed the refinement wrong."""

SEED_DISTANCE = 0.02
"""...and their revolute axes within this RMS distance (m): a real arm is within a few
millimetres of its datasheet, a wrong pose or robot tens of millimetres off."""

PARALLEL_RANK_TOL = 1e-6
"""Singular value under which the fitted directions count as all parallel (unit
vectors): the rotation about them is then left free, which moves no direction."""


def fit_seeded(points: np.ndarray, direction: np.ndarray, flagged: str) -> AxisFit:
    """A revolute joint's circle in the plane normal to a given ``direction`` (a seed).

    Its centre and radius from the points (the algebraic circle of their projection
    on that plane, through their centroid), its sign from the sweep (the longest
    one-way turn about the direction is positive, as :func:`fit_circle`'s robust
    rule). ``flagged``: why the joint's own plane could not be used (the refusal).
    """
    n = np.asarray(direction, dtype=float)
    n = n / np.linalg.norm(n)
    centroid = points.mean(axis=0)
    centred = points - centroid
    bu, bv = _plane_basis(n)
    u, v, w = centred @ bu, centred @ bv, centred @ n
    centre_uv, radius = _circle_algebraic([u], [v])
    du, dv = u - centre_uv[0], v - centre_uv[1]
    radial = np.sqrt(du * du + dv * dv) - radius
    rms_radial = float(np.sqrt(radial @ radial / len(points)))
    angles = np.unwrap(np.arctan2(dv, du))
    noise_angle = rms_radial / radius if radius > 0 else 0.0
    sweep = longest_sweep(angles, SWEEP_HYSTERESIS * noise_angle)
    if sweep.sign < 0:
        n = -n
    sigma = np.linalg.svd(centred, compute_uv=False)
    return AxisFit(
        axis=JointAxis("R", centroid + centre_uv[0] * bu + centre_uv[1] * bv, n),
        radius=radius,
        rms_radial=rms_radial,
        rms_plane=float(np.sqrt(w @ w / len(points))),
        span=float(angles.max() - angles.min()),
        samples=len(points),
        method="seeded",
        flatness=float(sigma[1] / sigma[2]) if sigma[2] > 0 else math.inf,
        points=points,
        notes=tuple(sweep.notes("deg", math.degrees)),
        direction_source="nominal",
        flagged=flagged,
    )


def _kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The proper rotation taking ``source`` directions closest to ``target``'s."""
    u, _, vt = np.linalg.svd(source.T @ target)
    flip = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    return vt.T @ np.diag([1.0, 1.0, flip]) @ u.T


def seed_directions(
    reference: Sequence[JointAxis],
    fitted: Mapping[int, JointAxis],
    missing: Sequence[int],
    source: str = "",
) -> dict[int, np.ndarray]:
    """The directions of the ``missing`` joints (0-based): the reference's axes (the
    nominal's at the recording pose, in its own base frame) moved as one rigid body onto
    the ``fitted`` joints' axes, which the reference must fit (:data:`SEED_AGREEMENT`,
    :data:`SEED_DISTANCE`).

    The rotation takes the reference directions onto the fitted ones (Kabsch); the
    translation then puts the reference's revolute axes closest to the fitted ones as
    lines (only distances across each line count).

    Raises:
        GeometryError: no fitted joint to place the reference by, or a reference that
            does not fit them (``source``: the first missing joint's file).
    """
    keys = sorted(fitted)
    if not keys:
        raise GeometryError("no other joint was fitted to place the nominal by", source)
    ref_d = np.array([reference[j].direction for j in keys], dtype=float)
    ref_d /= np.linalg.norm(ref_d, axis=1, keepdims=True)
    ref_p = np.array([reference[j].point for j in keys], dtype=float)
    dirs = np.array([fitted[j].direction for j in keys], dtype=float)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    pts = np.array([fitted[j].point for j in keys], dtype=float)
    rot = _kabsch(ref_d, dirs)
    angle = float(np.sqrt(np.mean(np.sum((ref_d @ rot.T - dirs) ** 2, axis=1))))
    revolute = np.array([fitted[j].joint_type == "R" for j in keys])
    distance = 0.0
    if revolute.sum() >= 2 and np.linalg.matrix_rank(dirs, tol=PARALLEL_RANK_TOL) >= 2:
        projector = np.eye(3) - dirs[:, :, None] * dirs[:, None, :]
        proj = projector[revolute]
        off = (pts - ref_p @ rot.T)[revolute]
        shift = np.linalg.lstsq(proj.sum(axis=0), np.einsum("nij,nj->i", proj, off), rcond=None)[0]
        miss = np.einsum("nij,nj->ni", proj, off - shift)
        distance = float(np.sqrt(np.mean(np.sum(miss**2, axis=1))))
    if angle > SEED_AGREEMENT or distance > SEED_DISTANCE:
        raise GeometryError(
            f"arc too short for its noise, and the nominal's axes do not fit the other "
            f"joints' ({math.degrees(angle):.1f} deg, {distance * 1e3:.1f} mm RMS) to seed it: "
            "is it this robot, at these initial positions? sweep the joint further",
            source,
        )
    return {j: rot @ np.asarray(reference[j].direction, dtype=float) for j in missing}


NOMINAL_NAMES = "--robot, --nominal, a URDF"
"""What gives a nominal, in the command line's words (the default of the refusal)."""


def flag_blocker(conv: Conventions, has_nominal: bool, nominal_names: str = NOMINAL_NAMES) -> str:
    """Why a joint the geometric step cannot fit is refused rather than flagged ('' when
    it may be flagged): the rule, written once for every front door (``nominal_names``:
    its words for what gives a nominal)."""
    if conv.preset == "paper":
        return "the paper preset refuses it, as the paper did"
    if not conv.refine:
        return (
            "refinement is off (--no-refine): only the whole-chain fit could answer, "
            "with the joint flagged"
        )
    if not has_nominal:
        return (
            f"with a nominal ({nominal_names}) the whole-chain refinement could answer, "
            "with the joint flagged"
        )
    return ""


def short_arc_refusal(exc: GeometryError, why: str) -> GeometryError:
    """The refusal of a joint the geometric step cannot fit, with why it stands."""
    return GeometryError(f"{exc.problem}; {why}" if why else exc.problem, exc.source)


__all__ = [
    "NOMINAL_NAMES",
    "SEED_AGREEMENT",
    "SEED_DISTANCE",
    "fit_joint",
    "fit_seeded",
    "flag_blocker",
    "seed_directions",
    "short_arc_refusal",
]
