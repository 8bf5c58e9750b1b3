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

Long because the circle and line fits, their chunked passes and the direction rules
share one chunk machinery (and its one copy rule).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from dhscope.identify.errors import GeometryError
from dhscope.identify.geometry.conventions import CircleFit, DirectionRule
from dhscope.identify.io.recording import JointType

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

SWEEP_HYSTERESIS = 6.0
"""A one-way sweep ends when the motion turns back by more than this many times the
fit's noise (in angle about the axis, or distance along the line): noise alone turns
back by that much about once in 10^8 samples, a real reversal by far more."""

SWEEP_MIN_TURN = 0.01
"""...and by more than this fraction of the whole span, so that sub-noise wiggles of
an exact recording do not cut a sweep into pieces."""

SIMILAR_SWEEPS = 0.8
"""Two one-way sweeps going opposite ways whose lengths are within this ratio leave the
joint's positive direction to chance: warn (a joint log settles it)."""

JOINT_LOG_AGREEMENT = 0.9
"""A joint log whose values correlate with the samples' angle about (or position
along) the axis by less than this (|Pearson r|) signs the axis, with a warning: a
joint's own log and its motion agree to 0.99 and more, even with noise and jitter."""

ROBUST_SAMPLES = 4000
"""The robust (outlier-trimming) fit iterates on at most this many evenly strided
samples; the final inlier test then runs on all of them."""

ROBUST_ITERATIONS = 30
"""Most trim-and-refit rounds; the inlier set is usually stable after 3-6."""

OUTLIER_SIGMAS = 5.0
"""A sample farther than this many noise scales from the fitted circle or line is an
outlier. The scale is the median distance / 1.1774 (the Rayleigh median: the distance
of isotropic 2D Gaussian noise, radial x out-of-plane); beyond 5 scales a genuine
sample falls with probability exp(-12.5) = 4e-6."""

RAYLEIGH_MEDIAN = math.sqrt(2.0 * math.log(2.0))
"""Median of a Rayleigh variable over its scale (1.1774)."""

OUTLIER_FLOOR = 1e-3
"""...and farther than this (m): a sample within 1 mm of the curve is never set aside.
Real recordings have systematic residuals that are not Gaussian (the paper's Sawyer:
up to 0.6 mm on a 0.05 mm RMS), while tracker outliers (reflections, swapped markers)
land 5-50 mm off; exact recordings are fitted exactly as before."""


class ShortArcError(GeometryError):
    """An arc too short for its noise to determine its plane: the geometric step alone
    cannot fit the joint, though the whole chain may (see
    :func:`identify.geometry.joint_fit.fit_joint`'s seed).

    Args:
        problem, source: As :class:`GeometryError`.
        flatness: The arc's width over its out-of-plane scatter.
    """

    def __init__(self, problem: str, source: str | None = None, flatness: float = math.nan):
        self.flatness = flatness
        super().__init__(problem, source)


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
    """(N, 3) the points fitted (m), after any tracked-point offset (outliers removed)."""
    outliers: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))
    """(K, 3) samples set aside as outliers by the robust fit (m); empty when none."""
    notes: tuple[str, ...] = ()
    """What the fit decided that a user should know (outliers, direction evidence),
    each without the joint number (the pipeline prefixes it)."""
    warnings: tuple[str, ...] = ()
    """Things to look at (opposite sweeps of similar length), without the joint number."""
    direction_source: str = "sweep"
    """What fixed the axis sign: ``sweep`` (longest monotonic sweep, or the paper's
    rule), ``joint-log`` (joint values), ``orientation`` (the axis, from rotations)."""
    flagged: str = ""
    """Why the geometric step could not fit this joint on its own (its refusal, e.g.
    an arc too short for its noise), '' when it did: the axis is then a seed (the
    nominal placed on the other joints' axes, :mod:`identify.geometry.joint_fit`) that
    only the whole-chain refinement fits."""
    sweep_ambiguous: bool | None = None
    """Whether the fit's own sweep test (its points about this axis, strided as
    :func:`identify.geometry.axis_signs.sweep_samples` strides them) found opposite
    one-way sweeps of similar length (:attr:`Sweep.ambiguous`), kept so that the sign's
    check need not unwrap the sweep again; None where the fit did not measure it about
    the axis it keeps (the check then measures it). A sign flip keeps it: the test is
    symmetric in the direction."""


