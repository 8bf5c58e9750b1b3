"""ROS bags in: ROS 1 ``.bag``, ROS 2 sqlite3 (``.db3``) and MCAP, read with ``rosbags``.

Most robot labs record a calibration as a bag: the tracked body from a motion-capture
bridge (``geometry_msgs/PoseStamped`` on ``/vrpn_client_node/<body>/pose``, a
``TransformStamped``, an ``Odometry``, or ``/tf`` as world -> body) and the robot's
``sensor_msgs/JointState`` on ``/joint_states``, each stamped on its own clock.

:func:`read_bag` turns one bag into a one-file take (a :class:`~identify.recording.Recording`
with times and the body's orientation) whose :attr:`~identify.recording.Recording.joint_log`
is the bag's joint states, so :func:`identify.segment.split_recording` splits it as it
splits a tracker take given ``--joint-log``. The pose topic is ``--topic``; without it the
one pose-like topic of the bag is used (noted), and several are refused with their names
and types. On ``/tf`` (``tf2_msgs/TFMessage``) ``--marker`` names the child frame.
Header stamps are preferred over the bag's receive times when they increase; which was
used is noted. ROS lengths are metres (REP 103).

``rosbags`` is imported only here, and only when a bag is read. A bag on disk is streamed
and only the chosen topics are decoded, so its size is not bounded, but the messages
decoded are (:data:`MAX_BAG_MESSAGES`). A bag that is truncated or damaged, has no pose
topic, or whose topic has a type this module does not read is refused in one line.
"""

from __future__ import annotations

import stat
import tempfile
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats.take import Take, select
from dhscope.identify.io.recording import JointLog, JointRecording, Recording, UnitsOption

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader

PoseKind = Literal["PoseStamped", "TransformStamped", "Odometry", "TFMessage"]
"""The message types a pose is read from."""

POSE_TYPES: dict[str, PoseKind] = {
    "geometry_msgs/msg/PoseStamped": "PoseStamped",
    "geometry_msgs/msg/TransformStamped": "TransformStamped",
    "nav_msgs/msg/Odometry": "Odometry",
    "tf2_msgs/msg/TFMessage": "TFMessage",
}
"""ROS message type (as ``rosbags`` names it, ROS 1 and 2 alike) -> what it holds."""

JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
"""The robot's joint values."""

JOINT_STATES_TOPIC = "/joint_states"
"""The usual joint-state topic, preferred when a bag has several."""

STATIC_TF_TOPICS: tuple[str, ...] = ("/tf_static",)
"""Topics of fixed transforms: never the pose of a moving body."""

BAG_SUFFIXES: tuple[str, ...] = (".bag", ".db3", ".mcap")
"""Storage files of ROS 1 bags, ROS 2 sqlite3 and ROS 2 MCAP bags."""

ROS2_METADATA = "metadata.yaml"
"""The file that makes a folder a ROS 2 bag."""

MAGIC: dict[bytes, str] = {
    b"#ROSBAG V2.0": ".bag",
    b"SQLite format 3\x00": ".db3",
    b"\x89MCAP0\r\n": ".mcap",
}
"""First bytes of each storage file -> the suffix ``rosbags`` reads it by."""

MAX_BAG_MESSAGES = 5_000_000
"""Most messages decoded per topic: an hour of poses at 1 kHz plus margin; beyond it
the bag is refused before anything is decoded (each message costs ~100 bytes)."""

UNIT_QUATERNION_TOLERANCE = 1e-3
"""Orientations whose norm is off 1 by more than this are not rotations (a bridge that
leaves the orientation zero): the positions are used alone, with a note."""

NANOSECONDS_PER_SECOND = 1e9
"""ROS stamps are integer seconds plus nanoseconds."""

ROS_UNIT_WHERE = "ROS messages (REP 103: metres)"
"""Where a bag's unit is declared, for the unit note."""


@dataclass(frozen=True)
class _Stream:
    """One topic's samples in receive order."""

    receive: np.ndarray
    """(N,) bag receive times (s)."""
    stamps: np.ndarray
    """(N,) header stamps (s); 0 where unset."""


