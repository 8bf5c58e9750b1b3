"""What a recording is once read: points per joint, in metres, plus what is known of it.

Readers (:mod:`identify.readers`) produce these; fits and the viewer consume them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

JointType = Literal["R", "P"]
"""R: revolute (also continuous), P: prismatic."""


def as_joint_type(letter: str) -> JointType:
    """One letter of a joint-type string (``"RRP"``), checked R or P, as a :data:`JointType`.

    Raises:
        ValueError: any other letter (joint types are checked where they enter, so
            this is a bug in the caller).
    """
    if letter == "R":
        return "R"
    if letter == "P":
        return "P"
    raise ValueError(f"joint type must be R or P, not {letter!r}")


LengthUnit = Literal["m", "mm"]

MAX_ABS_COORDINATE = 1e5
"""Largest accepted |coordinate| in the file's own unit: 100 m in mm, 100 km in m,
far beyond any arm; larger values are garbage, and squaring them in the fits
would overflow (1e300) or swamp a sub-millimetre axis (1e8). Every reader (point
files and tracker formats) refuses beyond it."""

UnitsOption = Literal["auto", "m", "mm"]
"""``auto``: decide from the magnitudes; ``m`` / ``mm``: the files are in that unit."""


MAX_FILE_BYTES: int = 256 * 2**20
"""Largest point file read (bytes). A 1M-sample ``t,x,y,z`` file is ~40 MB, so this
leaves room for long recordings while keeping a hostile upload from exhausting memory
(parsed, a full-size file of short rows is ~1 GB of float64)."""

NANOSECOND_STEPS_ABOVE: float = 1e6
"""Time steps larger than this are nanoseconds (ROS stamps as one integer), not
seconds: no recording samples once every 11 days, while any tracker or controller
below 1 kHz steps by more than 1e6 ns."""

SECONDS_PER_NANOSECOND: float = 1e-9
"""Seconds in a nanosecond."""


def seconds_from_stamps(times: np.ndarray) -> np.ndarray:
    """Times in seconds: stamps whose median step exceeds :data:`NANOSECOND_STEPS_ABOVE`
    are nanoseconds (ROS ``header.stamp`` written as one integer) and are scaled."""
    times = np.asarray(times, dtype=float)
    if len(times) > 1 and float(np.median(np.diff(times))) > NANOSECOND_STEPS_ABOVE:
        return times * SECONDS_PER_NANOSECOND
    return times


@dataclass(frozen=True)
class JointRecording:
    """The trajectory of the tracked point while one joint moved alone."""

    points: np.ndarray
    """(N, 3) float64 positions in metres, base frame, in recording order."""
    source: str
    """File path or upload name the points came from (for messages)."""
    name: str = ""
    """Joint name, when known (``recording.yaml``, a URDF); else ``j1``, ``j2``..."""
    times: np.ndarray | None = None
    """(N,) sample times (s), when the file has them (tracker exports, takes)."""
    orientations: np.ndarray | None = None
    """(N, 4) end-effector quaternions (x, y, z, w) in the base frame, when the file
    holds a rigid body's orientation; used for revolute axis directions."""
    joint_values: np.ndarray | None = None
    """(N,) this joint's own value per sample (rad, m), from a joint log."""


@dataclass(frozen=True)
class JointMeta:
    """What ``recording.yaml`` says of one joint (SI units)."""

    name: str
    """Joint name (URDF joint name for simulated recordings)."""
    type: JointType
    """R or P."""
    home: float
    """Initial position while the other joints move (rad or m)."""
    start: float | None = None
    """Start of this joint's sweep (rad or m)."""
    end: float | None = None
    """End of this joint's sweep (rad or m)."""
    file: str = ""
    """File of this joint's points, relative to the yaml file."""


@dataclass(frozen=True)
class JointLog:
    """Time-stamped joint values (a robot controller's log, a bag's ``JointState``)."""

    times: np.ndarray
    """(M,) times (s) from the log's first sample, on the log's own clock."""
    values: np.ndarray
    """(M, k) joint values (rad, m), one column per logged joint."""
    source: str
    """The file (or ``bag topic``), for messages."""
    names: tuple[str, ...] = ()
    """Joint names of the columns when the log has them (ROS ``JointState.name``), so
    they can be matched to a robot's joints; empty: the columns are in joint order."""


@dataclass(frozen=True)
class Recording:
    """One recording per joint, in joint order, with what is known about them."""

    joints: tuple[JointRecording, ...]
    """Joint 1..n recordings."""
    unit: LengthUnit = "m"
    """Unit the files were written in (points are converted to metres)."""
    unit_note: str = ""
    """How the unit was decided (``auto``: why), for the report."""
    meta: tuple[JointMeta, ...] | None = None
    """Per-joint metadata from ``recording.yaml``, when there is one."""
    tracked_point: np.ndarray | None = None
    """Tracked point in the end link's frame (m), from ``recording.yaml``."""
    end_link: str | None = None
    """End link the tracked point is fixed in, from ``recording.yaml``."""
    robot: str | None = None
    """Bundled robot name, URDF path or DH file the recording was simulated from."""
    tracked_offsets: dict[int, np.ndarray] = field(default_factory=dict)
    """Joint (1-based) -> offset (m, base frame) of the tracked point from that
    joint's axis, to subtract before fitting (``recording.yaml``'s ``tracked_offsets``)."""
    take_order: tuple[int, ...] | None = None
    """A continuous take's joint of each sweep, in time order (``recording.yaml``'s
    ``take_order``); None: not said."""
    notes: tuple[str, ...] = field(default_factory=tuple)
    """Things the reader noticed (repeated leading samples, kept; files ignored...)."""
    joint_log: JointLog | None = None
    """The robot's joint values recorded with a continuous take (a ROS bag's
    ``JointState`` topic, a joint log beside the take in its folder): the take is split
    by it as by ``--joint-log``."""
    sample_joint_log: JointLog | None = None
    """A take split by a joint log: that log (its columns in joint order) with its times
    on the take's clock, so that every sample's joint values (at
    :attr:`JointRecording.times`) interpolate from it; None: not known per sample."""

    @property
    def n_joints(self) -> int:
        return len(self.joints)


__all__ = [
    "MAX_FILE_BYTES",
    "JointLog",
    "JointMeta",
    "JointRecording",
    "JointType",
    "LengthUnit",
    "Recording",
    "seconds_from_stamps",
]
