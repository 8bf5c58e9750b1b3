"""One continuous take into one sweep per joint.

Engineers record one long take in which they jog each joint in turn, out and back
(home -> start -> end -> home), with pauses. This module finds, in the tracked
point's motion alone:

1. the still periods and the moving segments: the speed of the median-filtered
   positions (single-sample spikes do not move it) against a threshold between the
   still level and the moving level of the take;
2. which consecutive segments belong to one joint: their union lies on one circle
   (R) or one line (P) within the take's noise (measured in its still periods);
3. the n sweeps, each from the start of its first segment to the end of its last,
   given to the joints in the take order (the joint each sweep belongs to, in time
   order; without one, sweep k is joint k), and refuses, naming what it found and the
   likely cause, when there are not n or a sweep's curve is not its joint's (a line
   where a revolute joint is expected, an arc where a prismatic one is).

With a joint log (:func:`read_joint_log`: time-stamped joint values, e.g. a UR RTDE
or ROS ``joint_states`` CSV) the sweeps come from the log instead: the joint whose
value moves is the joint, and each sample's joint value is attached (it then signs
the axis, :func:`identify.fits.sign_by_joint_values`).

:func:`split_take` returns a :class:`TakeSplit` with the speed series and the
segments, which is what a timeline of the take draws (:func:`take_timeline`).

Long because a take is split by three routes (its motion, a joint log, a take order)
that share the speed series, the sweep checks and the refusals.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.ndimage import median_filter

from dhscope.identify.errors import RecordingError
from dhscope.identify.geometry.fits import (
    RAYLEIGH_MEDIAN,
    _circle_model,
    _line_model,
    _locus_distances,
    robust_inliers,
)
from dhscope.identify.io.recording import (
    MAX_FILE_BYTES,
    JointLog,
    JointRecording,
    JointType,
    Recording,
    seconds_from_stamps,
)
from dhscope.identify.io.regular_files import read_regular

SPIKE_FILTER = 5
"""Samples in the running median taken of the positions before the speed: removes
spikes up to 2 samples long (a marker swapped for a moment)."""

SPEED_WINDOW_S = 0.05
"""Half-width (s) of the central difference behind the speed: averages tracker noise
down without blurring the starts and stops of a jog (which take ~0.2 s)."""

MOVING_FRACTION = 0.05
"""Moving = speed above the still level plus this fraction of (moving - still level)..."""

STILL_FACTOR = 4.0
"""...or above this many times the still level, whichever is lower: a wrist joint
sweeping a point 5 mm off its axis moves at 1/50 of the shoulder's speed, still far
above the noise (the still level is the noise's speed). The slow ends of each move
fall below and are added back by :data:`EDGE_FACTOR`."""

EDGE_FACTOR = 2.0
"""Segments are widened while the speed stays above this many times the still level."""

MIN_MOVE_S = 0.15
"""Moving runs shorter than this (s) are noise or a bump, not a jog."""

MIN_STILL_S = 0.1
"""Still runs shorter than this (s) inside a motion are a reversal, not a pause."""

SAME_CURVE_SIGMAS = 6.0
"""Consecutive segments are one joint when the median distance of their union to one
circle (or line) is under this many noise scales..."""

SAME_CURVE_FLOOR = 3e-4
"""...or under this (m): two joints' arcs through the same home point are centimetres
apart a few degrees out, while one joint's out and back legs lie on one circle."""

STILL_LEVEL_PERCENTILE = 10.0
"""Percentile of the speed taken as the still level (takes pause between joints)."""

MOVING_LEVEL_PERCENTILE = 95.0
"""Percentile of the speed taken as the moving level."""

MAX_NOISE_SAMPLES = 50_000
"""Still samples used for the noise scale (strided)."""

MAXWELL_MEDIAN = 1.5382
"""Median of the length of an isotropic 3D Gaussian over its per-axis sigma."""

LOG_MOVING_FRACTION = 0.02
"""Joint log: a joint moves where its speed exceeds this fraction of its peak."""

STRAIGHT_RESIDUAL_RATIO = 1.5
"""A sweep within the take's tolerance of a line is straight (a prismatic joint's)
unless a circle fits it this many times closer: on a line, the circle's extra freedom
buys ~10-20 % under noise; on an arc whose sagitta is over the noise, the line's
residual is several times the circle's."""

ORDER_HINT = "give --take-order or --joint-log, or one file per joint"
"""What settles a take whose sweeps do not fit the joints in time order, in the
command line's words (front doors pass their own, :mod:`identify.inputs`)."""


@dataclass(frozen=True)
class Segment:
    """One moving stretch of the take, with the joint it was given to."""

    start: int
    """First sample index."""
    end: int
    """One past the last sample index."""
    t_start: float
    """Time of the first sample (s)."""
    t_end: float
    """Time of the last sample (s)."""
    joint: int
    """Joint (1-based) the segment belongs to; 0 before grouping."""


@dataclass(frozen=True)
class TakeSplit:
    """The take split into joints, and what the split saw (for reports and a timeline)."""

    times: np.ndarray
    """(N,) sample times (s)."""
    speed: np.ndarray
    """(N,) speed of the tracked point (m/s), spike-filtered and smoothed."""
    threshold: float
    """Speed above which a sample is moving (m/s)."""
    noise: float
    """Per-axis noise scale measured in the still periods (m)."""
    segments: tuple[Segment, ...]
    """Moving segments, in time order, each with its joint."""
    sweeps: tuple[Segment, ...]
    """Per joint (in joint order): from its first segment's start to its last's end."""
    source: str = "split by motion"
    """``split by motion`` or ``joint log FILE``."""
    order: tuple[int, ...] = ()
    """The joint of each sweep, in time order (empty: joint order, 1..n)."""
    order_given: bool = False
    """The order was given (a take order) or read (a joint log); False: sweep k was
    taken as joint k, the time order."""
    log_offset: float | None = None
    """Seconds added to the joint log's times to put them on the take's clock (the
    first motion in each, aligned); None: not split by a joint log."""

    @property
    def time_order(self) -> tuple[int, ...]:
        """The joint of each sweep, in time order."""
        return self.order or tuple(range(1, len(self.sweeps) + 1))

    def notes(self) -> list[str]:
        """One line per sweep: where it starts and ends; and how sweeps became joints."""
        spans = ", ".join(
            f"j{s.joint} {s.t_start:.2f}-{s.t_end:.2f} s ({s.end - s.start} samples)"
            for s in self.sweeps
        )
        order = ",".join(str(j) for j in self.time_order)
        if self.source.startswith("joint log"):
            how = f"joints moved in the order {order} (from the joint log)"
        elif self.order_given:
            how = f"sweeps taken as joints {order}, in time order (the take order given)"
        else:
            how = "sweeps taken in time order (sweep k taken as joint k)"
        return [
            f"take {self.source}: {len(self.segments)} moving segments, "
            f"{len(self.sweeps)} sweeps: {spans}",
            f"take {self.source}: {how}",
        ]


def _times(times: np.ndarray | None, count: int) -> tuple[np.ndarray, bool]:
    if times is None or len(times) != count or not np.isfinite(times).all():
        return np.arange(count, dtype=float), False
    t = np.asarray(times, dtype=float)
    if (np.diff(t) <= 0).any():
        return np.arange(count, dtype=float), False
    return t, True


def speed_series(points: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Speed (m/s) of the spike-filtered positions, by central differences over
    :data:`SPEED_WINDOW_S` either side."""
    filtered = median_filter(points, size=(SPIKE_FILTER, 1), mode="nearest")
    dt = float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    w = max(1, round(SPEED_WINDOW_S / dt)) if dt > 0 else 1
    n = len(points)
    lo = np.clip(np.arange(n) - w, 0, n - 1)
    hi = np.clip(np.arange(n) + w, 0, n - 1)
    span = np.maximum(times[hi] - times[lo], 1e-12)
    return np.linalg.norm(filtered[hi] - filtered[lo], axis=1) / span


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of the runs of True."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b)) for a, b in zip(edges[0::2], edges[1::2], strict=True)]


def moving_segments(
    points: np.ndarray, times: np.ndarray
) -> tuple[list[tuple[int, int]], np.ndarray, float, float]:
    """Moving runs (start, end), the speed, the threshold and the noise scale."""
    speed = speed_series(points, times)
    still_level = float(np.percentile(speed, STILL_LEVEL_PERCENTILE))
    moving_level = float(np.percentile(speed, MOVING_LEVEL_PERCENTILE))
    threshold = min(
        still_level + MOVING_FRACTION * (moving_level - still_level), STILL_FACTOR * still_level
    )
    moving = speed > threshold
    # Close short pauses (reversals), then drop short moves (bumps).
    for a, b in _runs(~moving):
        if a > 0 and b < len(moving) and times[b - 1] - times[a] < MIN_STILL_S:
            moving[a:b] = True
    runs = [(a, b) for a, b in _runs(moving) if times[b - 1] - times[a] >= MIN_MOVE_S]
    edge = min(EDGE_FACTOR * still_level, threshold)
    widened = []
    for a, b in runs:
        while a > 0 and speed[a - 1] > edge:
            a -= 1
        while b < len(speed) and speed[b] > edge:
            b += 1
        widened.append((a, b))
    merged: list[tuple[int, int]] = []
    for a, b in widened:
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(b, merged[-1][1]))
        else:
            merged.append((a, b))
    still = np.ones(len(points), dtype=bool)
    for a, b in merged:
        still[a:b] = False
    return merged, speed, threshold, _still_noise(points, still)


def _still_noise(points: np.ndarray, still: np.ndarray) -> float:
    """Per-axis noise scale from the spread of each still run about its median."""
    dev = []
    for a, b in _runs(still):
        if b - a >= 5:
            block = points[a:b]
            dev.append(np.linalg.norm(block - np.median(block, axis=0), axis=1))
    if not dev:
        return 0.0
    all_dev = np.concatenate(dev)[:: max(1, sum(map(len, dev)) // MAX_NOISE_SAMPLES)]
    return float(np.median(all_dev)) / MAXWELL_MEDIAN


def _same_curve(
    group: np.ndarray, segment: np.ndarray, joint_type: JointType, tolerance: float
) -> bool:
    """Whether a segment continues a group's curve: one robust fit of both, and the
    median distance of each part to it within ``tolerance`` (each part on its own:
    a short leg of the next joint must not pass as the group's outliers)."""
    union = np.concatenate([group, segment])
    sub = union[:: max(1, len(union) // 4000)]
    if len(sub) < 4:
        return True
    found = robust_inliers(sub, joint_type)
    fitted = sub if found is None else sub[found[0]]
    model = _line_model(fitted) if joint_type == "P" else _circle_model(fitted)
    if model is None:
        return False
    for part in (group, segment):
        part = part[:: max(1, len(part) // 2000)]
        if float(np.median(_locus_distances(part, model))) > tolerance:
            return False
    return True


def check_take_order(order: Sequence[int], n: int, source: str) -> tuple[int, ...]:
    """The take order as joints 1..n, each once (refused otherwise, naming ``source``)."""
    given = tuple(int(j) for j in order)
    if sorted(given) != list(range(1, n + 1)):
        shown = ",".join(str(j) for j in given)
        raise RecordingError(
            f"take order {shown} is not the joints 1..{n} each once (the joint each sweep "
            "belongs to, in time order)",
            source,
        )
    return given


CurveKind = Literal["line", "arc", "either"]
"""What a sweep's points trace: a line, an arc, or too little of either to tell."""


def _curve_kind(points: np.ndarray, tolerance: float) -> CurveKind:
    """Whether a sweep traces a line (a prismatic joint's) or an arc (a revolute one's)."""
    sub = points[:: max(1, len(points) // 4000)]
    line = _line_model(sub)
    if line is None:
        return "either"
    off_line = float(np.median(_locus_distances(sub, line)))
    if off_line > tolerance:
        return "arc"
    circle = _circle_model(sub)
    if circle is None:
        return "line"
    off_circle = float(np.median(_locus_distances(sub, circle)))
    return "line" if off_line <= STRAIGHT_RESIDUAL_RATIO * off_circle else "either"


def split_take(
    points: np.ndarray,
    times: np.ndarray | None,
    joint_types: str,
    *,
    source: str = "take",
    order: Sequence[int] | None = None,
    order_hint: str = ORDER_HINT,
) -> TakeSplit:
    """Split a continuous take into one sweep per joint, by its motion alone.

    Args:
        points: (N, 3) tracked point (m), in time order.
        times: (N,) times (s), or None (the sample index is used, said in seconds).
        joint_types: R/P per joint: the number of sweeps expected and each one's curve.
        source: The file, for messages.
        order: The joint (1-based) each sweep belongs to, in time order; None: sweep k
            is joint k.
        order_hint: What settles the order, said after the likely cause in a refusal.

    Raises:
        RecordingError: the take does not split into ``len(joint_types)`` sweeps, or a
            sweep's curve is not its joint's (a line for a revolute joint, an arc for
            a prismatic one).
    """
    points = np.asarray(points, dtype=float)
    t, _ = _times(times, len(points))
    n = len(joint_types)
    joints = check_take_order(order, n, source) if order is not None else tuple(range(1, n + 1))
    # The curve each sweep must follow, in time order.
    expected = "".join(joint_types[j - 1] for j in joints)
    cause = f"were the joints moved in another order? {order_hint}"
    runs, speed, threshold, noise = moving_segments(points, t)
    if not runs:
        raise RecordingError("the take has no moving segment: did the robot move?", source)
    tolerance = max(SAME_CURVE_SIGMAS * RAYLEIGH_MEDIAN * noise, SAME_CURVE_FLOOR)
    groups: list[list[tuple[int, int]]] = []
    for run in runs:
        if groups:
            # Beyond n groups the split has failed; keep grouping so the message counts sweeps.
            letter = expected[min(len(groups), n) - 1]
            joint_type: JointType = "P" if letter == "P" else "R"
            group = np.concatenate([points[a:b] for a, b in groups[-1]])
            if _same_curve(group, points[run[0] : run[1]], joint_type, tolerance):
                groups[-1].append(run)
                continue
        groups.append([run])
    if len(groups) != n:
        found = "; ".join(
            f"{t[g[0][0]]:.2f}-{t[g[-1][1] - 1]:.2f} s"
            + (f" ({len(g)} segments)" if len(g) > 1 else "")
            for g in groups
        )
        raise RecordingError(
            f"the take splits into {len(groups)} sweeps, not the {n} joints expected "
            f"({found}): {cause}",
            source,
        )
    for k, (runs_of_sweep, joint) in enumerate(zip(groups, joints, strict=True), start=1):
        swept = np.concatenate([points[a:b] for a, b in runs_of_sweep])
        curve = _curve_kind(swept, tolerance)
        if curve != "either" and (curve == "line") != (joint_types[joint - 1] == "P"):
            what = "a straight line" if curve == "line" else "an arc"
            kind = "revolute" if curve == "line" else "prismatic"
            span = f"{t[runs_of_sweep[0][0]]:.2f}-{t[runs_of_sweep[-1][1] - 1]:.2f} s"
            raise RecordingError(
                f"sweep {k} of the take ({span}) is {what} where joint {joint} ({kind}) "
                f"is expected: {cause}",
                source,
            )
    segments = tuple(
        Segment(a, b, float(t[a]), float(t[b - 1]), j)
        for j, group in zip(joints, groups, strict=True)
        for a, b in group
    )
    sweeps = tuple(
        sorted(
            (
                Segment(g[0][0], g[-1][1], float(t[g[0][0]]), float(t[g[-1][1] - 1]), j)
                for j, g in zip(joints, groups, strict=True)
            ),
            key=lambda s: s.joint,
        )
    )
    return TakeSplit(
        t, speed, threshold, noise, segments, sweeps, order=joints, order_given=order is not None
    )


_TIME_NAMES = ("time", "timestamp", "t", "%time", "field.header.stamp", "stamp", "time_s")


def read_joint_log(path: str | Path, n_joints: int | None) -> JointLog:
    """Read a joint log CSV: a header row, a time column, one column per joint.

    Joint columns, in order of preference: UR RTDE's ``actual_q_0..``, ROS's
    ``field.position0..`` / ``position_0..``, else every other numeric column
    (there must then be exactly ``n_joints``; None: any number, checked when the
    robot is known, :func:`log_for_joints`). Times in nanoseconds (ROS stamps)
    are converted to seconds.
    """
    source = str(path)
    data = read_regular(path, max_bytes=MAX_FILE_BYTES, what="joint log")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise RecordingError(f"the joint log is not UTF-8 text ({exc.reason})", source) from None
    return parse_joint_log(text, source, n_joints)


def parse_joint_log(text: str, source: str, n_joints: int | None) -> JointLog:
    """A joint log's text (an upload's, a file's) read as :func:`read_joint_log` reads."""
    first = text.split("\n", 1)[0]
    delimiter = "\t" if "\t" in first else ("," if "," in first else " ")
    header = [h.strip().strip('"') for h in first.split(delimiter if delimiter != " " else None)]
    lower = [h.lower() for h in header]
    time_col = next((lower.index(n) for n in _TIME_NAMES if n in lower), 0)
    joint_cols = [i for i, h in enumerate(lower) if h.startswith("actual_q_")]
    if not joint_cols:
        joint_cols = [i for i, h in enumerate(lower) if "position" in h]
    if not joint_cols:
        joint_cols = [i for i in range(len(header)) if i != time_col]
    if n_joints is not None and len(joint_cols) != n_joints:
        raise RecordingError(
            f"joint log has {len(joint_cols)} joint columns "
            f"({', '.join(header[i] for i in joint_cols)}), the robot {n_joints} joints",
            source,
        )
    try:
        # Only the columns used: a ROS log also holds frame ids and joint names.
        table = np.loadtxt(
            io.StringIO(text),
            delimiter=None if delimiter == " " else delimiter,
            skiprows=1,
            ndmin=2,
            usecols=[time_col, *joint_cols],
        )
    except (ValueError, IndexError) as exc:
        raise RecordingError(f"joint log is not a numeric table ({exc})", source) from None
    time_col, joint_cols = 0, list(range(1, len(joint_cols) + 1))
    times = seconds_from_stamps(table[:, time_col])
    if len(times) < 2 or (np.diff(times) <= 0).any():
        raise RecordingError("joint log times must increase", source)
    return JointLog(times - times[0], table[:, joint_cols], source)


def split_by_joint_log(
    points: np.ndarray, times: np.ndarray | None, joint_types: str, log: JointLog, source: str
) -> tuple[TakeSplit, np.ndarray]:
    """Split a take by a joint log: each joint's sweep is where its value moves.

    The log's clock is aligned to the take's by the first motion in each (tracker
    and controller clocks are rarely shared).

    Returns:
        The split and the (N, n) joint values at the take's samples.
    """
    points = np.asarray(points, dtype=float)
    t, has_times = _times(times, len(points))
    if not has_times:
        raise RecordingError("a joint log needs the take's sample times", source)
    n = len(joint_types)
    if log.values.shape[1] != n:
        raise RecordingError(
            f"joint log has {log.values.shape[1]} joints, expected {n}", log.source
        )
    runs, speed, threshold, noise = moving_segments(points, t)
    q_speed = np.abs(np.gradient(log.values, log.times, axis=0))
    peak = q_speed.max(axis=0)
    if (peak <= 0).any():
        still = [str(j + 1) for j in np.flatnonzero(peak <= 0)]
        raise RecordingError(f"joint log: joint(s) {', '.join(still)} never move", log.source)
    moving_log = q_speed > LOG_MOVING_FRACTION * peak
    first_log = float(log.times[np.flatnonzero(moving_log.any(axis=1))[0]])
    offset = (float(t[runs[0][0]]) if runs else float(t[0])) - first_log
    log_t = log.times + offset
    q = np.column_stack([np.interp(t, log_t, log.values[:, j]) for j in range(n)])
    sweeps = []
    for j in range(n):
        moving = moving_log[:, j]
        t0, t1 = log_t[np.flatnonzero(moving)[[0, -1]]]
        a, b = int(np.searchsorted(t, t0)), int(np.searchsorted(t, t1, side="right"))
        if b - a < 3:
            raise RecordingError(
                f"joint {j + 1} moves at {t0:.2f}-{t1:.2f} s in the log, outside the take",
                log.source,
            )
        sweeps.append(Segment(a, b, float(t[a]), float(t[b - 1]), j + 1))
    in_time = tuple(s.joint for s in sorted(sweeps, key=lambda s: s.t_start))
    split = TakeSplit(
        t,
        speed,
        threshold,
        noise,
        tuple(sweeps),
        tuple(sweeps),
        f"joint log {log.source}",
        order=in_time,
        order_given=True,
        log_offset=offset,
    )
    return split, q


def is_take(recording: Recording, joint_types: str, joint_log: object = None) -> bool:
    """Whether a recording is one continuous take to split: one file with sample
    times (a tracker export, a ``t,x,y,z`` file, a bag) and several joints expected, or
    a joint log given (or recorded with it)."""
    if recording.n_joints != 1 or recording.joints[0].times is None:
        return False
    return len(joint_types) > 1 or joint_log is not None or recording.joint_log is not None


def log_for_joints(
    log: JointLog, n_joints: int, joint_names: Sequence[str] | None = None
) -> tuple[JointLog, str]:
    """The columns of a joint log that are the robot's joints, in joint order.

    A log with joint names (a ROS ``JointState``) is matched by name to the robot's
    joints when they are known (exactly, else by a unique name ending with the robot's:
    ``ur3_shoulder_pan_joint`` for ``shoulder_pan_joint``); otherwise its columns are
    taken in message order, and there must be as many as joints.

    Returns:
        The log of ``n_joints`` columns and a note saying how they were chosen ("" for a
        log without names, in joint order).

    Raises:
        RecordingError: The columns cannot be told apart as the robot's joints.
    """
    k = log.values.shape[1]
    if joint_names and log.names and len(joint_names) == n_joints:
        columns = [_named_column(name, log.names) for name in joint_names]
        if all(c is not None for c in columns):
            picked = [c for c in columns if c is not None]
            names = tuple(log.names[c] for c in picked)
            note = f"joint log {log.source}: joints matched by name ({', '.join(names)})"
            return JointLog(log.times, log.values[:, picked], log.source, names), note
    if k == n_joints:
        how = "in message order" if log.names else ""
        shown = f" ({', '.join(log.names)})" if log.names else ""
        note = f"joint log {log.source}: joints {how}{shown}" if how else ""
        return log, note
    listed = f" ({', '.join(log.names)})" if log.names else ""
    hint = (
        "; none match the robot's joint names"
        if joint_names and log.names
        else "; give the robot (--robot or a URDF) so they are matched by name"
        if log.names
        else ""
    )
    raise RecordingError(
        f"joint log has {k} joints{listed}, the robot {n_joints}{hint}", log.source
    )


def _named_column(name: str, names: Sequence[str]) -> int | None:
    if name in names:
        return names.index(name)
    ends = [i for i, n in enumerate(names) if n.endswith(name)]
    return ends[0] if len(ends) == 1 else None


def split_recording(
    recording: Recording,
    joint_types: str,
    joint_log: str | Path | JointLog | None = None,
    *,
    order: Sequence[int] | None = None,
    order_hint: str = ORDER_HINT,
    joint_names: Sequence[str] | None = None,
) -> tuple[Recording, TakeSplit]:
    """A one-file take -> one recording per joint (orientation and joint values kept).

    Args:
        recording: The take (one joint recording with times).
        joint_types: R/P per joint.
        joint_log: A joint log file (``--joint-log``) or one already read; None: the
            recording's own (:attr:`Recording.joint_log`, e.g. a bag's joint states),
            else the take is split by its motion.
        order: Without a joint log: the joint each sweep belongs to, in time order
            (:func:`split_take`).
        order_hint: What settles the order, for a refusal.
        joint_names: The robot's joint names, to match a named log's columns.
    """
    if recording.n_joints != 1:
        raise RecordingError(
            f"a continuous take is one file; {recording.n_joints} were given", "sources"
        )
    take = recording.joints[0]
    log: JointLog | None
    if joint_log is None:
        log = recording.joint_log
    elif isinstance(joint_log, JointLog):
        log = joint_log
    else:
        log = read_joint_log(joint_log, len(joint_types))
    notes: list[str] = []
    if log is not None:
        log, note = log_for_joints(log, len(joint_types), joint_names)
        notes.extend([note] if note else [])
        split, q = split_by_joint_log(take.points, take.times, joint_types, log, take.source)
    else:
        split = split_take(
            take.points,
            take.times,
            joint_types,
            source=take.source,
            order=order,
            order_hint=order_hint,
        )
        q = None
    cut = _cut(recording, split, q)
    if log is not None and split.log_offset is not None:
        # Every sample's joint values, for a calibration that uses them (it refines
        # this alignment: the first motions are seen at different speed thresholds).
        aligned = replace(log, times=log.times + split.log_offset)
        cut = replace(cut, sample_joint_log=aligned)
    return replace(cut, notes=(*cut.notes, *notes)), split


def _cut(recording: Recording, split: TakeSplit, q: np.ndarray | None) -> Recording:
    take = recording.joints[0]
    joints = []
    for sweep in split.sweeps:
        sl = slice(sweep.start, sweep.end)
        joints.append(
            JointRecording(
                points=take.points[sl],
                source=f"{take.source} [{sweep.t_start:.2f}-{sweep.t_end:.2f} s]",
                name=f"j{sweep.joint}",
                times=split.times[sl],
                orientations=None if take.orientations is None else take.orientations[sl],
                joint_values=None if q is None else q[sl, sweep.joint - 1],
            )
        )
    notes = (*recording.notes, *split.notes())
    return replace(recording, joints=tuple(joints), notes=notes)


def split_at(
    recording: Recording, split: TakeSplit, spans: list[tuple[float, float]]
) -> tuple[Recording, TakeSplit]:
    """Re-cut a take at edited sweep boundaries (a timeline's dragged handles).

    Args:
        recording: The one-file take (as read).
        split: Its split (for the times and speed).
        spans: Per joint, (t_start, t_end) in seconds.

    Raises:
        RecordingError: a span outside the take or holding fewer than 3 samples.
    """
    take = recording.joints[0]
    t = split.times
    sweeps = []
    for j, (t0, t1) in enumerate(spans, start=1):
        a, b = int(np.searchsorted(t, t0)), int(np.searchsorted(t, t1, side="right"))
        if b - a < 3:
            raise RecordingError(
                f"joint {j}: {t0:.2f}-{t1:.2f} s holds under 3 samples", take.source
            )
        sweeps.append(Segment(a, b, float(t[a]), float(t[b - 1]), j))
    edited = replace(split, sweeps=tuple(sweeps), source=f"{split.source}, edited")
    return _cut(recording, edited, None), edited


@dataclass(frozen=True)
class Timeline:
    """What a timeline of the take draws: speed against time, segments by joint."""

    times: np.ndarray
    """(N,) s."""
    speed: np.ndarray
    """(N,) m/s."""
    threshold: float
    """The moving threshold (m/s), a horizontal line."""
    segments: tuple[tuple[float, float, int], ...]
    """(t_start, t_end, joint) per moving segment: the coloured spans (editable
    boundaries: pass edited sweeps back as ``JointRecording`` slices)."""


def take_timeline(split: TakeSplit) -> Timeline:
    """The timeline of a split take, for the viewer (which draws it)."""
    return Timeline(
        split.times,
        split.speed,
        split.threshold,
        tuple((s.t_start, s.t_end, s.joint) for s in split.segments),
    )


__all__ = [
    "JointLog",
    "Segment",
    "TakeSplit",
    "Timeline",
    "check_take_order",
    "is_take",
    "log_for_joints",
    "moving_segments",
    "parse_joint_log",
    "read_joint_log",
    "speed_series",
    "split_at",
    "split_by_joint_log",
    "split_recording",
    "split_take",
    "take_timeline",
]