def _chunks(points: np.ndarray, origin: np.ndarray) -> Iterator[np.ndarray]:
    """The points minus ``origin``, chunk by chunk, as contiguous (3, m) blocks.

    Two reasons: numpy is slow on (N, 3) rows (an inner loop of length 3) and fast
    on long contiguous rows; and chunks stay in cache, where full-size temporaries
    would cost page faults on every fit.

    Each block is a fresh array (the subtraction allocates it): a block viewed from
    ``points`` and centred in place would edit the caller's recording whenever its
    rows happen to be laid out as ``(3, N)`` (a reader's transposed columns).
    """
    for start in range(0, len(points), CHUNK):
        yield np.subtract(points[start : start + CHUNK].T, origin[:, None], order="C")


def _scatter(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and scatter matrix sum (p - c)(p - c)^T, in one chunked pass.

    Sums are taken about the first point, which keeps them small, so centring
    them afterwards loses nothing measurable (coordinates ~1 m, spreads >= 1 mm).
    """
    shift = np.array(points[0], dtype=float)  # a copy: never a view of the input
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
    radius = float(np.sqrt(max((suu + svv) / count + float(centre @ centre), 0.0)))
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


@dataclass(frozen=True)
class Sweep:
    """The one-way stretches of a joint's motion (angle or distance against time)."""

    sign: int
    """+1 or -1: the direction of the longest one-way stretch."""
    length: float
    """Its length (rad or m)."""
    opposite: float
    """The longest stretch going the other way (0 when none)."""
    count: int
    """Number of one-way stretches (1 for a plain sweep, 3 for home-start-end-home)."""

    def notes(self, unit: str, scale: Callable[[float], float]) -> list[str]:
        """A note when the motion turned back (the sign came from the longest stretch)."""
        if self.count <= 1:
            return []
        return [
            f"the motion turned back ({self.count} one-way sweeps): positive direction from "
            f"the longest, {scale(self.length):.1f} {unit}"
        ]

    @property
    def ambiguous(self) -> bool:
        """Opposite stretches of similar length: the sign is a guess."""
        return self.opposite >= SIMILAR_SWEEPS * self.length > 0


def longest_sweep(values: np.ndarray, hysteresis: float = 0.0) -> Sweep:
    """Split a motion into one-way stretches and find the longest.

    A stretch ends where the value turns back by more than the larger of
    ``hysteresis`` and :data:`SWEEP_MIN_TURN` of the whole span (a zigzag filter,
    so noise does not cut stretches; still periods add nothing to any stretch).

    Args:
        values: (N,) the joint's motion in recording order: unwrapped angle about
            the axis (rad) or position along the line (m).
        hysteresis: Smallest reversal taken as a real turn (same unit).
    """
    arr = np.asarray(values, dtype=float)
    v = arr.tolist()
    if len(v) < 2:
        return Sweep(1, 0.0, 0.0, 0)
    h = max(float(hysteresis), SWEEP_MIN_TURN * (max(v) - min(v)))
    one_way = _one_way_sweep(arr, h) if np.isfinite(arr).all() else None
    return one_way if one_way is not None else _zigzag_sweep(v, h)


def _zigzag_sweep(v: list[float], h: float) -> Sweep:
    """:func:`longest_sweep` sample by sample: the zigzag filter itself."""
    runs: list[float] = []
    start = ext = v[0]
    lo = hi = v[0]
    d = 0
    for x in v[1:]:
        if d == 0:
            lo, hi = min(lo, x), max(hi, x)
            if x - lo > h:
                d, start, ext = 1, lo, x
            elif hi - x > h:
                d, start, ext = -1, hi, x
        elif d > 0:
            if x > ext:
                ext = x
            elif ext - x > h:
                runs.append(ext - start)
                d, start, ext = -1, ext, x
        elif x < ext:
            ext = x
        elif x - ext > h:
            runs.append(ext - start)
            d, start, ext = 1, ext, x
    if d != 0:
        runs.append(ext - start)
    if not runs:
        net = v[-1] - v[0]
        return Sweep(1 if net >= 0 else -1, abs(net), 0.0, 0)
    best = max(runs, key=abs)
    sign = 1 if best >= 0 else -1
    opposite = max((abs(r) for r in runs if r * sign < 0), default=0.0)
    return Sweep(sign, abs(best), opposite, len(runs))


def _one_way_sweep(v: np.ndarray, h: float) -> Sweep | None:
    """:func:`longest_sweep`'s answer when the motion never turns back by more than
    ``h`` (the common case: one sweep), found with array operations; None when it does
    turn back (the zigzag filter then runs sample by sample).

    The same comparisons on the same numbers as the filter: it starts a stretch at the
    first sample more than ``h`` beyond the lowest (highest) so far, and a stretch going
    up turns back only where a sample lies more than ``h`` under the highest since it
    started (the running maximum, which includes the sample when it is a new high)."""
    lo, hi = np.minimum.accumulate(v), np.maximum.accumulate(v)
    up, down = v - lo > h, hi - v > h  # the filter tests "up" first
    starts = np.flatnonzero(up | down)
    if len(starts) == 0:  # never left the start's band: the net motion
        net = float(v[-1] - v[0])
        return Sweep(1 if net >= 0 else -1, abs(net), 0.0, 0)
    k = int(starts[0])
    rest = v[k:]
    if up[k]:
        if (np.maximum.accumulate(rest) - rest > h).any():
            return None
        return Sweep(1, abs(float(rest.max()) - float(lo[k])), 0.0, 1)
    if (rest - np.minimum.accumulate(rest) > h).any():
        return None
    return Sweep(-1, abs(float(rest.min()) - float(hi[k])), 0.0, 1)


def _circle_model(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Centre, normal and radius of a plain least-squares circle (no checks), or None."""
    centroid = points.mean(axis=0)
    centred = points - centroid
    try:
        _, vecs = np.linalg.eigh(centred.T @ centred)
        normal = vecs[:, 0]
        bu, bv = _plane_basis(normal)
        u, v = centred @ bu, centred @ bv
        centre_uv, radius = _circle_algebraic([u - u.mean()], [v - v.mean()])
    except (np.linalg.LinAlgError, ValueError):
        return None
    centre_uv = centre_uv + np.array([u.mean(), v.mean()])
    centre = centroid + centre_uv[0] * bu + centre_uv[1] * bv
    if not (np.isfinite(centre).all() and math.isfinite(radius)):
        return None
    return centre, normal, radius


LocusModel = tuple[np.ndarray, np.ndarray] | tuple[np.ndarray, np.ndarray, float]
"""A joint's locus: a line (point, direction) or a circle (centre, normal, radius)."""


def _locus_distances(points: np.ndarray, model: LocusModel) -> np.ndarray:
    """Each point's distance to the line or the circle ``model``."""
    if len(model) == 2:
        return _line_distances(points, model)
    return _circle_distances(points, model)


def _circle_distances(
    points: np.ndarray, model: tuple[np.ndarray, np.ndarray, float]
) -> np.ndarray:
    centre, normal, radius = model
    d = points - centre
    h = d @ normal
    radial = np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - h * h, 0.0)) - radius
    return np.hypot(radial, h)