def bag_suffix(head: bytes) -> str | None:
    """The storage suffix of a file from its first bytes, or None when it is no bag."""
    for magic, suffix in MAGIC.items():
        if head.startswith(magic):
            return suffix
    return None


def is_bag(path: str | Path) -> bool:
    """Whether a path is a ROS bag: a ROS 2 bag folder (``metadata.yaml`` in it) or a
    storage file of any of the three formats (by content; an extension alone does not
    make a bag)."""
    p = Path(path)
    try:
        if p.is_dir():
            return (p / ROS2_METADATA).is_file()
        if not p.is_file():  # a FIFO's open would block for ever, a device never end
            return False
        with p.open("rb") as handle:
            return bag_suffix(handle.read(16)) is not None
    except OSError:
        return False


def _bag_path(path: Path) -> Path:
    """The path ``rosbags`` opens, checked: a folder with ``metadata.yaml`` or a file
    whose suffix is the one its content needs (``rosbags`` picks its reader by it)."""
    source = str(path)
    try:
        info = path.stat()
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", source) from None
    if stat.S_ISDIR(info.st_mode):
        if not (path / ROS2_METADATA).is_file():
            raise RecordingError(f"a ROS 2 bag folder needs its {ROS2_METADATA}", source)
        return path
    if not stat.S_ISREG(info.st_mode):
        raise RecordingError("not a regular file", source)
    try:
        with path.open("rb") as handle:
            suffix = bag_suffix(handle.read(16))
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", source) from None
    if suffix is None:
        raise RecordingError("not a ROS bag (ROS 1 .bag, ROS 2 .db3 or .mcap)", source)
    if path.suffix.lower() != suffix:
        raise RecordingError(f"its content is a {suffix} bag: name it {path.stem}{suffix}", source)
    return path


def read_bag(
    path: str | Path,
    *,
    topic: str | None = None,
    marker: str | None = None,
    units: UnitsOption = "auto",
) -> Recording:
    """Read a bag as one continuous take with its joint log (see the module doc).

    Args:
        path: A ROS 1 ``.bag``, a ROS 2 bag folder, or its ``.db3`` / ``.mcap`` file.
        topic: ``--topic``: the pose topic; None: the bag's only pose-like topic.
        marker: ``--marker``: on ``/tf``, the child frame tracked.
        units: ``auto`` or ``m`` (ROS is metres), or ``mm`` for a bridge that breaks
            REP 103 (noted as overriding it).

    Returns:
        A one-joint recording (the take: points in m, times in s from its first sample,
        orientations when the messages carry unit quaternions) whose ``joint_log`` is
        the bag's ``JointState`` topic (None when it has none).

    Raises:
        RecordingError: One line naming the bag and the problem.
    """
    source = str(path)
    bag = _bag_path(Path(path))
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:  # a runtime dependency, but say so rather than trace back
        raise RecordingError("reading ROS bags needs the rosbags package", source) from None
    try:
        with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            return _read_open(reader, source, topic, marker, units)
    except RecordingError:
        raise
    except Exception as exc:  # rosbags raises many types on a damaged bag; each is one line
        raise RecordingError(
            f"cannot read this ROS bag (truncated or damaged?): {_first(exc)}", source
        ) from None


