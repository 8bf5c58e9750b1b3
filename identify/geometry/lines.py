"""Line geometry of joint axes (paper section III): Plücker lines and dual numbers.

An axis is the Plücker line S = n + eps k, k = c x n. The dual dot product of two
lines, n1.n2 + eps (n1.k2 + k1.n2) = cos g - eps d sin g, tells how they lie:
parallel or identical when the real part is +-1, intersecting when the dual part
vanishes, skew otherwise (the paper's Fig. 3). This module classifies pairs and
computes the points the frames are built on; it knows no DH.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from dhscope.identify.geometry.conventions import Conventions

LineKind = Literal["intersecting", "identical", "parallel", "skew"]
"""How two consecutive joint axes lie."""

MIN_SKEW_SINE = 1e-6
"""Below this sine of the angle between two lines, |dual| / sin (the common normal's
length) is ill-conditioned: their distance is measured at the pair's point instead.
Both presets classify every pair this close as parallel (0.5 deg is a sine of 8.7e-3)."""


@dataclass(frozen=True)
class PluckerLine:
    """A directed line n + eps k with unit n and moment k = c x n (m)."""

    direction: np.ndarray
    """(3,) unit direction n."""
    moment: np.ndarray
    """(3,) moment k = c x n about the base origin (m)."""

    @classmethod
    def through(cls, point: np.ndarray, direction: np.ndarray) -> PluckerLine:
        """The line through ``point`` along ``direction`` (normalised here)."""
        n = np.asarray(direction, dtype=float)
        n = n / np.linalg.norm(n)
        return cls(n, np.cross(np.asarray(point, dtype=float), n))

    @property
    def point(self) -> np.ndarray:
        """The line's point nearest the origin, n x k."""
        return np.cross(self.direction, self.moment)

    def foot(self, p: np.ndarray) -> np.ndarray:
        """Orthogonal projection of ``p`` onto the line."""
        q = self.point
        return q + ((p - q) @ self.direction) * self.direction

    def shifted(self, offset: np.ndarray) -> PluckerLine:
        """The same line, seen from an origin moved to ``offset``."""
        return PluckerLine(self.direction, self.moment - np.cross(offset, self.direction))


@dataclass(frozen=True)
class LineRelation:
    """How a pair of axes lies, with the numbers that decided it."""

    kind: LineKind
    """intersecting, identical, parallel or skew."""
    real: float
    """Real part of the dual dot product, n1 . n2 = cos(angle)."""
    dual: float
    """Dual part, n1 . k2 + k1 . n2 = -distance sin(angle) (m)."""
    angle: float
    """Angle between the lines as undirected lines, in [0, pi/2] (rad)."""
    distance: float
    """Shortest distance between the lines (m)."""
    parallel_margin: float
    """How far the pair is from the parallel test's threshold, in the test's own
    quantity (raw: tolerance - (1 - |cos|); metric: tolerance - angle, rad).
    Positive: classified parallel or identical."""
    meet_margin: float
    """How far from the meeting test's threshold (raw: tolerance - |dual|;
    metric: tolerance - distance, m). Positive: classified as meeting."""
    reason: str
    """One sentence: which test decided and with what numbers."""


def relate(
    l1: PluckerLine, l2: PluckerLine, conv: Conventions, near: np.ndarray | None = None
) -> LineRelation:
    """Classify two lines by the dual dot product, with the conventions' tolerances.

    Args:
        l1, l2: The lines.
        conv: Tolerances.
        near: Where on ``l1`` the pair matters (axis i's circle centre). Two lines
            within the parallel tolerance still diverge slowly, so their distance is
            measured there, not at the points nearest the base origin, which would
            make the verdict depend on where the base frame is.
    """
    n1, n2, k1, k2 = l1.direction, l2.direction, l1.moment, l2.moment
    real = float(n1 @ n2)
    dual = float(n1 @ k2 + k1 @ n2)
    cross = np.cross(n1, n2)
    sin_g = float(np.linalg.norm(cross))
    angle = math.atan2(sin_g, abs(real))
    foot1 = l1.foot(l1.point if near is None else np.asarray(near, dtype=float))
    parallel_distance = float(np.linalg.norm(l2.foot(foot1) - foot1))
    # For nearly parallel lines |dual| / sin is ill-conditioned: use the parallel
    # distance there, the exact skew distance elsewhere.
    distance = abs(dual) / sin_g if sin_g > MIN_SKEW_SINE else parallel_distance

    if conv.tolerance_mode == "raw":
        tol = conv.raw_tolerance
        parallel_margin = tol - (1.0 - abs(real))
        parallel = parallel_margin > 0
        if parallel:
            meet_margin = tol - parallel_distance
            reason = f"1 - |n1.n2| = {1 - abs(real):.3g} < {tol:g}"
        else:
            meet_margin = tol - abs(dual)
            reason = f"1 - |n1.n2| = {1 - abs(real):.3g} >= {tol:g}; |dual| = {abs(dual):.3g}"
    else:
        parallel_margin = conv.angle_tolerance - angle
        parallel = parallel_margin > 0
        meet_margin = conv.distance_tolerance - (parallel_distance if parallel else distance)
        reason = (
            f"angle {math.degrees(angle):.4g} deg vs {math.degrees(conv.angle_tolerance):.4g}"
            f" deg; distance {(parallel_distance if parallel else distance) * 1e3:.4g} mm vs "
            f"{conv.distance_tolerance * 1e3:.4g} mm"
        )
    meets = meet_margin > 0
    if parallel:
        kind: LineKind = "identical" if meets else "parallel"
    else:
        kind = "intersecting" if meets else "skew"
    return LineRelation(
        kind=kind,
        real=real,
        dual=dual,
        angle=angle,
        distance=parallel_distance if parallel else distance,
        parallel_margin=float(parallel_margin),
        meet_margin=float(meet_margin),
        reason=f"{kind}: {reason}",
    )