def _line_model(points: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    centroid = points.mean(axis=0)
    centred = points - centroid
    try:
        _, vecs = np.linalg.eigh(centred.T @ centred)
    except np.linalg.LinAlgError:
        return None
    return centroid, vecs[:, 2]


def _line_distances(points: np.ndarray, model: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    centroid, direction = model
    d = points - centroid
    along = d @ direction
    return np.sqrt(np.maximum(np.einsum("ij,ij->i", d, d) - along * along, 0.0))


def robust_inliers(points: np.ndarray, joint_type: JointType) -> tuple[np.ndarray, float] | None:
    """Which samples lie on one circle (R) or line (P): a trimmed least-squares fit.

    Fit, measure every sample's distance to the curve, estimate the noise scale
    from the median distance (robust to up to half the samples being bad), keep
    the samples within :data:`OUTLIER_SIGMAS` scales (never closer than
    :data:`OUTLIER_FLOOR`), refit, until the kept set stops changing. Runs on at
    most :data:`ROBUST_SAMPLES` strided samples, then tests all of them.

    Returns:
        (mask of inliers, threshold in m), or None when no sample is an outlier
        (or the geometry is too degenerate to say: the plain fit then reports it).
    """
    n = len(points)
    if n < 4:
        return None
    sub = points[:: max(1, n // ROBUST_SAMPLES)]
    fit_model = _line_model if joint_type == "P" else _circle_model
    keep = np.ones(len(sub), dtype=bool)
    model = None
    threshold = OUTLIER_FLOOR
    for _ in range(ROBUST_ITERATIONS):
        if keep.sum() < 3:
            return None
        model = fit_model(sub[keep])
        if model is None:
            return None
        dist = _locus_distances(sub, model)
        scale = float(np.median(dist[keep])) / RAYLEIGH_MEDIAN
        threshold = max(OUTLIER_SIGMAS * scale, OUTLIER_FLOOR)
        new = dist <= threshold
        if np.array_equal(new, keep):
            break
        keep = new
    assert model is not None
    mask = _all_distances(points, joint_type, model) <= threshold
    # Stationary runs at the start and end (the robot had not moved yet, or had
    # stopped) are kept whatever their distance: the paper's results use them.
    for run in (_still_run(points, threshold), -_still_run(points[::-1], threshold)):
        if run > 0:
            mask[:run] = True
        elif run < 0:
            mask[run:] = True
    if mask.all():
        return None
    return mask, threshold


def _ambiguous(sweep: Sweep, unit: str, scale: Callable[[float], float]) -> str:
    return (
        f"sweeps of similar length go opposite ways ({scale(sweep.length):.1f} and "
        f"{scale(sweep.opposite):.1f} {unit}): the positive direction (the longer one) is "
        "uncertain; give a joint log (--joint-log) to settle it"
    )


def _paper_disagrees(sweep: Sweep, unit: str, scale: Callable[[float], float]) -> str:
    return (
        "the paper's direction rule (first and last samples) gives the opposite of the "
        f"motion's longest one-way sweep ({scale(sweep.length):.1f} {unit}): the paper's "
        "sign is kept; --direction-rule robust follows the motion, a joint log settles it"
    )


def _all_distances(
    points: np.ndarray,
    joint_type: JointType,
    model: LocusModel,
) -> np.ndarray:
    """Every sample's distance to the model, chunk by chunk on contiguous (3, m) rows
    (a million samples: ~5x faster than on (N, 3) rows)."""
    out = np.empty(len(points))
    origin = np.asarray(model[0], dtype=float)
    axis = np.asarray(model[1], dtype=float)
    start = 0
    for block in _chunks(points, origin):
        h = axis @ block
        r2 = np.einsum("ij,ij->j", block, block)
        if joint_type == "P":
            d = np.sqrt(np.maximum(r2 - h * h, 0.0))
        else:
            radius = model[2] if len(model) == 3 else 0.0
            radial = np.sqrt(np.maximum(r2 - h * h, 0.0)) - radius
            d = np.sqrt(radial * radial + h * h)  # np.hypot is ~5x slower
        out[start : start + len(h)] = d
        start += len(h)
    return out


def _still_run(points: np.ndarray, radius: float) -> int:
    """How many samples at the start stay within ``radius`` of the first (0 if only it)."""
    step = 256
    for start in range(0, len(points), step):
        far = np.linalg.norm(points[start : start + step] - points[0], axis=1) > radius
        if far.any():
            run = start + int(far.argmax())
            return run if run > 1 else 0
    return len(points)


def fit_line(
    points: np.ndarray, source: str = "", direction_rule: DirectionRule = "robust"
) -> AxisFit:
    """Fit a prismatic joint's line (paper eq. 1-8).

    The direction is oriented along the motion, which is what the paper's
    requirement "motion in the positive direction" gives: ``paper``: first to last
    sample; ``robust``: along the longest one-way stretch (a take that goes out and
    back ends where it began).
    """
    centroid, scatter = _scatter(points)
    sigma, vecs = _principal(scatter, len(points))
    if sigma[0] < MIN_SPREAD:
        raise GeometryError("all points are the same point: the joint did not move", source)
    direction = vecs[0]
    notes: list[str] = []
    warnings: list[str] = []
    stride = max(1, len(points) // ANGLE_SAMPLES)
    along = (points[::stride] - centroid) @ direction
    sweep = longest_sweep(along, SWEEP_HYSTERESIS * float(np.hypot(sigma[1], sigma[2])))
    if direction_rule == "paper":
        flip = direction @ (points[-1] - points[0]) < 0
        if flip != (sweep.sign < 0):
            warnings.append(_paper_disagrees(sweep, "mm", lambda v: v * 1e3))
    else:
        flip = sweep.sign < 0
        notes.extend(sweep.notes("mm", lambda v: v * 1e3))
    if flip:
        direction = -direction
    if sweep.ambiguous:
        warnings.append(_ambiguous(sweep, "mm", lambda v: v * 1e3))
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
        notes=tuple(notes),
        warnings=tuple(warnings),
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
        raise ShortArcError(
            f"arc too short for its noise: its plane is not determined (the arc's width is "
            f"only {flatness:.1f} x its out-of-plane scatter); sweep the joint further",
            source,
            flatness,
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
        radial = np.sqrt(du * du + dv * dv) - radius  # np.hypot is ~5x slower
        radial_sq += float(radial @ radial)
        first = (-offset) % stride
        kept.append(np.arctan2(dv[first::stride], du[first::stride]))
        offset += len(uc)
    kept.append(np.array([np.arctan2(v[-1][-1] - centre_uv[1], u[-1][-1] - centre_uv[0])]))
    angles = np.unwrap(np.concatenate(kept))
    rms_radial = float(np.sqrt(radial_sq / len(points)))
    notes: list[str] = []
    warnings: list[str] = []
    # Out-and-back takes end where they began: the net angle says nothing, the
    # longest one-way sweep does (angles grow right-handed about ``normal``).
    noise_angle = rms_radial / radius if radius > 0 else 0.0
    sweep = longest_sweep(angles, SWEEP_HYSTERESIS * noise_angle)
    if direction_rule == "paper":
        cross = np.cross(points[-1] - centroid, points[0] - centroid)
        flip = normal @ cross < 0
        if flip != (sweep.sign < 0):
            warnings.append(_paper_disagrees(sweep, "deg", math.degrees))
    else:
        flip = sweep.sign < 0
        notes.extend(sweep.notes("deg", math.degrees))
    if sweep.ambiguous:
        warnings.append(_ambiguous(sweep, "deg", math.degrees))
    if flip:
        normal = -normal

    return AxisFit(
        axis=JointAxis("R", centre, normal),
        radius=radius,
        rms_radial=rms_radial,
        rms_plane=float(np.sqrt(plane_sq / len(points))),
        span=float(angles.max() - angles.min()),
        samples=len(points),
        method=method,
        flatness=flatness,
        points=points,
        notes=tuple(notes),
        warnings=tuple(warnings),
        sweep_ambiguous=sweep.ambiguous,
    )


def joint_coordinate(fit: AxisFit, points: np.ndarray) -> np.ndarray:
    """Each sample's coordinate about the fitted axis: unwrapped angle (R, rad,
    right-handed about the direction) or position along it (P, m)."""
    axis = fit.axis
    d = np.asarray(points, dtype=float) - axis.point
    if axis.joint_type == "P":
        return d @ axis.direction
    bu, bv = _plane_basis(axis.direction)
    return np.unwrap(np.arctan2(d @ bv, d @ bu))


def sign_by_joint_values(fit: AxisFit, joint_values: np.ndarray) -> AxisFit:
    """Sign the axis so that the joint's own values grow positively about / along it.

    The sign of the correlation between the joint values and the coordinate about
    the axis decides; it holds for any motion (out and back, several sweeps).
    """
    q = np.asarray(joint_values, dtype=float)
    along = joint_coordinate(fit, fit.points)
    if len(q) != len(along) or len(q) < 2:
        return fit
    dq, da = q - q.mean(), along - along.mean()
    corr = float(dq @ da)
    scale = float(np.linalg.norm(dq) * np.linalg.norm(da))
    if corr == 0.0 or scale == 0.0:
        return replace(
            fit,
            warnings=(
                *fit.warnings,
                "the joint log does not move with the samples (no correlation): its "
                "direction was not used",
            ),
        )
    axis = fit.axis
    if corr < 0:
        axis = JointAxis(axis.joint_type, axis.point, -axis.direction)
    agreement = abs(corr) / scale
    warnings = tuple(w for w in fit.warnings if "opposite ways" not in w)
    if agreement < JOINT_LOG_AGREEMENT:
        warnings = (
            *warnings,
            f"the joint log and the motion about the axis agree only weakly (correlation "
            f"{agreement:.2f}): is it this joint's log, and in step with the samples?",
        )
    return replace(
        fit,
        axis=axis,
        direction_source="joint-log",
        notes=(
            *fit.notes,
            f"positive direction from the joint log (correlation {agreement:.3f})",
        ),
        warnings=warnings,
    )


def fit_messages(fits: Sequence[AxisFit] | None) -> tuple[list[str], list[str]]:
    """Per-joint notes and warnings of the fits, prefixed with the joint number."""
    notes: list[str] = []
    warnings: list[str] = []
    for j, fit in enumerate(fits or (), start=1):
        notes.extend(f"joint {j}: {n}" for n in fit.notes)
        warnings.extend(f"joint {j}: {w}" for w in fit.warnings)
    return notes, warnings


__all__ = [
    "ANGLE_SAMPLES",
    "COLLINEAR_RATIO",
    "GEOMETRIC_FIT_MAX_POINTS",
    "JOINT_LOG_AGREEMENT",
    "MIN_FLATNESS",
    "MIN_SPREAD",
    "OUTLIER_FLOOR",
    "OUTLIER_SIGMAS",
    "SIMILAR_SWEEPS",
    "SWEEP_HYSTERESIS",
    "AxisFit",
    "JointAxis",
    "ShortArcError",
    "Sweep",
    "fit_circle",
    "fit_line",
    "fit_messages",
    "joint_coordinate",
    "longest_sweep",
    "robust_inliers",
    "sign_by_joint_values",
]
