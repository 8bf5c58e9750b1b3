"""Where the tracked point was at the recording pose: the point every joint's locus meets.

Each joint's full circle (revolute) or line (prismatic) passes through the tracked
point as it was at the recording pose, sampled or not: where the loci meet is its
first estimate (the refinement's start, the reports' tracked point). Two loci can
meet at more than one point: a planar 2R arm's two circles meet at the tracked point
and at its mirror across the line of the axes, and both fit every sample exactly, so
no refinement can undo the wrong one. The recording says which is right: each sweep
passes through the recording pose (the protocol holds every other joint there), and
the mirror point lies off the stretch some joint swept. Where the sweeps cannot tell
the candidates apart, the first is taken and a warning names both and what settles it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from dhscope.identify.geometry.fits import AxisFit, _plane_basis, joint_coordinate
from dhscope.identify.io.recording import Recording

Evidence = Literal["single", "sweeps", "pose", "none", "unplaced"]
"""What chose the tracked point. ``single``: the loci meet at one point. ``sweeps``:
the others lie off some joint's swept stretch. ``pose``: the sweeps could not tell (or
one locus alone was left), the recording pose could (where ``recording.yaml``'s start
and home, or a joint log, put each joint's sample at that pose). ``none``: nothing
could: the first was taken. ``unplaced``: one locus alone (the other joints tracked
offset points) and nothing to place the pose on it: a point of it was taken."""

HOME_POINT_PHASES = 720
"""Phases (every 0.5 deg) of the last circle (or positions along the last line) tried
as starts of the search for the points where the loci meet."""

HOME_POINT_CANDIDATES = 200
"""Recorded samples per joint also tried as starts (evenly strided)."""

POLISH_STEP = 1e-7
"""Finite-difference step (m) of the 3-parameter polish of a candidate point."""

POLISH_ITERATIONS = 50
"""Most Gauss-Newton steps of that polish (it converges in 3-6 on meeting loci)."""

POLISH_CONVERGED = 1e-13
"""A polish step under this (m) ends it: far below any recording's resolution."""

MEET_SIGMAS = 5.0
"""A point is where the loci meet when it lies within this many noise scales (the
fits' RMS residuals) of every joint's locus: fitted loci pass within a fraction of
the noise of the true point, a near miss of two circles is centimetres off."""

MEET_FLOOR = 1e-6
"""...or within this (m) when the recording is noise-free: points written to the
nanometre (``simulate.POINT_DIGITS``) meet to well under it."""

SWEEP_TEST_SAMPLES = 4000
"""Samples per joint (evenly strided, the first and last kept) whose extent is compared
with a candidate: a million-sample sweep of a full turn keeps a sample every 0.09 deg,
and the ends themselves are kept."""

SETTLE_RATIO = 3.0
"""The sweeps settle the choice when every other candidate is at least this many
times further from some joint's swept stretch than the chosen one..."""

SETTLE_SIGMAS = 10.0
"""...and further by more than this many noise scales (plus :data:`MEET_FLOOR`): a
candidate inside a sweep is off it by the noise only, one beyond a sweep's end by
its distance from that end."""

TRAVEL_AGREEMENT = 0.05
"""``recording.yaml``'s start and end describe a joint's samples when the motion from
the first to the last sample matches |end - start| within this fraction: only then is
the first sample taken as being at the start (the pose hint of :func:`pose_hints`)."""

SHOWN_CANDIDATES = 3
"""A message lists at most this many candidates and counts the rest: loci that
coincide along a stretch (two joints on one axis, recorded without noise) meet at
hundreds of points, and a line naming each one is unreadable."""

LINE_SCAN_MARGIN = 1.0
"""A last prismatic joint's line is scanned over its travel extended by this many
times the whole recording's extent on each side (other loci can meet it there)."""


@dataclass(frozen=True)
class TrackedPointChoice:
    """The tracked point at the recording pose, and the other points where the loci meet."""

    point: np.ndarray
    """(3,) the chosen point, base frame (m)."""
    candidates: tuple[np.ndarray, ...]
    """Every distinct point where the loci meet (m), the chosen one first."""
    off_sweep: tuple[float, ...]
    """Per candidate: its largest distance from the stretch a joint swept (m)."""
    off_joint: tuple[int, ...]
    """Per candidate: the joint (1-based) of that largest distance."""
    decided: bool
    """The recording tells the chosen point from the others (always, with one candidate)."""
    joints: tuple[int, ...] = field(default_factory=tuple)
    """The joints (1-based) whose loci were met (those with a tracked offset are not)."""
    evidence: Evidence = "single"
    """What made the choice."""
    off_pose: tuple[float, ...] = ()
    """Per candidate: its largest distance (m) from where a joint's sample at the
    recording pose was predicted (:func:`pose_hints`); empty without hints."""

    @property
    def margin(self) -> float:
        """How much further the nearest rejected candidate is from the evidence that
        chose (the sweeps, or the predicted recording pose) (m); inf when the loci meet
        at one point only."""
        if len(self.candidates) < 2:
            return math.inf
        offs = self.off_pose if self.evidence == "pose" else self.off_sweep
        return offs[1] - offs[0]

    def notes(self) -> list[str]:
        """What the choice was and by how much, when there was one to make."""
        if self.evidence == "pose" and len(self.candidates) == 1:
            return [
                f"tracked point at the recording pose: only joint {self.joints[0]}'s locus "
                "passes through it (the others, if any, tracked offset points); taken where "
                "recording.yaml's start and home (or the joint log) put that pose"
            ]
        if len(self.candidates) < 2 or not self.decided:
            return []
        others = "; ".join(
            f"{float(np.linalg.norm(c - self.point)) * 1e3:.1f} mm away, {off * 1e3:.1f} mm "
            f"off joint {j}'s sweep"
            for c, off, j in zip(
                self.candidates[1:SHOWN_CANDIDATES],
                self.off_sweep[1:SHOWN_CANDIDATES],
                self.off_joint[1:SHOWN_CANDIDATES],
                strict=True,
            )
        ) + _more(len(self.candidates) - SHOWN_CANDIDATES, "; ")
        if self.evidence == "pose":
            rejected = ", ".join(
                f"{off * 1e3:.1f}" for off in self.off_pose[1:SHOWN_CANDIDATES]
            ) + _more(len(self.candidates) - SHOWN_CANDIDATES, ", ")
            return [
                f"tracked point at the recording pose: the joints' loci meet at "
                f"{len(self.candidates)} points and every sweep passes near each ({others}); "
                f"taken the one where recording.yaml's start and home (or the joint log) put "
                f"the recording pose (within {self.off_pose[0] * 1e3:.3f} mm; "
                f"{'the other' if len(self.candidates) == 2 else 'the others'}: {rejected} mm)"
            ]
        return [
            f"tracked point at the recording pose: the joints' loci meet at "
            f"{len(self.candidates)} points; taken the one every sweep passes through "
            f"(within {self.off_sweep[0] * 1e3:.3f} mm), not the "
            f"{'other' if len(self.candidates) == 2 else 'others'} ({others})"
        ]

    def warnings(self) -> list[str]:
        """Both candidates and what would settle them, when the sweeps cannot."""
        if self.evidence == "unplaced":
            return [
                f"tracked point at the recording pose: only joint {self.joints[0]}'s locus "
                "passes through it (the others, if any, tracked offset points), so any of its "
                "points fits; one was taken: the sweep's start and home in "
                "recording.yaml, or a joint log, settle it"
            ]
        if self.decided:
            return []
        more = _more(len(self.candidates) - SHOWN_CANDIDATES, " and ")
        shown = " and ".join(
            "(" + ", ".join(f"{v * 1e3:.1f}" for v in c) + ") mm"
            for c in self.candidates[:SHOWN_CANDIDATES]
        )
        apart = float(np.linalg.norm(self.candidates[1] - self.candidates[0]))
        offs = " and ".join(f"{off * 1e3:.3f}" for off in self.off_sweep[:SHOWN_CANDIDATES])
        which = "the mirrored one" if len(self.candidates) == 2 else "another of them"
        return [
            f"tracked point at the recording pose: the joints' loci meet at {shown}{more} "
            f"({'' if len(self.candidates) == 2 else 'the first two '}{apart * 1e3:.1f} mm "
            f"apart) and the sweeps do not tell them apart ({offs} mm "
            f"from the farthest sweep{', the first ' + str(SHOWN_CANDIDATES) if more else ''}): "
            "the first was taken, so the tracked point (not the "
            f"table) may be {which}; sweeps that pass through the recording pose and "
            "not through the other point (shorter ones), a joint log or recording.yaml's start "
            "and home, or a third joint settle it"
        ]

    def document(self) -> dict[str, object]:
        """The choice as plain data (SI), for the JSON report (every candidate)."""
        return {
            "point": [float(v) for v in self.point],
            "decided": self.decided,
            "evidence": self.evidence,
            "margin": None if math.isinf(self.margin) else float(self.margin),
            "candidates": [
                {
                    "point": [float(v) for v in c],
                    "off_sweep": float(off),
                    "farthest_sweep_joint": int(j),
                    **({"off_pose": float(self.off_pose[k])} if self.off_pose else {}),
                }
                for k, (c, off, j) in enumerate(
                    zip(self.candidates, self.off_sweep, self.off_joint, strict=True)
                )
            ],
        }


def _more(count: int, joiner: str) -> str:
    """``" and 12 more"``: what a message adds for the candidates it does not list."""
    return f"{joiner}{count} more" if count > 0 else ""


def locus_residuals(p: np.ndarray, fits: Sequence[AxisFit]) -> np.ndarray:
    """Per point of ``p`` (..., 3): its offsets from every joint's locus (..., k).

    Revolute: distance along the axis and radial distance minus the radius; prismatic:
    the three components of the offset from the line.
    """
    out = []
    for fit in fits:
        c, n = fit.axis.point, fit.axis.direction
        rel = p - c
        axial = rel @ n
        if fit.axis.joint_type == "R":
            radial = np.linalg.norm(rel - np.multiply.outer(axial, n), axis=-1)
            out += [axial, radial - fit.radius]
        else:
            perp = rel - np.multiply.outer(axial, n)
            out += [perp[..., 0], perp[..., 1], perp[..., 2]]
    return np.stack(out, axis=-1)


def _locus_distances(p: np.ndarray, fits: Sequence[AxisFit]) -> np.ndarray:
    """Distance of each point of ``p`` (..., 3) from each joint's locus (..., k) (m), in
    one pass over the points (the candidates are hundreds where a circle fits all of a
    locus alike: one call per point and pair took seconds)."""
    res = locus_residuals(p, fits)
    out, col = [], 0
    for fit in fits:
        width = 2 if fit.axis.joint_type == "R" else 3
        out.append(np.sqrt((res[..., col : col + width] ** 2).sum(axis=-1)))
        col += width
    return np.stack(out, axis=-1)


def polish(p: np.ndarray, fits: Sequence[AxisFit]) -> np.ndarray:
    """Gauss-Newton on the distances to every locus, from each start of ``p`` ((3,) or
    (K, 3)) at once (3 unknowns each: no scipy needed, which keeps scipy out of a plain
    ``identify``'s imports). Minimum-norm steps: a tangent meeting (a stretched arm's
    circles) leaves a direction undetermined, and the point stays put along it."""
    p = np.array(p, dtype=float)
    single = p.ndim == 1
    p = np.atleast_2d(p)
    eye = np.eye(3) * POLISH_STEP
    for _ in range(POLISH_ITERATIONS):
        r = locus_residuals(p, fits)
        jac = np.stack(
            [
                (locus_residuals(p + e, fits) - locus_residuals(p - e, fits)) / (2 * POLISH_STEP)
                for e in eye
            ],
            axis=-1,
        )
        step = -np.einsum("kij,kj->ki", np.linalg.pinv(jac), r)
        p += step
        if np.abs(step).max() < POLISH_CONVERGED:
            break
    return p[0] if single else p


def _local_minima(cost: np.ndarray, circular: bool) -> np.ndarray:
    """Indices where ``cost`` is no larger than both neighbours."""
    if circular:
        prev, nxt = np.roll(cost, 1), np.roll(cost, -1)
    else:
        prev = np.concatenate([[np.inf], cost[:-1]])
        nxt = np.concatenate([cost[1:], [np.inf]])
    return np.flatnonzero((cost <= prev) & (cost <= nxt))


def _strided(points: np.ndarray, count: int) -> np.ndarray:
    """At most about ``count`` evenly strided points, the last one kept."""
    stride = max(1, len(points) // count)
    kept = points[::stride]
    return kept if len(points) == 0 or stride == 1 else np.vstack([kept, points[-1:]])


def _scan(fits: Sequence[AxisFit]) -> np.ndarray:
    """Points along the last joint's locus: its circle's phases, or its line over the
    travel widened by :data:`LINE_SCAN_MARGIN` times the recording's extent."""
    last = fits[-1]
    c, n = last.axis.point, last.axis.direction
    if last.axis.joint_type == "R":
        u, w = _plane_basis(n)
        ph = np.linspace(0, 2 * math.pi, HOME_POINT_PHASES, endpoint=False)
        return c + last.radius * (np.outer(np.cos(ph), u) + np.outer(np.sin(ph), w))
    every = np.concatenate([_strided(f.points, SWEEP_TEST_SAMPLES) for f in fits])
    extent = float(np.linalg.norm(np.ptp(every, axis=0)))
    along = (last.points - c) @ n
    t = np.linspace(
        float(along.min()) - LINE_SCAN_MARGIN * extent,
        float(along.max()) + LINE_SCAN_MARGIN * extent,
        HOME_POINT_PHASES,
    )
    return c + np.outer(t, n)


def _recorded(fit: AxisFit) -> np.ndarray:
    """A joint's samples tried as starts (:data:`HOME_POINT_CANDIDATES`, evenly strided)."""
    return fit.points[:: max(1, len(fit.points) // HOME_POINT_CANDIDATES)]


def _starts(fits: Sequence[AxisFit]) -> np.ndarray:
    """Starts of the search: each joint's recorded sample nearest every locus, and the
    local minima of the loci's misfit along the last locus."""
    scan = _scan(fits)
    cost = (locus_residuals(scan, fits) ** 2).sum(axis=1)
    # Recorded samples first: equally good starts keep their order (see the caller).
    starts = []
    for fit in fits:
        cand = _recorded(fit)
        starts.append(cand[[int(np.argmin((locus_residuals(cand, fits) ** 2).sum(axis=1)))]])
    starts.append(scan[_local_minima(cost, fits[-1].axis.joint_type == "R")])
    return np.concatenate(starts)


def _nearest_every_locus(fits: Sequence[AxisFit]) -> np.ndarray:
    """Among every joint's tried samples and the last locus's scan, the point nearest
    every locus (the first of equals): where all of a locus fits alike, the first
    guess the identification always made, so that the tables it gave stay."""
    cand = np.concatenate([*(_recorded(f) for f in fits), _scan(fits)])
    return cand[int(np.argmin((locus_residuals(cand, fits) ** 2).sum(axis=1)))]


def noise_scale(fits: Sequence[AxisFit]) -> float:
    """The largest RMS distance of a joint's samples from its fitted locus (m)."""
    out = 0.0
    for fit in fits:
        plane = fit.rms_plane if math.isfinite(fit.rms_plane) else 0.0
        out = max(out, float(math.hypot(fit.rms_radial, plane)))
    return out


@dataclass(frozen=True)
class _Swept:
    """The stretch of its locus a joint swept, as :func:`off_sweep` measures against it."""

    coord: np.ndarray
    """Joint coordinates (rad, m) of the strided samples (:data:`SWEEP_TEST_SAMPLES`)."""
    lo: float
    """Smallest coordinate."""
    hi: float
    """Largest coordinate."""
    ends: np.ndarray
    """(2, 3) the samples at ``lo`` and ``hi``."""


def _swept(fit: AxisFit) -> _Swept:
    kept = _strided(fit.points, SWEEP_TEST_SAMPLES)
    coord = joint_coordinate(fit, kept)
    ends = kept[[int(np.argmin(coord)), int(np.argmax(coord))]]
    return _Swept(coord, float(coord.min()), float(coord.max()), ends)


def off_sweep(p: np.ndarray, fit: AxisFit, swept: _Swept | None = None) -> float:
    """Distance (m) of ``p`` from the stretch of its locus the joint swept.

    Inside the swept angle (revolute) or travel (prismatic), that is its distance from
    the locus; beyond it, its distance from the nearer end sample. ``swept``: the
    fit's :func:`_swept`, when several points are measured against one sweep.
    """
    s = _swept(fit) if swept is None else swept
    axis = fit.axis
    here = float(joint_coordinate(fit, p[None, :])[0])
    if axis.joint_type == "R":
        if s.hi - s.lo >= 2 * math.pi:
            inside = True
        else:
            # The candidate's angle in the sweep's unwrapped turn, from its start.
            shifted = s.lo + (here - s.lo) % (2 * math.pi)
            inside = shifted <= s.hi
    else:
        inside = s.lo <= here <= s.hi
    if inside:
        return float(_locus_distances(p, [fit])[0])
    return float(np.linalg.norm(s.ends - p, axis=1).min())


def _settled(offs: Sequence[float], noise: float) -> bool:
    """The first of these sorted distances is clearly below the second."""
    return offs[1] > SETTLE_RATIO * offs[0] and offs[1] - offs[0] > (
        SETTLE_SIGMAS * noise + MEET_FLOOR
    )


def locate_tracked_point(
    fits: Sequence[AxisFit],
    skip: Sequence[int] = (),
    hints: Callable[[], Sequence[np.ndarray | None]] | None = None,
) -> TrackedPointChoice:
    """The tracked point at the recording pose, chosen among the points the loci meet at.

    Args:
        fits: The joints' fits, in joint order.
        skip: Joints (0-based) that tracked another point (a tracked offset): their
            loci do not pass through this one.
        hints: Gives per joint where its sample at the recording pose was (base frame,
            m), or None (:func:`pose_hints`): called only when the sweeps cannot decide.

    The candidates are polished from :func:`_starts`, kept where they lie within
    :data:`MEET_SIGMAS` noise scales of every locus (the best one always), and merged
    into their midpoint when it lies that close too (touching loci that noise made
    cross twice). The one nearest every joint's swept stretch (:func:`off_sweep`,
    largest over the joints) is taken; :data:`SETTLE_RATIO` and :data:`SETTLE_SIGMAS`
    say whether the others are far enough for the sweeps to have decided.
    """
    used = [j for j in range(len(fits)) if j not in skip] or list(range(len(fits)))
    chosen_fits = [fits[j] for j in used]
    noise = noise_scale(chosen_fits)
    meet = MEET_SIGMAS * noise + MEET_FLOOR
    polished = polish(_starts(chosen_fits), chosen_fits)
    misfit = _locus_distances(polished, chosen_fits).max(axis=1)
    # By misfit, in steps of the meeting tolerance: equally good starts keep their order.
    order = sorted(range(len(polished)), key=lambda k: math.floor(misfit[k] / meet))
    kept = np.empty((0, 3))
    for k in order:
        if len(kept) and misfit[k] > meet:
            break
        # Loci that touch (a stretched arm's circles) cross twice by noise, close
        # together: one meeting, whose best estimate is between the two crossings. The
        # first kept point whose midpoint with this one meets every locus takes it.
        middles = 0.5 * (kept + polished[k])
        meets = np.flatnonzero(_locus_distances(middles, chosen_fits).max(axis=1) <= meet)
        if len(meets):
            kept[meets[0]] = middles[meets[0]]
        else:
            kept = np.vstack([kept, polished[k]])
    distinct: list[np.ndarray] = list(kept)
    lone: Evidence | None = None
    if len(chosen_fits) < 2:
        # One locus: every point of it fits, and every sample lies on it: only the
        # recording pose can place the point on it; else a point of it, said.
        known = hints() if hints is not None else []
        hint = known[used[0]] if used[0] < len(known) else None
        start = _nearest_every_locus(chosen_fits) if hint is None else hint
        distinct = [polish(start, chosen_fits)]
        lone = "unplaced" if hint is None else "pose"
    offs = []
    swept = [_swept(f) for f in chosen_fits]
    for p in distinct:
        per_joint = [off_sweep(p, f, w) for f, w in zip(chosen_fits, swept, strict=True)]
        k = int(np.argmax(per_joint))
        offs.append((per_joint[k], used[k] + 1))
    ranked = sorted(range(len(distinct)), key=lambda i: offs[i][0])
    evidence: Evidence = lone or "single"
    off_pose: list[float] = []
    if len(distinct) > 1:
        evidence = "sweeps" if _settled([offs[i][0] for i in ranked], noise) else "none"
        known = (
            [h for j, h in enumerate(hints()) if h is not None and j in used]
            if evidence == "none" and hints is not None
            else []
        )
        if known:
            off_pose = [max(float(np.linalg.norm(p - h)) for h in known) for p in distinct]
            by_pose = sorted(range(len(distinct)), key=lambda i: off_pose[i])
            if _settled([off_pose[i] for i in by_pose], noise):
                ranked, evidence = by_pose, "pose"
    return TrackedPointChoice(
        point=distinct[ranked[0]].copy(),
        candidates=tuple(distinct[i] for i in ranked),
        off_sweep=tuple(offs[i][0] for i in ranked),
        off_joint=tuple(offs[i][1] for i in ranked),
        decided=evidence not in ("none", "unplaced"),
        joints=tuple(j + 1 for j in used),
        evidence=evidence,
        off_pose=tuple(off_pose[i] for i in ranked) if off_pose else (),
    )


def _rotate(p: np.ndarray, fit: AxisFit, turn: float) -> np.ndarray:
    """``p`` turned about (revolute) or moved along (prismatic) the fitted axis."""
    c, n = fit.axis.point, fit.axis.direction
    if fit.axis.joint_type == "P":
        return p + turn * n
    v = p - c
    cos, sin = math.cos(turn), math.sin(turn)
    return c + v * cos + np.cross(n, v) * sin + n * float(n @ v) * (1 - cos)


def pose_hints(
    recording: Recording, fits: Sequence[AxisFit], home: np.ndarray | None
) -> list[np.ndarray | None]:
    """Per joint, where the tracked point was when that joint was at the recording pose.

    From a joint log (the joint's value per sample: the samples' coordinate about the
    axis against it, at ``home``), else from ``recording.yaml``'s start and home (the
    first sample taken at the start, when the motion to the last sample matches
    |end - start| within :data:`TRAVEL_AGREEMENT`), else None.
    """
    out: list[np.ndarray | None] = []
    meta = recording.meta
    for j, (jr, fit) in enumerate(zip(recording.joints, fits, strict=True)):
        points = _strided(jr.points, SWEEP_TEST_SAMPLES)
        if len(points) < 2:
            out.append(None)
            continue
        coord = joint_coordinate(fit, points)
        if (
            jr.joint_values is not None
            and home is not None
            and len(jr.joint_values) == len(jr.points)
        ):
            q = np.asarray(jr.joint_values, dtype=float)
            q = _strided(q[:, None], SWEEP_TEST_SAMPLES)[:, 0]
            sign = 1.0 if float((q - q.mean()) @ (coord - coord.mean())) >= 0 else -1.0
            at_home = sign * float(home[j]) + float(np.median(coord - sign * q))
            out.append(_rotate(points[0], fit, at_home - float(coord[0])))
            continue
        m = meta[j] if meta is not None and j < len(meta) else None
        if m is None or m.start is None or m.end is None or m.end == m.start:
            out.append(None)
            continue
        moved = float(coord[-1] - coord[0])
        travel = m.end - m.start
        if abs(abs(moved) - abs(travel)) > TRAVEL_AGREEMENT * abs(travel):
            out.append(None)
            continue
        sign = 1.0 if moved * travel > 0 else -1.0
        out.append(_rotate(points[0], fit, sign * (m.home - m.start)))
    return out


__all__ = [
    "HOME_POINT_CANDIDATES",
    "HOME_POINT_PHASES",
    "MEET_FLOOR",
    "MEET_SIGMAS",
    "SETTLE_RATIO",
    "SETTLE_SIGMAS",
    "SHOWN_CANDIDATES",
    "Evidence",
    "TrackedPointChoice",
    "locate_tracked_point",
    "locus_residuals",
    "noise_scale",
    "off_sweep",
    "polish",
    "pose_hints",
]
