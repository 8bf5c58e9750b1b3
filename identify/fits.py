"""Feature identification (paper section II): one joint's points to its motion axis.

A prismatic joint's points lie on a line: its direction is the dominant singular
vector of the centred points (paper eq. 3-8). A revolute joint's points lie on a
circle: the plane normal is the least singular vector (eq. 9-12), and the circle
is fitted in that plane, either algebraically (eq. 16-17, the paper's least
squares on x^2 + y^2) or geometrically (orthogonal distances, refined from the
algebraic fit). The axis of a revolute joint is the plane normal through the
circle centre.

The SVD is taken of the 3x3 scatter matrix (its eigen-decomposition gives the
same singular vectors as the SVD of the N x 3 centred points), so fitting stays
linear in the number of samples and cheap at a million points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from identify.conventions import CircleFit, DirectionRule
from identify.errors import GeometryError
from identify.recording import JointType

COLLINEAR_RATIO = 1e-6
"""Second over first singular value below which points are taken to lie on a line:
a revolute joint must trace an arc, and an arc of even 0.1 deg gives ~4e-4."""

MIN_SPREAD = 1e-9
"""Points whose largest singular value (RMS spread, m) is below this are one point."""

GEOMETRIC_FIT_MAX_POINTS = 20_000
"""The geometric circle fit refines on at most this many evenly strided points:
the orthogonal-distance optimum does not move measurably beyond it, and it keeps
a million-sample recording interactive."""


@dataclass(frozen=True)
class JointAxis:
    """A joint's motion axis as a directed line in the base frame."""

    joint_type: JointType
    """R (revolute) or P (prismatic)."""
    point: np.ndarray
    """(3,) point on the axis (m): the circle centre (R) or a point of the line (P)."""
    direction: np.ndarray
    """(3,) unit direction: positive joint motion turns right-handed about it (R)
    or moves along it (P)."""


@dataclass(frozen=True)
class AxisFit:
    """The fit of one joint's recording, with its quality figures."""

    axis: JointAxis
    """The fitted axis."""
    radius: float
    """Circle radius (m); NaN for a prismatic joint."""
    rms_radial: float
    """R: RMS of in-plane distance to the circle (m). P: RMS distance to the line (m)."""
    rms_plane: float
    """R: RMS out-of-plane distance (m). P: NaN."""
    span: float
    """R: arc swept, unwrapped (rad). P: travel along the line (m)."""
    samples: int
    """Number of points fitted."""
    method: str
    """How the fit was made (``algebraic``, ``geometric``, ``line``)."""
    points: np.ndarray
    """(N, 3) the points fitted (m), after any tracked-point offset."""


