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

import math
from dataclasses import dataclass

import numpy as np

from dhscope.identify.conventions import CircleFit, DirectionRule
from dhscope.identify.errors import GeometryError
from dhscope.identify.recording import JointType

COLLINEAR_RATIO = 1e-6
"""Second over first singular value below which points are taken to lie on a line:
a revolute joint must trace an arc, and an arc of even 0.1 deg gives ~4e-4."""

MIN_SPREAD = 1e-9
"""Points whose largest singular value (RMS spread, m) is below this are one point."""

CHUNK = 32_768
"""Points per chunk of the fitting passes: 0.75 MiB of float64 stays in cache."""

ANGLE_SAMPLES = 20_000
"""Samples kept to unwrap the swept angle (direction and arc span); a recording
would need 10,000 turns before consecutive kept samples were half a turn apart."""

MIN_FLATNESS = 10.0
"""An arc whose in-plane width (second singular value) is under 10 x its
out-of-plane scatter (third) has a plane tilted by up to ~1/10 rad by noise alone:
refused. (A 2 deg arc of 100 mm radius under 0.05 mm noise is ~1.)"""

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
    flatness: float
    """R: second over third singular value, how well the plane is determined
    (inf for exact points; the paper's recordings: 240 and up). P: NaN."""
    points: np.ndarray
    """(N, 3) the points fitted (m), after any tracked-point offset."""


def _chunks(points: np.ndarray, origin: np.ndarray):  # -> Iterator[np.ndarray]
    """The points minus ``origin``, chunk by chunk, as contiguous (3, m) blocks.

    Two reasons: numpy is slow on (N, 3) rows (an inner loop of length 3) and fast
    on long contiguous rows; and chunks stay in cache, where full-size temporaries
    would cost page faults on every fit.
    """
    for start in range(0, len(points), CHUNK):
        block = np.ascontiguousarray(points[start : start + CHUNK].T)
        block -= origin[:, None]
        yield block