def _first(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return (text[0] if text else type(exc).__name__)[:200]


def _read_open(
    reader: AnyReader, source: str, topic: str | None, marker: str | None, units: UnitsOption
) -> Recording:
    topics = {name: info.msgtype or "?" for name, info in reader.topics.items()}
    pose_topic = _choose_pose_topic(topics, topic, source)
    notes: list[str] = []
    if topic is None:
        notes.append(f"pose topic {pose_topic} ({_short(topics[pose_topic])}): the bag's only one")
    kind = POSE_TYPES[topics[pose_topic]]
    if kind != "TFMessage" and marker is not None:
        raise RecordingError(
            f"--marker names a /tf child frame; {pose_topic} is a {kind}", "--marker"
        )
    label, points, quats, stream = _read_poses(reader, source, pose_topic, kind, marker)
    times, time_note = _times(stream, pose_topic)
    notes.append(time_note)
    rotations: dict[str, np.ndarray] = {}
    norms = np.linalg.norm(quats, axis=1)
    if np.isfinite(norms).all() and np.abs(norms - 1.0).max() <= UNIT_QUATERNION_TOLERANCE:
        rotations[label] = quats
    else:
        notes.append(f"{pose_topic}: orientation not used (not unit quaternions)")
    take = Take(
        source=source,
        format="ROS bag",
        markers={label: points},
        times=times - times[0],
        rotations=rotations,
        rigid_bodies=(label,),
        unit="m",
        unit_where=ROS_UNIT_WHERE,
    )
    chosen = select(take, units=units)
    log = _joint_log(reader, source, topics, notes)
    joint = JointRecording(
        points=chosen.points,
        source=source,
        name="j1",
        times=chosen.times,
        orientations=chosen.orientations,
    )
    short = _short_path(source)
    return Recording(
        joints=(joint,),
        unit="m" if chosen.unit == "m" else "mm",
        unit_note="",  # said in the notes, as for tracker files
        notes=(*chosen.notes, *(f"{short}: {n}" for n in notes)),
        joint_log=log,
    )


def _short(msgtype: str) -> str:
    """``geometry_msgs/msg/PoseStamped`` -> ``geometry_msgs/PoseStamped`` (as ROS says)."""
    return msgtype.replace("/msg/", "/")


def _short_path(source: str) -> str:
    return PurePosixPath(source.replace("\\", "/")).name or source


def _listed(topics: dict[str, str], names: Sequence[str]) -> str:
    return ", ".join(f"{n} ({_short(topics[n])})" for n in names)


def _choose_pose_topic(topics: dict[str, str], topic: str | None, source: str) -> str:
    """``--topic``, checked; else the only pose-like topic."""
    if topic is not None:
        if topic not in topics:
            raise RecordingError(
                f"no topic {topic}; the bag has: {_listed(topics, sorted(topics))}", source
            )
        if topics[topic] not in POSE_TYPES:
            readable = ", ".join(_short(t) for t in POSE_TYPES)
            raise RecordingError(
                f"topic {topic} is {_short(topics[topic])}, not a pose dhscope reads ({readable})",
                source,
            )
        return topic
    poses = sorted(n for n, t in topics.items() if t in POSE_TYPES and n not in STATIC_TF_TOPICS)
    if not poses:
        readable = ", ".join(_short(t) for t in POSE_TYPES)
        held = _listed(topics, sorted(topics)) if topics else "no topics"
        raise RecordingError(f"no pose topic ({readable}); the bag has: {held}", source)
    if len(poses) > 1:
        raise RecordingError(
            f"{len(poses)} pose topics: choose one with --topic (the viewer's Bag topic): "
            + _listed(topics, poses),
            source,
        )
    return poses[0]


def _connections(reader: AnyReader, topic: str, source: str) -> list[Any]:
    found = [c for c in reader.connections if c.topic == topic]
    count = sum(c.msgcount for c in found)
    if count > MAX_BAG_MESSAGES:
        raise RecordingError(
            f"{topic} has {count:,} messages: at most {MAX_BAG_MESSAGES:,} are read", source
        )
    return found


def _stamp(header: Any) -> float:
    stamp = header.stamp
    return float(stamp.sec) + float(stamp.nanosec) / NANOSECONDS_PER_SECOND


def _frame(name: str) -> str:
    """tf frame names with or without the ROS 1 leading slash are the same frame."""
    return name.lstrip("/")


def _read_poses(
    reader: AnyReader, source: str, topic: str, kind: PoseKind, marker: str | None
) -> tuple[str, np.ndarray, np.ndarray, _Stream]:
    """The pose samples of a topic: label, (N, 3) positions, (N, 4) x,y,z,w, times."""
    rows: list[tuple[float, float, float, float, float, float, float]] = []
    receive: list[float] = []
    stamps: list[float] = []
    children: Counter[str] = Counter()
    wanted = None if marker is None else _frame(marker)
    for connection, timestamp, raw in reader.messages(_connections(reader, topic, source)):
        msg: Any = reader.deserialize(raw, connection.msgtype)
        if kind == "TFMessage":
            transforms = list(msg.transforms)
            children.update(_frame(t.child_frame_id) for t in transforms)
            if wanted is None:
                if len(children) > 1:
                    continue  # refused below, with every child frame named
                transforms = transforms[:1]
            else:
                transforms = [t for t in transforms if _frame(t.child_frame_id) == wanted]
            for t in transforms:
                p, q = t.transform.translation, t.transform.rotation
                rows.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
                receive.append(timestamp / NANOSECONDS_PER_SECOND)
                stamps.append(_stamp(t.header))
            continue
        if kind == "PoseStamped":
            pose = msg.pose
            p, q = pose.position, pose.orientation
        elif kind == "Odometry":
            pose = msg.pose.pose
            p, q = pose.position, pose.orientation
        else:  # TransformStamped
            p, q = msg.transform.translation, msg.transform.rotation
        rows.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
        receive.append(timestamp / NANOSECONDS_PER_SECOND)
        stamps.append(_stamp(msg.header))
    label = topic
    if kind == "TFMessage":
        if wanted is None and len(children) > 1:
            raise RecordingError(
                f"{topic} holds {len(children)} child frames: choose one with --marker "
                "(the viewer's Marker): " + ", ".join(sorted(children)),
                source,
            )
        if wanted is not None and wanted not in children:
            held = ", ".join(sorted(children)) or "none"
            raise RecordingError(f"{topic} has no child frame {wanted!r}; it has: {held}", source)
        label = f"{topic} {wanted or next(iter(children), '')}"
    if len(rows) < 3:
        raise RecordingError(f"{topic}: {len(rows)} poses, too few to trace a joint", source)
    table = np.array(rows, dtype=float)
    stream = _Stream(np.array(receive), np.array(stamps))
    return label, table[:, :3], table[:, 3:], stream


def _times(stream: _Stream, topic: str) -> tuple[np.ndarray, str]:
    """Header stamps when they are set and increase, else the receive times; and which."""
    stamps = stream.stamps
    if len(stamps) > 1 and (stamps > 0).all() and (np.diff(stamps) > 0).all():
        return stamps, f"{topic}: times from the header stamps"
    why = "unset" if not (stamps > 0).any() else "not increasing"
    # Messages written in one tick share a receive time: a nanosecond apart each, so the
    # times increase (the bag gives them in receive order).
    receive = stream.receive + np.arange(len(stream.receive)) / NANOSECONDS_PER_SECOND
    return receive, f"{topic}: times from the bag's receive times (header stamps {why})"


def _joint_log(
    reader: AnyReader, source: str, topics: dict[str, str], notes: list[str]
) -> JointLog | None:
    """The bag's ``JointState`` topic as a joint log (names kept, to match the robot's)."""
    states = sorted(n for n, t in topics.items() if t == JOINT_STATE_TYPE)
    if not states:
        notes.append("no sensor_msgs/JointState topic: the take is split by its motion")
        return None
    if len(states) > 1 and JOINT_STATES_TOPIC not in states:
        raise RecordingError(
            f"{len(states)} JointState topics ({', '.join(states)}): dhscope reads "
            f"{JOINT_STATES_TOPIC} or a bag's only one",
            source,
        )
    topic = JOINT_STATES_TOPIC if JOINT_STATES_TOPIC in states else states[0]
    by_names: dict[tuple[str, ...], list[tuple[float, float, np.ndarray]]] = {}
    for connection, timestamp, raw in reader.messages(_connections(reader, topic, source)):
        msg: Any = reader.deserialize(raw, connection.msgtype)
        position = np.asarray(msg.position, dtype=np.float64)
        names = tuple(str(n) for n in msg.name)
        if not len(position) or (names and len(names) != len(position)):
            continue  # a message of velocities or efforts alone
        key = names or tuple("" for _ in position)  # unnamed: message order
        stamp = _stamp(msg.header)
        by_names.setdefault(key, []).append((timestamp / NANOSECONDS_PER_SECOND, stamp, position))
    if not by_names:
        raise RecordingError(f"{topic}: no joint positions in its messages", source)
    names, samples = max(by_names.items(), key=lambda item: len(item[1]))
    if len(by_names) > 1:
        others = sorted({n for key in by_names if key != names for n in key if n} - set(names))
        notes.append(
            f"{topic}: messages of other joints ignored ({', '.join(others) or 'unnamed'})"
        )
    if len(samples) < 2:
        raise RecordingError(f"{topic}: only {len(samples)} joint state", source)
    stream = _Stream(np.array([s[0] for s in samples]), np.array([s[1] for s in samples]))
    times, time_note = _times(stream, topic)
    values = np.array([s[2] for s in samples])
    if not np.isfinite(values).all():
        raise RecordingError(f"{topic}: joint positions that are not finite", source)
    notes.append(f"joint log {topic} ({len(names)} joints, {len(samples)} messages); {time_note}")
    named = names if all(names) else ()
    return JointLog(times - times[0], values, f"{_short_path(source)} {topic}", named)


# --------------------------------------------------------------------------- uploads


def bag_uploads(files: Sequence[tuple[str, bytes]]) -> bool:
    """Whether uploads are one ROS bag: one storage file, or a ROS 2 bag folder's
    ``metadata.yaml`` with its storage file(s) (a zip of the folder)."""
    stores = [n for n, c in files if bag_suffix(c[:16]) is not None]
    if not stores:
        return False
    others = [n for n, _ in files if n not in stores]
    return all(PurePosixPath(n.replace("\\", "/")).name == ROS2_METADATA for n in others) and (
        len(stores) == 1 or bool(others)
    )


def read_bag_uploads(
    files: Sequence[tuple[str, bytes]],
    *,
    topic: str | None = None,
    marker: str | None = None,
    units: UnitsOption = "auto",
    max_bytes: int,
) -> Recording:
    """A bag uploaded (see :func:`bag_uploads`), read as :func:`read_bag` reads a path.

    The bytes are written to a private temporary folder (``rosbags`` reads paths), named
    by their content's suffix, and removed once read.

    Raises:
        RecordingError: Over ``max_bytes``, or as :func:`read_bag`.
    """
    total = sum(len(c) for _, c in files)
    name = next(n for n, c in files if bag_suffix(c[:16]) is not None)
    name = PurePosixPath(name.replace("\\", "/")).name or name  # as the other uploads
    if total > max_bytes:
        raise RecordingError(f"{total:,} bytes is over the limit of {max_bytes:,} bytes", name)
    with tempfile.TemporaryDirectory(prefix="dhscope-bag-") as folder:
        root = Path(folder) / "bag"
        root.mkdir()
        metadata = [
            c for n, c in files if PurePosixPath(n.replace("\\", "/")).name == ROS2_METADATA
        ]
        stores = [(n, c) for n, c in files if bag_suffix(c[:16]) is not None]
        paths = []
        for upload_name, content in stores:
            suffix = bag_suffix(content[:16]) or ""
            # The upload's own name: a ROS 2 metadata.yaml names its storage files.
            base = PurePosixPath(upload_name.replace("\\", "/")).name
            if base in ("", ".", "..") or base.startswith("."):
                base = "bag"
            if not base.lower().endswith(suffix):
                base += suffix  # rosbags picks its reader by the suffix
            path = root / base
            path.write_bytes(content)
            paths.append(path)
        if metadata:
            (root / ROS2_METADATA).write_bytes(metadata[0])
            target = root
        else:
            target = paths[0]
        recording = read_bag(target, topic=topic, marker=marker, units=units)
    return _renamed(recording, str(target), name)


def _renamed(recording: Recording, temporary: str, name: str) -> Recording:
    """The recording with the temporary path replaced by the upload's name (the notes
    and the joint log's source begin with the bag's name)."""
    short = _short_path(temporary)

    def renamed(text: str) -> str:
        return name + text[len(short) :] if text.startswith(short) else text

    joints = tuple(replace(j, source=name) for j in recording.joints)
    notes = tuple(renamed(n) for n in recording.notes)
    log = recording.joint_log
    if log is not None:
        log = replace(log, source=renamed(log.source))
    return replace(recording, joints=joints, notes=notes, joint_log=log)


__all__ = [
    "BAG_SUFFIXES",
    "JOINT_STATE_TYPE",
    "MAX_BAG_MESSAGES",
    "POSE_TYPES",
    "PoseKind",
    "bag_suffix",
    "bag_uploads",
    "is_bag",
    "read_bag",
    "read_bag_uploads",
]