NEAR_TOLERANCE = 0.2
"""A pair's classification decided by less than this fraction of its tolerance (its
margin: the parallel test's angle, the meeting test's distance) is noted with the
margin: a slightly different recording could write that row the other way."""

FLIPPED_KIND: dict[str, dict[LineKind, LineKind]] = {
    "parallel": {
        "parallel": "skew",
        "identical": "intersecting",
        "skew": "parallel",
        "intersecting": "identical",
    },
    "meeting": {
        "parallel": "identical",
        "identical": "parallel",
        "skew": "intersecting",
        "intersecting": "skew",
    },
}
"""What a pair would be had one test (the parallel one, the meeting one) gone the other way."""


def margin_notes(rel: LineRelation, conv: Conventions, index: int) -> list[str]:
    """A note per test that classified pair (``index``, ``index`` + 1) by a close margin
    (under :data:`NEAR_TOLERANCE` of its tolerance): which test, by how much, the other kind."""
    raw = conv.tolerance_mode == "raw"
    out = []
    for test, margin, tolerance in (
        ("parallel", rel.parallel_margin, conv.raw_tolerance if raw else conv.angle_tolerance),
        ("meeting", rel.meet_margin, conv.raw_tolerance if raw else conv.distance_tolerance),
    ):
        if abs(margin) >= NEAR_TOLERANCE * tolerance:
            continue
        shown = (
            f"{abs(margin):.3g} of the raw tolerance {tolerance:g}"
            if raw
            else f"{math.degrees(abs(margin)):.3f} deg of {math.degrees(tolerance):.2f} deg"
            if test == "parallel"
            else f"{abs(margin) * 1e3:.3f} mm of {tolerance * 1e3:.2f} mm"
        )
        out.append(
            f"axes {index}-{index + 1}: {rel.kind} by a close margin (the {test} test by "
            f"{shown}): a slightly different recording could classify them "
            f"{FLIPPED_KIND[test][rel.kind]}, which writes row {index} another way"
        )
    return out


def unit_common_normal(l1: PluckerLine, l2: PluckerLine) -> np.ndarray:
    """n1 x n2, normalised (undefined for parallel lines)."""
    cross = np.cross(l1.direction, l2.direction)
    return cross / np.linalg.norm(cross)


def closest_points(l1: PluckerLine, l2: PluckerLine) -> tuple[np.ndarray, np.ndarray]:
    """The feet of the common normal on each line (paper eq. 26-27).

    The equations hold with the *unit* common normal e; with the unnormalised
    n1 x n2 they are right only for perpendicular axes.
    """
    n1, n2, k1, k2 = l1.direction, l2.direction, l1.moment, l2.moment
    e = unit_common_normal(l1, l2)
    cos_g = float(n1 @ n2)
    sin_g = float(np.linalg.norm(np.cross(n1, n2)))
    p1 = ((k2 @ e - cos_g * (k1 @ e)) / sin_g) * n1 + np.cross(n1, k1)
    p2 = ((-(k1 @ e) + cos_g * (k2 @ e)) / sin_g) * n2 + np.cross(n2, k2)
    return p1, p2


def intersection_paper(l1: PluckerLine, l2: PluckerLine, tolerance: float) -> np.ndarray:
    """Intersection of (nearly) meeting lines as the paper's public code computes it.

    Normally eq. 21, p = (k1 x k2) / (n2 . k1). When a line passes within
    ``tolerance`` of the base origin (|k| < tolerance, m), or the origin lies
    within it of the pair's plane (|n2 . k1| < tolerance), eq. 21 is 0/0 or
    ill-conditioned: both lines are moved by the unit common normal e
    (k' = k + e x n, eq. 22-23), met there by the other branch of eq. 21,
    p' = (k2' x k1') / (n1 . k2'), and moved back. With noise-free lines every
    branch gives the same point; with measured ones the branch matters at the
    0.01 mm level, and this is the one that reproduces the paper's Table II.
    """
    n1, n2, k1, k2 = l1.direction, l2.direction, l1.moment, l2.moment
    # The origin (nearly) on a line, or (nearly) in the plane of the pair: 0/0.
    near_origin = min(np.linalg.norm(k1), np.linalg.norm(k2), abs(n2 @ k1)) < tolerance
    if not near_origin:
        return np.cross(k1, k2) / (n2 @ k1)
    e = unit_common_normal(l1, l2)
    k1a, k2a = k1 + np.cross(e, n1), k2 + np.cross(e, n2)
    return np.cross(k2a, k1a) / (n1 @ k2a) - e


__all__ = [
    "FLIPPED_KIND",
    "MIN_SKEW_SINE",
    "NEAR_TOLERANCE",
    "LineKind",
    "LineRelation",
    "PluckerLine",
    "closest_points",
    "intersection_paper",
    "margin_notes",
    "relate",
    "unit_common_normal",
]
