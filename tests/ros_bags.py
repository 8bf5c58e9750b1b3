"""Writers of ROS bags (ROS 1 ``.bag``, ROS 2 sqlite3 and MCAP), for the bag tests.

From a simulated take: the tracked body as ``geometry_msgs/PoseStamped`` (or on ``/tf``
as world -> body, among the robot's own link frames) and the robot's
``sensor_msgs/JointState``, each stamped on its own clock, as a motion-capture bridge and
a robot driver record them.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

BagFormat = Literal["ros1", "sqlite3", "mcap"]
"""The three storage formats written."""

POSE_TOPIC = "/vrpn_client_node/tool/pose"
"""Where a VRPN bridge publishes the tracked body."""

TRACKER_EPOCH = 1_700_000_000.0
"""The tracker computer's clock at the take's start (s)."""

ROBOT_EPOCH = 1_700_000_123.25
"""The robot driver's clock at the take's start (s): not the tracker's."""

RECEIVE_DELAY = 0.004
"""Bag receive time after each header stamp (s)."""


def _time(ts: Any, seconds: float) -> Any:
    sec = int(seconds)
    return ts.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int((seconds - sec) * 1e9))


def _header(ts: Any, seconds: float, frame: str, ros1: bool, seq: int) -> Any:
    header = ts.types["std_msgs/msg/Header"]
    if ros1:
        return header(seq=seq, stamp=_time(ts, seconds), frame_id=frame)
    return header(stamp=_time(ts, seconds), frame_id=frame)


def write_bag(
    path: Path,
    fmt: BagFormat,
    times: np.ndarray,
    points: np.ndarray,
    quaternions: np.ndarray,
    q: np.ndarray | None,
    joint_names: Sequence[str],
    *,
    pose: Literal["pose", "tf"] = "pose",
    child: str = "tool",
    extra_tf_children: Sequence[str] = (),
    extra_pose_topics: Sequence[str] = (),
    stamps: bool = True,
) -> Path:
    """Write a bag of a take; returns what to pass to ``dhscope identify``.

    Args:
        path: ``x.bag`` (ros1) or a folder to create (ROS 2).
        fmt: Storage format.
        times: (N,) take times (s).
        points: (N, 3) tracked point (m).
        quaternions: (N, 4) x, y, z, w.
        q: (N, n) joint values, or None for no joint states.
        joint_names: Names in the JointState messages.
        pose: ``pose``: PoseStamped on :data:`POSE_TOPIC`; ``tf``: /tf world -> ``child``.
        child: The tracked frame on /tf.
        extra_tf_children: Other (static) child frames published on /tf with the body.
        extra_pose_topics: More PoseStamped topics (a few messages each: several poses).
        stamps: False: header stamps left zero (the receive times must be used).
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    ros1 = fmt == "ros1"
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if "tf2_msgs/msg/TFMessage" not in ts.types:  # Noetic's store has no tf2_msgs
        from rosbags.typesys import get_types_from_msg

        ts.register(
            get_types_from_msg(
                "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
            )
        )
    serialize = ts.serialize_ros1 if ros1 else ts.serialize_cdr
    if ros1:
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    types = ts.types
    point, quat = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Quaternion"]
    vec = types["geometry_msgs/msg/Vector3"]
    messages: list[tuple[int, Any, Any, str]] = []
    with writer:
        pose_type = "geometry_msgs/msg/PoseStamped" if pose == "pose" else "tf2_msgs/msg/TFMessage"
        conn = writer.add_connection(
            POSE_TOPIC if pose == "pose" else "/tf", pose_type, typestore=ts
        )
        extras = [
            writer.add_connection(t, "geometry_msgs/msg/PoseStamped", typestore=ts)
            for t in extra_pose_topics
        ]
        for k, (t, p, r) in enumerate(zip(times, points, quaternions, strict=True)):
            stamp = TRACKER_EPOCH + t if stamps else 0.0
            if pose == "pose":
                msg = types["geometry_msgs/msg/PoseStamped"](
                    header=_header(ts, stamp, "world", ros1, k),
                    pose=types["geometry_msgs/msg/Pose"](
                        position=point(x=p[0], y=p[1], z=p[2]),
                        orientation=quat(x=r[0], y=r[1], z=r[2], w=r[3]),
                    ),
                )
            else:
                frames = [(child, p, r)] + [
                    (c, np.array([0.3, 0.1 * i, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
                    for i, c in enumerate(extra_tf_children)
                ]
                msg = types["tf2_msgs/msg/TFMessage"](
                    transforms=[
                        types["geometry_msgs/msg/TransformStamped"](
                            header=_header(ts, stamp, "world", ros1, k),
                            child_frame_id=c,
                            transform=types["geometry_msgs/msg/Transform"](
                                translation=vec(x=pp[0], y=pp[1], z=pp[2]),
                                rotation=quat(x=rr[0], y=rr[1], z=rr[2], w=rr[3]),
                            ),
                        )
                        for c, pp, rr in frames
                    ]
                )
            receive = int((TRACKER_EPOCH + t + RECEIVE_DELAY) * 1e9)
            messages.append((receive, conn, msg, pose_type))
        for extra in extras:
            for k in range(3):
                msg = types["geometry_msgs/msg/PoseStamped"](
                    header=_header(ts, TRACKER_EPOCH + k, "world", ros1, k),
                    pose=types["geometry_msgs/msg/Pose"](
                        position=point(x=0.0, y=0.0, z=float(k)),
                        orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
                    ),
                )
                receive = int((TRACKER_EPOCH + k) * 1e9)
                messages.append((receive, extra, msg, "geometry_msgs/msg/PoseStamped"))
        if q is not None:
            js_conn = writer.add_connection(
                "/joint_states", "sensor_msgs/msg/JointState", typestore=ts
            )
            # The driver publishes at its own rate on its own clock (every other tracker sample).
            for k in range(0, len(times), 2):
                stamp = ROBOT_EPOCH + times[k]
                msg = types["sensor_msgs/msg/JointState"](
                    header=_header(ts, stamp, "", ros1, k),
                    name=list(joint_names),
                    position=np.asarray(q[k], dtype=np.float64),
                    velocity=np.zeros(0),
                    effort=np.zeros(0),
                )
                receive = int((TRACKER_EPOCH + times[k] + RECEIVE_DELAY) * 1e9)
                messages.append((receive, js_conn, msg, "sensor_msgs/msg/JointState"))
        for receive, connection, msg, msgtype in sorted(messages, key=lambda m: m[0]):
            writer.write(connection, receive, serialize(msg, msgtype))
    return path
