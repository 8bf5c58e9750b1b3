"""Simulated recordings: the paper's protocol run on a robot model, with controlled imperfections.

This module owns making recordings from models and writing them in the paper's
format. The protocol (paper IV, Table I): the robot stands at its initial position
(``home``); each joint in turn sweeps alone from its start to its end position while
every other joint stays at home, and a point fixed in the end link is recorded.

Sources: a :class:`~identify.robots.RobotModel` (bundled robot or robot YAML: its
nominal DH, protocol and tracked point), a :class:`~identify.urdf.UrdfChain`
(its own forward kinematics; no protocol, so sweeps come from the joint limits), or
a ``(DHTable, joints)`` pair.

The tracked point (paper III: off the last axis, in the plane normal to it through
the flange) is given in the end link's frame, the frame ``recording.yaml`` states it
in. Defaults: the robot's own (bundled robots: the point of the paper's recording);
else :data:`DEFAULT_TRACK_RADIUS` from the last axis in that plane. The end link is
the URDF's (a bundled robot's URDF, whose joint values are its table's), or
``flange`` (DH frame n, the name :func:`identify.urdf_export.dh_to_urdf` gives it).

Imperfections, all drawn from one seeded generator in joint order: isotropic
Gaussian noise on the points (``noise``: standard deviation per coordinate, m),
Gaussian jitter on every joint value of every sample (``jitter``), and a fraction of
samples moved by a gross error (``outlier_fraction``: a random direction, a distance
in :data:`OUTLIER_DISTANCE`).

A prismatic joint's points lie on a line through the tracked point, off the joint's
own axis; the offset from the axis (base frame, at home) is returned as
``tracked_offsets`` and written to ``recording.yaml``, as the paper's COBRA needed.

Long because the protocol, its imperfections (noise, jitter, outliers) and the writers
share one adapter over robots, URDF chains and DH tables.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.forms.urdf_export import FLANGE_LINK
from dhscope.identify.io.recording import JointMeta, JointRecording, Recording
from dhscope.identify.io.robots import ROBOTS_DIR, RobotJoint, RobotModel, dh_robot, load_robot
from dhscope.identify.io.urdf import UrdfChain, load_chain

Ranges = Literal["protocol", "limits"]
"""Sweep ranges: the robot's protocol (start, end), or its joint limits."""

SimSource = RobotModel | UrdfChain | tuple[DHTable, Sequence[RobotJoint]]
"""What can be simulated."""

DEFAULT_SAMPLES: int = 200
"""Samples per joint: the paper's recordings hold 70-2100; 200 fits well and writes fast."""

MIN_SAMPLES: int = 3
"""A circle or a line needs 3 distinct points."""

MAX_SAMPLES: int = 1_000_000
"""Most samples per joint (bounds memory: 1M samples are ~40 MB of text per joint)."""

INTERACTIVE_MAX_SAMPLES: int = 20_000
"""Most samples per joint where a person waits for the answer (the viewer passes it
as ``max_samples``, whatever a session or a crafted message asks): more than any fit
needs, and 7 joints simulate and fit in well under a second."""

MAX_NOISE: float = 0.1
"""Largest point noise (m, standard deviation): 100 mm is no tracker any more; a
bound so that a crafted value cannot turn a recording into overflow."""

MAX_JITTER: tuple[float, float] = (math.radians(10.0), 0.1)
"""Largest joint jitter (rad, m): a 10 deg or 100 mm joint error is no encoder."""

MAX_SEED: int = 2**63 - 1
"""Seeds are 0..this (numpy refuses negative ones)."""

POINTS_CHUNK: int = 50_000
"""Samples whose forward kinematics are computed at once: the 4x4 products per
frame stay ~100 MB however many samples are asked for."""

SAMPLE_PERIOD: float = 0.005
"""Time between samples (s): the paper's real robots reported every 5 ms."""

DEFAULT_TRACK_RADIUS: float = 0.1
"""Distance (m) of the default tracked point from the last axis: the paper's
simulated robots tracked a point 0.1 m off it."""

TRACK_CLEARANCE: float = 0.5 * DEFAULT_TRACK_RADIUS
"""The default tracked point keeps at least this (m) from every revolute axis at
home: on (or near) an axis, that joint's recording would be a point (or a tiny,
ill-fitted arc). When the first choice is closer, others around the last axis
are tried (:data:`TRACK_CANDIDATES`)."""

TRACK_CANDIDATES: int = 12
"""Directions tried around the last axis (every 30 deg) for the default point."""