def _scatter(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and scatter matrix sum (p - c)(p - c)^T, in one chunked pass.

    Sums are taken about the first point, which keeps them small, so centring
    them afterwards loses nothing measurable (coordinates ~1 m, spreads >= 1 mm).
    """
    shift = np.asarray(points[0], dtype=float)
    s1 = np.zeros(3)
    s2 = np.zeros((3, 3))
    for block in _chunks(points, shift):
        s1 += block.sum(axis=1)
        s2 += block @ block.T
    n = len(points)
    m = s1 / n
    return shift + m, s2 - n * np.outer(m, m)


def _principal(scatter: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Singular values (descending, RMS-scaled) and right singular vectors (rows) of the
    centred points: the eigen-decomposition of their scatter matrix."""
    eigvals, eigvecs = np.linalg.eigh(scatter)  # ascending
    order = eigvals.argsort()[::-1]
    sigma = np.sqrt(np.clip(eigvals[order], 0.0, None) / max(count, 1))
    return sigma, eigvecs[:, order].T


def _plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane normal to ``normal``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(normal, u)


def _circle_algebraic(u: list[np.ndarray], v: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """Paper eq. 17: least squares on 2 xc x + 2 yc y + (r^2 - xc^2 - yc^2) = x^2 + y^2.

    Solved by its normal equations, summed chunk by chunk; (u, v) are centred
    plane coordinates, so sum u = sum v = 0 and the constant term decouples.
    """
    suu = svv = suv = swu = swv = 0.0
    count = 0
    for uc, vc in zip(u, v, strict=True):
        w = uc * uc + vc * vc
        suu += float(uc @ uc)
        svv += float(vc @ vc)
        suv += float(uc @ vc)
        swu += float(w @ uc)
        swv += float(w @ vc)
        count += len(uc)
    normal = np.array([[suu, suv], [suv, svv]])
    centre = np.linalg.solve(normal, np.array([swu, swv])) / 2.0
    radius = float(np.sqrt(max((suu + svv) / count + centre @ centre, 0.0)))
    return centre, radius


def _circle_geometric(
    u: np.ndarray, v: np.ndarray, centre0: np.ndarray, radius0: float
) -> tuple[np.ndarray, float]:
    """Orthogonal-distance circle fit in the plane, started from the algebraic one."""
    # Imported here: scipy.optimize costs 0.35 s to import, and only this fit needs it.
    from scipy.optimize import least_squares

    stride = max(1, len(u) // GEOMETRIC_FIT_MAX_POINTS)
    su, sv = u[::stride], v[::stride]

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.hypot(su - x[0], sv - x[1]) - x[2]

    result = least_squares(residuals, np.array([*centre0, radius0]), method="lm", x_scale="jac")
    return result.x[:2], float(abs(result.x[2]))


def fit_line(points: np.ndarray, source: str = "") -> AxisFit:
    """Fit a prismatic joint's line (paper eq. 1-8).

    The direction is oriented along the motion (first to last sample), which is
    what the paper's requirement "motion in the positive direction" gives.
    """
    centroid, scatter = _scatter(points)
    sigma, vecs = _principal(scatter, len(points))
    if sigma[0] < MIN_SPREAD:
        raise GeometryError("all points are the same point: the joint did not move", source)
    direction = vecs[0]
    if direction @ (points[-1] - points[0]) < 0:
        direction = -direction
    lo, hi = np.inf, -np.inf
    for block in _chunks(points, centroid):
        along = direction @ block
        lo, hi = min(lo, float(along.min())), max(hi, float(along.max()))
    return AxisFit(
        axis=JointAxis("P", centroid, direction),
        radius=float("nan"),
        # The squared distances to the line sum to the two smaller eigenvalues.
        rms_radial=float(np.hypot(sigma[1], sigma[2])),
        rms_plane=float("nan"),
        span=float(hi - lo),
        samples=len(points),
        method="line",
        flatness=float("nan"),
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
    centroid, scatter = _scatter(points)
    sigma, vecs = _principal(scatter, len(points))
    if sigma[0] < MIN_SPREAD:
        raise GeometryError("all points are the same point: the joint did not move", source)
    if sigma[1] < COLLINEAR_RATIO * sigma[0]:
        raise GeometryError(
            "points lie on a line, not an arc: is this joint prismatic, not revolute?", source
        )
    flatness = float(sigma[1] / sigma[2]) if sigma[2] > 0 else math.inf
    if flatness < MIN_FLATNESS:
        raise GeometryError(
            f"arc too short for its noise: its plane is not determined (the arc's width is "
            f"only {flatness:.1f} x its out-of-plane scatter); sweep the joint further",
            source,
        )
    normal = vecs[2]
    bu, bv = _plane_basis(normal)
    basis = np.vstack([bu, bv, normal])
    uvw = [basis @ block for block in _chunks(points, centroid)]
    u = [c[0] for c in uvw]
    v = [c[1] for c in uvw]
    plane_sq = sum(float(c[2] @ c[2]) for c in uvw)
    centre_uv, radius = _circle_algebraic(u, v)
    if method == "geometric":
        centre_uv, radius = _circle_geometric(
            np.concatenate(u), np.concatenate(v), centre_uv, radius
        )
    centre = centroid + centre_uv[0] * bu + centre_uv[1] * bv

    # Radial residuals, and the swept angle unwrapped on a strided subset
    # (consecutive kept samples stay far below half a turn apart: the unwrap is exact).
    stride = max(1, len(points) // ANGLE_SAMPLES)
    radial_sq = 0.0
    kept: list[np.ndarray] = []
    offset = 0
    for uc, vc in zip(u, v, strict=True):
        du, dv = uc - centre_uv[0], vc - centre_uv[1]
        radial = np.hypot(du, dv) - radius
        radial_sq += float(radial @ radial)
        first = (-offset) % stride
        kept.append(np.arctan2(dv[first::stride], du[first::stride]))
        offset += len(uc)
    kept.append(np.array([np.arctan2(v[-1][-1] - centre_uv[1], u[-1][-1] - centre_uv[0])]))
    angles = np.unwrap(np.concatenate(kept))
    swept = angles[-1] - angles[0]
    if direction_rule == "paper":
        cross = np.cross(points[-1] - centroid, points[0] - centroid)
        flip = normal @ cross < 0
    else:
        flip = swept < 0
    if flip:
        normal = -normal

    return AxisFit(
        axis=JointAxis("R", centre, normal),
        radius=radius,
        rms_radial=float(np.sqrt(radial_sq / len(points))),
        rms_plane=float(np.sqrt(plane_sq / len(points))),
        span=float(angles.max() - angles.min()),
        samples=len(points),
        method=method,
        flatness=flatness,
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
    "ANGLE_SAMPLES",
    "COLLINEAR_RATIO",
    "GEOMETRIC_FIT_MAX_POINTS",
    "MIN_FLATNESS",
    "MIN_SPREAD",
    "AxisFit",
    "JointAxis",
    "fit_circle",
    "fit_joint",
    "fit_line",
]
