"""A revolute joint's axis from the end effector's orientation (rigid-body exports).

While one joint turns alone, every end-effector rotation is the first one turned
about that joint's axis: R_j R_i^T = Rot(n, q_j - q_i) for any two samples, in the
base frame. The vector part of the relative quaternion is sin(dq/2) n, so the axis
direction is the principal direction of those vector parts, whatever the radius of
the tracked point's circle (a wrist joint 5 mm from the tracked point gives a circle
whose plane noise tilts by degrees, and an orientation axis as good as any other).
Pairs are taken half and a quarter of the recording apart: independent pairs, so
the noise averages down (a fixed reference sample would bias every pair alike).

The axis *line* still needs a point: the circle centre is refitted in the plane
normal to the orientation axis.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from dhscope.identify.errors import GeometryError
from dhscope.identify.geometry.fits import (
    AxisFit,
    JointAxis,
    _circle_algebraic,
    _plane_basis,
    longest_sweep,
)

MIN_ROTATION = math.radians(1.0)
"""Relative rotations (RMS over the pairs) under this do not fix an axis: the point
fit's direction is kept and the reason noted."""

MAX_AXIS_SPREAD = 0.1
"""Relative rotations whose vector parts spread off one axis by more than this (square
root of the second over the first eigenvalue) are not one joint turning: not used."""

MAX_AXIS_DISAGREEMENT = math.radians(5.0)
"""An orientation axis more than this off the circle's plane normal does not belong to
the tracked motion (a body not fixed to the end link): not used, with a warning."""

MIN_UNIT_QUATERNION = 0.5
"""Quaternions shorter than this are not rotations (zeros from an occluded body)."""


def _normalised(quaternions: np.ndarray, source: str = "") -> np.ndarray:
    q = np.asarray(quaternions, dtype=float)
    if q.ndim != 2 or q.shape[1] != 4:
        raise GeometryError(f"orientations must be (N, 4) quaternions, not {q.shape}", source)
    norm = np.linalg.norm(q, axis=1)
    if not np.isfinite(q).all() or (norm < MIN_UNIT_QUATERNION).any():
        raise GeometryError("orientations hold non-finite or zero quaternions", source)
    return q / norm[:, None]


def _relative_vectors(q: np.ndarray, lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Vector and scalar parts of q[i + lag] * conj(q[i]) (quaternions x, y, z, w)."""
    a, b = q[:-lag], q[lag:]
    av, aw = -a[:, :3], a[:, 3:4]  # conj(a)
    bv, bw = b[:, :3], b[:, 3:4]
    vec = bw * av + aw * bv + np.cross(bv, av)
    w = bw[:, 0] * aw[:, 0] - np.einsum("ij,ij->i", bv, av)
    return vec, w


def rotation_axis(quaternions: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The common rotation axis of a sequence of orientations (unsigned).

    Returns:
        The unit axis, the RMS relative rotation of the pairs used (rad), and the
        spread off that axis (0 for rotations about one axis, ~0.7 for random ones).
    """
    q = _normalised(quaternions)
    n = len(q)
    vectors = []
    angles = []
    for lag in {max(1, n // 2), max(1, n // 4)}:
        if lag >= n:
            continue
        vec, w = _relative_vectors(q, lag)
        vectors.append(vec)
        angles.append(2.0 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(w)))
    if not vectors:
        return np.array([0.0, 0.0, 1.0]), 0.0, 0.0
    stacked = np.concatenate(vectors)
    vals, vecs = np.linalg.eigh(stacked.T @ stacked)
    rms = float(np.sqrt(np.mean(np.concatenate(angles) ** 2)))
    spread = float(np.sqrt(max(vals[1], 0.0) / vals[2])) if vals[2] > 0 else 0.0
    return vecs[:, 2], rms, spread


def rotation_angles(quaternions: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Unwrapped rotation angle about ``axis`` of each orientation relative to the first."""
    q = _normalised(quaternions)
    first = np.repeat(q[:1], len(q), axis=0)
    av, aw = -first[:, :3], first[:, 3:4]
    bv, bw = q[:, :3], q[:, 3:4]
    vec = bw * av + aw * bv + np.cross(bv, av)
    w = bw[:, 0] * aw[:, 0] - np.einsum("ij,ij->i", bv, av)
    return np.unwrap(2.0 * np.arctan2(vec @ axis, w))


def axis_from_orientations(fit: AxisFit, quaternions: np.ndarray) -> AxisFit:
    """Replace a revolute fit's direction by the orientation axis; refit the centre.

    The sign is the points' (the motion's): rotations that turn the other way are a
    quaternion convention, warned. The point-fit direction is kept when the rotations
    are too small to fix an axis (:data:`MIN_ROTATION`).
    """
    if fit.axis.joint_type != "R" or len(quaternions) != len(fit.points):
        return fit
    axis, rms, spread = rotation_axis(quaternions)
    if spread > MAX_AXIS_SPREAD:
        return replace(
            fit,
            notes=(
                *fit.notes,
                f"orientation not used: the rotations do not share one axis (spread {spread:.2f})",
            ),
        )
    if rms < MIN_ROTATION:
        return replace(
            fit,
            notes=(
                *fit.notes,
                f"orientation not used: the end effector turned only {math.degrees(rms):.2f} deg",
            ),
        )
    off = math.acos(min(1.0, abs(float(axis @ fit.axis.direction))))
    if off > MAX_AXIS_DISAGREEMENT:
        return replace(
            fit,
            warnings=(
                *fit.warnings,
                f"orientation not used: its axis is {math.degrees(off):.1f} deg off the circle's "
                "plane normal (is the rigid body fixed to the end link?)",
            ),
        )
    sweep = longest_sweep(rotation_angles(quaternions, axis))
    if sweep.sign < 0:
        axis = -axis
    opposite: tuple[str, ...] = ()
    if float(axis @ fit.axis.direction) < 0:
        # A body fixed to the end link turns with the points: the other sense is the
        # quaternions' convention (conjugated, or a passive rotation), not the motion.
        # (Where the points' own sweeps went both ways alike, that is warned already.)
        axis = -axis
        if not any("opposite ways" in w for w in fit.warnings):
            opposite = (
                "the orientations turn the other way than the points about the axis "
                "(conjugated quaternions? a passive rotation convention?): the points' "
                "sense is kept",
            )
    bu, bv = _plane_basis(axis)
    centroid = fit.points.mean(axis=0)
    d = fit.points - centroid
    u, v = d @ bu, d @ bv
    centre_uv, radius = _circle_algebraic([u - u.mean()], [v - v.mean()])
    centre_uv = centre_uv + np.array([u.mean(), v.mean()])
    centre = centroid + centre_uv[0] * bu + centre_uv[1] * bv
    tilt = math.degrees(math.acos(min(1.0, abs(float(axis @ fit.axis.direction)))))
    return replace(
        fit,
        axis=JointAxis("R", centre, axis),
        radius=radius,
        sweep_ambiguous=None,  # the axis moved: the sweep about it is measured anew
        direction_source="orientation",
        warnings=(*fit.warnings, *opposite),
        notes=(
            *fit.notes,
            f"direction from the end effector's orientation ({tilt:.3f} deg from the "
            "circle's plane normal)",
        ),
    )


__all__ = [
    "MAX_AXIS_DISAGREEMENT",
    "MAX_AXIS_SPREAD",
    "MIN_ROTATION",
    "axis_from_orientations",
    "rotation_angles",
    "rotation_axis",
]