MAX_SWEEP: float = math.radians(350.0)
"""Longest revolute sweep taken from joint limits: just under one turn, so that the
first and last samples of an unlimited joint stay apart."""

OUTLIER_DISTANCE: tuple[float, float] = (0.01, 0.05)
"""Range (m) of an outlier's displacement: a tracker's reflections and mismatches
land centimetres off, far outside any noise model."""

MAX_OUTLIER_FRACTION: float = 0.5
"""Outliers must stay a minority, or they are the recording."""

MIN_SWEEP: float = 1e-9
"""Start and end closer than this (rad or m) would not move the joint."""

MIN_ARC_EXTENT = 1e-6
"""A revolute sweep whose points span less than this (m) was tracked on the joint's
own axis: the recording would be one point, which identify refuses."""

URDF_SUFFIXES: tuple[str, ...] = (".urdf", ".xml")
"""File suffixes taken as URDF sources."""

POINT_DIGITS: int = 9
"""Decimals of the written coordinates (m): nanometres, far below any noise and
enough for noise-free recordings to identify to 1e-6 m."""


@dataclass(frozen=True)
class SimulatedRecording(Recording):
    """A :class:`~identify.recording.Recording` made by :func:`simulate`, with what it knows."""

    settings: dict[str, float | int | str] = field(default_factory=dict)
    """Samples, noise, jitter, outliers, seed, ranges: how it was made."""


@dataclass(frozen=True)
class _Model:
    """What the protocol needs of a source."""

    label: str
    joints: tuple[RobotJoint, ...]
    end_link: str
    tracked_point: np.ndarray  # in the end link frame
    points: Callable[[np.ndarray], np.ndarray]  # q (m, n) -> (m, 3) tracked point, base frame
    axis_lines: Callable[[np.ndarray], list[tuple[np.ndarray, np.ndarray]]]  # home -> (point, dir)
    has_protocol: bool