def _centred_svd(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid, singular values (descending) and right singular vectors (rows)."""
    centroid = points.mean(axis=0)
    centred = points - centroid
    scatter = centred.T @ centred
    eigvals, eigvecs = np.linalg.eigh(scatter)  # ascending
    order = eigvals.argsort()[::-1]
    sigma = np.sqrt(np.clip(eigvals[order], 0.0, None) / max(len(points), 1))
    return centroid, sigma, eigvecs[:, order].T


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane normal to ``normal``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _circle_algebraic(uv: np.ndarray) -> tuple[np.ndarray, float]:
    """Paper eq. 17: least squares on 2 xc x + 2 yc y + (r^2 - xc^2 - yc^2) = x^2 + y^2."""
    a = np.column_stack([uv, np.ones(len(uv))])
    b = (uv * uv).sum(axis=1)
    # Normal equations: a 3x3 solve keeps a million points in milliseconds; the
    # coordinates are centred, so conditioning is that of the arc itself.
    sol = np.linalg.solve(a.T @ a, a.T @ b)
    centre = sol[:2] / 2.0
    radius = float(np.sqrt(max(sol[2] + centre @ centre, 0.0)))
    return centre, radius


def _circle_geometric(
    uv: np.ndarray, centre0: np.ndarray, radius0: float
) -> tuple[np.ndarray, float]:
    """Orthogonal-distance circle fit, started from the algebraic one."""
    stride = max(1, len(uv) // GEOMETRIC_FIT_MAX_POINTS)
    sub = uv[::stride]

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.hypot(sub[:, 0] - x[0], sub[:, 1] - x[1]) - x[2]

    result = least_squares(residuals, np.array([*centre0, radius0]), method="lm", x_scale="jac")
    return result.x[:2], float(abs(result.x[2]))


def fit_line(points: np.ndarray, source: str = "") -> AxisFit:
    """Fit a prismatic joint's line (paper eq. 1-8).

    The direction is oriented along the motion (first to last sample), which is
    what the paper's requirement "motion in the positive direction" gives.
    """
    centroid, sigma, vecs = _centred_svd(points)
    if sigma[0] < MIN_SPREAD:
        raise GeometryError("all points are the same point: the joint did not move", source)
    direction = vecs[0]
    if direction @ (points[-1] - points[0]) < 0:
        direction = -direction
    along = (points - centroid) @ direction
    off = (points - centroid) - np.outer(along, direction)
    return AxisFit(
        axis=JointAxis("P", centroid, direction),
        radius=float("nan"),
        rms_radial=float(np.sqrt((off * off).sum(axis=1).mean())),
        rms_plane=float("nan"),
        span=float(along.max() - along.min()),
        samples=len(points),
        method="line",
        points=points,
    )


def fit_circle(
    points: np.ndarray,
    method: CircleFit = "algebraic",
    direction_rule: DirectionRule = "robust",
    source: str = "",
) -> AxisFit:
    """Fit a revolute joint's arc: plane by SVD, then a circle in the plane.

    Args:
        points: (N, 3) samples in metres, in recording order.
        method: ``algebraic`` (paper eq. 17) or ``geometric`` (orthogonal distance).
        direction_rule: ``paper``: the normal n satisfies
            n . ((p_last - c) x (p_first - c)) >= 0 with c the centroid (the paper's
            public code). ``robust``: n is oriented by the unwrapped angle swept
            about the circle centre, which holds for arcs beyond 180 deg and for
            several turns.
        source: Name for error messages.

    Raises:
        GeometryError: if the points are one point or lie on a line.
    """
    centroid, sigma, vecs = _centred_svd(points)
    if sigma[0] < MIN_SPREAD:
        raise GeometryError("all points are the same point: the joint did not move", source)
    if sigma[1] < COLLINEAR_RATIO * sigma[0]:
        raise GeometryError(
            "points lie on a line, not an arc: is this joint prismatic, not revolute?", source
        )
    normal = vecs[2]
    u, v = _plane_basis(normal)
    centred = points - centroid
    uv = np.column_stack([centred @ u, centred @ v])
    centre_uv, radius = _circle_algebraic(uv)
    if method == "geometric":
        centre_uv, radius = _circle_geometric(uv, centre_uv, radius)
    centre = centroid + centre_uv[0] * u + centre_uv[1] * v

    rel = uv - centre_uv
    angles = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
    swept = angles[-1] - angles[0]
    if direction_rule == "paper":
        cross = np.cross(points[-1] - centroid, points[0] - centroid)
        flip = normal @ cross < 0
    else:
        flip = swept < 0
    if flip:
        normal = -normal

    radial = np.hypot(rel[:, 0], rel[:, 1]) - radius
    out_of_plane = centred @ normal
    return AxisFit(
        axis=JointAxis("R", centre, normal),
        radius=radius,
        rms_radial=float(np.sqrt((radial * radial).mean())),
        rms_plane=float(np.sqrt((out_of_plane * out_of_plane).mean())),
        span=float(angles.max() - angles.min()),
        samples=len(points),
        method=method,
        points=points,
    )


def fit_joint(
    points: np.ndarray,
    joint_type: JointType,
    method: CircleFit = "algebraic",
    direction_rule: DirectionRule = "robust",
    source: str = "",
) -> AxisFit:
    """Fit one joint's recording by its type (R: circle, P: line)."""
    if joint_type == "P":
        return fit_line(points, source)
    return fit_circle(points, method, direction_rule, source)


__all__ = [
    "COLLINEAR_RATIO",
    "GEOMETRIC_FIT_MAX_POINTS",
    "MIN_SPREAD",
    "AxisFit",
    "JointAxis",
    "fit_circle",
    "fit_joint",
    "fit_line",
]
