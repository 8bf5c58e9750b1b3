"""One joint's recording to its axis: outliers set aside, the circle or line fitted, the
direction taken from the end effector's orientation or signed by the joint log.

The fits themselves are :mod:`dhscope.identify.geometry.fits` (paper section II); the
orientation axis is :mod:`dhscope.identify.geometry.orientation`, which builds on those fits.
This module sits above both, so that neither imports the other's caller.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dhscope.identify.errors import GeometryError
from dhscope.identify.geometry.conventions import CircleFit, DirectionRule
from dhscope.identify.geometry.fits import (
    AxisFit,
    _locus_distances,
    fit_circle,
    fit_line,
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
        fit = fit_circle(kept, method, direction_rule, source)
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


__all__ = ["fit_joint"]