def _perpendicular(direction: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """A unit vector normal to ``direction``, as close to ``hint`` as possible."""
    v = hint - (hint @ direction) * direction
    if np.linalg.norm(v) < 1e-6:
        other = np.array([1.0, 0.0, 0.0]) if abs(direction[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        v = other - (other @ direction) * direction
    return v / np.linalg.norm(v)


def _clearance(point: np.ndarray, lines: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
    """Smallest distance (m) of ``point`` from the lines (point, unit direction)."""
    out = math.inf
    for p, d in lines:
        v = point - p
        out = min(out, float(np.linalg.norm(v - (v @ d) * d)))
    return out


def _off_every_axis(
    first: np.ndarray,
    lines: Sequence[tuple[np.ndarray, np.ndarray]],
    types: str,
) -> np.ndarray:
    """``first`` (world), or the best point at the same radius around the last axis.

    ``lines`` are every joint's axis at home; ``first`` is the usual default, off the
    last axis. A point on (or near) another revolute axis would make that joint's
    recording a point: turn about the last axis until :data:`TRACK_CLEARANCE` is kept
    from every revolute axis, else take the direction that keeps the most.
    """
    revolute = [line for line, t in zip(lines, types, strict=True) if t == "R"]
    if _clearance(first, revolute) >= TRACK_CLEARANCE:
        return first
    centre, axis = lines[-1]
    foot = centre + ((first - centre) @ axis) * axis
    radial = first - foot
    radius = float(np.linalg.norm(radial))
    if radius < MIN_ARC_EXTENT:  # on the last axis itself: the usual radius instead
        radial = _perpendicular(axis, np.array([1.0, 0.0, 0.0]))
        radius = DEFAULT_TRACK_RADIUS
    radius = max(radius, DEFAULT_TRACK_RADIUS)
    radial = radial / np.linalg.norm(radial)
    side = np.cross(axis, radial)
    best, best_clear = first, -1.0
    for k in range(TRACK_CANDIDATES):
        turn = 2 * math.pi * k / TRACK_CANDIDATES
        candidate = foot + radius * (math.cos(turn) * radial + math.sin(turn) * side)
        clear = _clearance(candidate, revolute)
        if clear >= TRACK_CLEARANCE:
            return candidate
        if clear > best_clear:
            best, best_clear = candidate, clear
    return best


def _label_of(robot: RobotModel) -> str:
    if robot.path is not None:
        try:
            if robot.path.resolve().parent == ROBOTS_DIR:
                return robot.name
        except OSError:
            pass
        return str(robot.path)
    return robot.name


def _robot_model(robot: RobotModel, tracked_point: np.ndarray | None) -> _Model:
    table = robot.dh
    home = robot.home
    end_link, to_frame_n = FLANGE_LINK, np.eye(4)  # end link pose -> frame n pose
    if robot.urdf is not None:
        chain = load_chain(robot.urdf)
        if chain.joint_types != table.joint_types:
            raise InputError(
                f"its URDF's chain has joints {chain.joint_types}, its DH table "
                f"{table.joint_types}",
                str(robot.path or robot.name),
            )
        end_link = chain.end_link
        # The URDF's base link is the table's world (bundled URDFs are exported from
        # the table, or give it exactly), and its joint values are the table's: the
        # end link sits at a constant pose in frame n.
        to_frame_n = np.linalg.inv(end_pose(table, home)) @ chain.end_pose(home)
    if tracked_point is not None:
        local = np.asarray(tracked_point, dtype=float)
        in_n = (to_frame_n @ np.append(local, 1.0))[:3]
    elif robot.tracked_point is not None:
        in_n = np.asarray(robot.tracked_point, dtype=float)
        local = (np.linalg.inv(to_frame_n) @ np.append(in_n, 1.0))[:3]
    else:
        frames = frame_poses(table, home)
        first = (frames[-1] @ np.array([DEFAULT_TRACK_RADIUS, 0.0, 0.0, 1.0]))[:3]
        lines = [(frames[i, :3, 3], frames[i, :3, 2]) for i in range(table.n)]
        world = _off_every_axis(first, lines, table.joint_types)
        in_n = (np.linalg.inv(frames[-1]) @ np.append(world, 1.0))[:3]
        local = (np.linalg.inv(to_frame_n) @ np.append(in_n, 1.0))[:3]
    ph = np.append(in_n, 1.0)

    def points(q: np.ndarray) -> np.ndarray:
        return (end_pose(table, q) @ ph)[..., :3]

    def axis_lines(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        frames = frame_poses(table, q)
        return [(frames[i, :3, 3], frames[i, :3, 2]) for i in range(table.n)]

    return _Model(
        label=_label_of(robot),
        joints=robot.joints,
        end_link=end_link,
        tracked_point=local,
        points=points,
        axis_lines=axis_lines,
        has_protocol=True,
    )


def _chain_model(chain: UrdfChain, tracked_point: np.ndarray | None) -> _Model:
    home = chain.home()
    if tracked_point is None:
        end = chain.end_pose(home)
        axes = chain.joint_axes(home)
        last = axes[-1]  # its point: the foot of the end link origin
        radial = _perpendicular(last.direction, end[:3, 0])
        first = last.point + DEFAULT_TRACK_RADIUS * radial
        lines = [(ax.point, ax.direction) for ax in axes]
        world = _off_every_axis(first, lines, chain.joint_types)
        local = (np.linalg.inv(end) @ np.append(world, 1.0))[:3]
    else:
        local = np.asarray(tracked_point, dtype=float)
    ph = np.append(local, 1.0)
    joints = tuple(
        RobotJoint(j.name, j.type, j.lower, j.upper, float(h), j.lower, j.upper)
        for j, h in zip(chain.joints, home, strict=True)
    )

    def points(q: np.ndarray) -> np.ndarray:
        return (chain.end_pose(q) @ ph)[..., :3]

    def axis_lines(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(ax.point, ax.direction) for ax in chain.joint_axes(q)]

    return _Model(
        label=chain.source,
        joints=joints,
        end_link=chain.end_link,
        tracked_point=local,
        points=points,
        axis_lines=axis_lines,
        has_protocol=False,
    )


def _model(source: SimSource, tracked_point: np.ndarray | None) -> _Model:
    if isinstance(source, RobotModel):
        return _robot_model(source, tracked_point)
    if isinstance(source, UrdfChain):
        return _chain_model(source, tracked_point)
    if isinstance(source, tuple) and len(source) == 2 and isinstance(source[0], DHTable):
        table, joints = source
        return _robot_model(dh_robot(table, joints=tuple(joints)), tracked_point)
    raise TypeError(f"cannot simulate a {type(source).__name__}")


def _with_protocol(model: _Model, protocol: Sequence[RobotJoint]) -> _Model:
    """The model with another robot's home, start and end (the model's names and limits)."""
    own = model.joints
    if len(protocol) != len(own):
        raise InputError(
            f"the protocol has {len(protocol)} joints, the model {len(own)}", "--robot"
        )
    types = "".join(j.type for j in own)
    if "".join(j.type for j in protocol) != types:
        raise InputError(
            f"the protocol's joint types {''.join(j.type for j in protocol)} are not the "
            f"model's {types}",
            "--robot",
        )
    joints = tuple(
        RobotJoint(mine.name, mine.type, mine.lower, mine.upper, p.home, p.start, p.end)
        for mine, p in zip(own, protocol, strict=True)
    )
    return replace(model, joints=joints, has_protocol=True)


def resolve_source(
    text: str | Path, *, base_link: str | None = None, end_link: str | None = None
) -> SimSource:
    """A SOURCE argument as a model: a bundled robot name, a URDF file, or a robot YAML file.

    Files are told apart by suffix (``.urdf``/``.xml``: URDF; ``.yaml``/``.yml``: robot
    file) or, without one, by whether the content starts like XML.

    Raises:
        InputError: an unknown name or unreadable file; link options on a non-URDF.
    """
    path = Path(text)
    suffix = path.suffix.lower()
    is_urdf = suffix in URDF_SUFFIXES
    if not is_urdf and suffix not in (".yaml", ".yml") and path.is_file():
        try:
            with path.open("rb") as handle:
                is_urdf = handle.read(256).lstrip().startswith(b"<")
        except OSError as exc:
            raise InputError(f"cannot read: {exc.strerror or exc}", str(text)) from None
    if is_urdf:
        return load_chain(path, base_link=base_link, end_link=end_link)
    if base_link is not None or end_link is not None:
        raise InputError("--base-link and --end-link apply to a URDF source only", str(text))
    return load_robot(text)


def _limit_sweep(joint: RobotJoint) -> tuple[float, float]:
    span = joint.upper - joint.lower
    if joint.type == "R" and span > MAX_SWEEP:
        middle = 0.5 * (joint.lower + joint.upper)
        return middle - MAX_SWEEP / 2, middle + MAX_SWEEP / 2
    return joint.lower, joint.upper


def _check_settings(
    samples: int,
    noise: float,
    jitter: tuple[float, float],
    outlier_fraction: float,
    max_samples: int = MAX_SAMPLES,
) -> None:
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer):
        raise InputError(f"samples must be a whole number, not {samples!r}", "--samples")
    if not MIN_SAMPLES <= samples <= max_samples:
        raise InputError(
            f"samples must be {MIN_SAMPLES}..{max_samples:,}, not {samples:,}", "--samples"
        )
    for value, option, cap, shown in (
        (noise, "--noise-mm", MAX_NOISE, f"{MAX_NOISE * 1e3:g} mm"),
        (jitter[0], "--jitter-deg", MAX_JITTER[0], f"{math.degrees(MAX_JITTER[0]):g} deg"),
        (jitter[1], "--jitter-mm", MAX_JITTER[1], f"{MAX_JITTER[1] * 1e3:g} mm"),
    ):
        if not (math.isfinite(value) and value >= 0):
            raise InputError("must be a finite number >= 0", option)
        if value > cap:
            raise InputError(f"must be at most {shown}", option)
    if not (math.isfinite(outlier_fraction) and 0 <= outlier_fraction < MAX_OUTLIER_FRACTION):
        raise InputError(
            f"must be in [0, {MAX_OUTLIER_FRACTION}), not {outlier_fraction}", "--outliers"
        )


def simulate(
    source: SimSource,
    *,
    samples: int = DEFAULT_SAMPLES,
    noise: float = 0.0,
    jitter: float | tuple[float, float] = 0.0,
    outlier_fraction: float = 0.0,
    seed: int = 0,
    tracked_point: np.ndarray | Sequence[float] | None = None,
    ranges: Ranges = "protocol",
    protocol: Sequence[RobotJoint] | None = None,
    max_samples: int = MAX_SAMPLES,
) -> SimulatedRecording:
    """A recording of the paper's protocol on a model.

    Args:
        source: A robot (bundled or YAML), a URDF chain, or ``(DHTable, joints)``.
        samples: Samples per joint.
        noise: Standard deviation of isotropic Gaussian noise per coordinate (m).
        jitter: Standard deviation of the joint values' noise, every joint, every
            sample: one number (rad for revolute, m for prismatic joints) or a pair
            (rad, m).
        outlier_fraction: Fraction of each joint's samples moved by a gross error.
        seed: Seed of the generator behind all of the above.
        tracked_point: The point recorded, in the end link's frame (m); default
            in the module docstring.
        ranges: ``protocol`` (the robot's start/end; a URDF has none and uses its
            limits) or ``limits`` (the joint limits, at most :data:`MAX_SWEEP`).
        protocol: Joints whose home, start and end replace the source's (e.g. a
            bundled robot's protocol on its URDF); same count and types.
        max_samples: Most ``samples`` accepted (at most :data:`MAX_SAMPLES`); the
            viewer passes :data:`INTERACTIVE_MAX_SAMPLES`, so that no session or
            message can ask it for minutes of work and gigabytes.

    Returns:
        The recording, with ``meta``, ``tracked_point``, ``end_link``, ``robot``,
        ``tracked_offsets`` and ``settings`` filled.

    Raises:
        InputError: settings out of range, or a joint whose sweep does not move.
    """
    jitter_pair = (
        (float(jitter[0]), float(jitter[1]))
        if isinstance(jitter, tuple)
        else (float(jitter), float(jitter))
    )
    if (
        isinstance(seed, bool)
        or not isinstance(seed, int | np.integer)
        or not (0 <= seed <= MAX_SEED)
    ):
        raise InputError(f"seed must be a whole number 0..{MAX_SEED}, not {seed!r}", "--seed")
    _check_settings(
        samples,
        float(noise),
        jitter_pair,
        float(outlier_fraction),
        min(int(max_samples), MAX_SAMPLES),
    )
    if ranges not in ("protocol", "limits"):
        raise InputError(f"ranges must be protocol or limits, not {ranges!r}", "--ranges")
    model = _model(source, None if tracked_point is None else np.asarray(tracked_point, float))
    if protocol is not None:
        model = _with_protocol(model, protocol)
    rng = np.random.default_rng(seed)
    home = np.array([j.home for j in model.joints])
    use_limits = ranges == "limits" or not model.has_protocol
    sigma = np.array([jitter_pair[0] if j.type == "R" else jitter_pair[1] for j in model.joints])

    recordings, meta = [], []
    for i, joint in enumerate(model.joints):
        start, end = _limit_sweep(joint) if use_limits else (joint.start, joint.end)
        if abs(end - start) < MIN_SWEEP:
            raise InputError(
                f"joint {i + 1} ({joint.name}): start = end, it would not move", model.label
            )
        q = np.tile(home, (samples, 1))
        q[:, i] = np.linspace(start, end, samples)
        if sigma.any():
            q = q + rng.normal(0.0, 1.0, q.shape) * sigma
        pts = np.concatenate(
            [model.points(q[k : k + POINTS_CHUNK]) for k in range(0, samples, POINTS_CHUNK)]
        )
        if joint.type == "R" and float(np.ptp(pts, axis=0).max()) < MIN_ARC_EXTENT:
            raise InputError(
                f"the tracked point lies on joint {i + 1}'s axis ({joint.name}): its recording "
                "would be a single point; choose a point off the axis",
                "--tracked-point",
            )
        if noise > 0:
            pts = pts + rng.normal(0.0, noise, pts.shape)
        count = round(outlier_fraction * samples)
        if count:
            picked = rng.choice(samples, size=count, replace=False)
            direction = rng.normal(size=(count, 3))
            direction /= np.linalg.norm(direction, axis=1, keepdims=True)
            pts[picked] += direction * rng.uniform(*OUTLIER_DISTANCE, size=(count, 1))
        file = f"j{i + 1}.csv"
        recordings.append(JointRecording(points=pts, source=file, name=joint.name))
        meta.append(
            JointMeta(joint.name, joint.type, float(joint.home), float(start), float(end), file)
        )

    offsets = _prismatic_offsets(model, home)
    settings: dict[str, float | int | str] = {
        "samples": int(samples),
        "noise_m": float(noise),
        "jitter_rad": jitter_pair[0],
        "jitter_m": jitter_pair[1],
        "outlier_fraction": float(outlier_fraction),
        "seed": int(seed),
        "ranges": "limits" if use_limits else "protocol",
    }
    note = (
        f"simulated from {model.label}: {samples} samples per joint, noise {noise * 1e3:g} mm, "
        f"jitter {math.degrees(jitter_pair[0]):g} deg / {jitter_pair[1] * 1e3:g} mm, "
        f"outliers {outlier_fraction:g}, seed {seed}, sweeps from the "
        f"{'joint limits' if use_limits else 'protocol'}"
    )
    return SimulatedRecording(
        joints=tuple(recordings),
        unit="m",
        unit_note="simulated, in metres",
        meta=tuple(meta),
        tracked_point=model.tracked_point.copy(),
        end_link=model.end_link,
        robot=model.label,
        notes=(note,),
        tracked_offsets=offsets,
        settings=settings,
    )


def _prismatic_offsets(model: _Model, home: np.ndarray) -> dict[int, np.ndarray]:
    """Per prismatic joint: the tracked point's offset from its axis at home (base frame)."""
    if all(j.type == "R" for j in model.joints):
        return {}
    point = model.points(home[None, :])[0]
    out = {}
    for i, ((origin, direction), joint) in enumerate(
        zip(model.axis_lines(home), model.joints, strict=True)
    ):
        if joint.type != "P":
            continue
        rel = point - origin
        out[i + 1] = rel - (rel @ direction) * direction
    return out


def _floats(values: np.ndarray | Sequence[float]) -> list[float]:
    return [float(v) for v in values]


def write_recording(
    recording: Recording, outdir: str | Path, *, overwrite: bool = True
) -> list[Path]:
    """Write ``j1.csv .. jN.csv`` (``t,x,y,z``, m, s) and ``recording.yaml`` into ``outdir``.

    The yaml has ``source``, ``end_link``, ``tracked_point`` (m, end link frame),
    ``units: m``, ``joints: [{name, type, home, start, end, file}]`` (rad, m) and,
    for prismatic joints, ``tracked_offsets`` (m, base frame).

    Args:
        recording: What to write.
        outdir: The folder (created if missing).
        overwrite: Replace existing files of those names (the library's default);
            False refuses a folder that already holds any of them (``simulate``
            without ``--force``: a real recording is not lost to a typo).

    Returns:
        The files written, joint files first.

    Raises:
        InputError: ``outdir`` is a file, or (``overwrite=False``) holds a recording.
    """
    folder = Path(outdir)
    if folder.exists() and not folder.is_dir():
        raise InputError("exists and is not a folder", str(outdir))
    meta = recording.meta or tuple(
        JointMeta(jr.name or f"j{i}", "R", 0.0, None, None, f"j{i}.csv")
        for i, jr in enumerate(recording.joints, 1)
    )
    if not overwrite:
        names = ["recording.yaml", *(m.file for m in meta)]
        present = [n for n in names if (folder / n).exists()]
        if present:
            raise InputError(
                f"already holds a recording ({', '.join(present[:3])}"
                f"{', ...' if len(present) > 3 else ''}): choose another folder, or pass "
                "--force to replace it",
                str(outdir),
            )
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for jr, m in zip(recording.joints, meta, strict=True):
        t = np.arange(len(jr.points)) * SAMPLE_PERIOD
        path = folder / m.file
        np.savetxt(
            path,
            np.column_stack([t, jr.points]),
            fmt=["%.3f"] + [f"%.{POINT_DIGITS}f"] * 3,
            delimiter=",",
        )
        written.append(path)
    doc: dict[str, object] = {}
    if recording.robot:
        doc["source"] = recording.robot
    if recording.end_link:
        doc["end_link"] = recording.end_link
    if recording.tracked_point is not None:
        doc["tracked_point"] = _floats(recording.tracked_point)
    doc["units"] = "m"
    doc["joints"] = [
        {
            "name": m.name,
            "type": m.type,
            "home": float(m.home),
            **({"start": float(m.start)} if m.start is not None else {}),
            **({"end": float(m.end)} if m.end is not None else {}),
            "file": m.file,
        }
        for m in meta
    ]
    offsets = getattr(recording, "tracked_offsets", None)
    if offsets:
        doc["tracked_offsets"] = {int(k): _floats(v) for k, v in offsets.items()}
    settings = getattr(recording, "settings", None) or {}
    header = ["# dhscope simulated recording: SI units (m, rad); joint files are t,x,y,z (s, m)"]
    if settings:
        header.append("# " + ", ".join(f"{k} {v}" for k, v in settings.items()))
    path = folder / "recording.yaml"
    path.write_text(
        "\n".join(header) + "\n" + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)
    )
    written.append(path)
    return written


__all__ = [
    "DEFAULT_SAMPLES",
    "DEFAULT_TRACK_RADIUS",
    "OUTLIER_DISTANCE",
    "SAMPLE_PERIOD",
    "Ranges",
    "SimSource",
    "SimulatedRecording",
    "resolve_source",
    "simulate",
    "write_recording",
]
