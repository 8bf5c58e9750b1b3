"""Synthetic truth for tests: DH chains swept by the paper's protocol, noise-free or noisy.

Independent of the library's identification: only its forward kinematics (one
definition, itself tested against hand-computed transforms) is used to make points.
"""

from __future__ import annotations

import math

import numpy as np

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import end_pose, frame_poses
from dhscope.identify.io.recording import JointRecording, Recording


def pose(rx: float, ry: float, rz: float, t: tuple[float, float, float]) -> np.ndarray:
    """A 4x4 pose from XYZ Euler angles (rad) and a translation (m)."""
    cx, sx, cy, sy, cz, sz = (f(a) for a in (rx, ry, rz) for f in (math.cos, math.sin))
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    out = np.eye(4)
    out[:3, :3] = rot_z @ rot_y @ rot_x
    out[:3, 3] = t
    return out


def tracked_point_local(table: DHTable, home: np.ndarray, offset: float = 0.07) -> np.ndarray:
    """A point fixed in frame n, off the last joint axis (z_{n-1}) by ``offset`` m."""
    frames = frame_poses(table, home)
    last_axis_frame, end = frames[-2], frames[-1]
    # In the plane normal to the last axis through frame n's origin, ``offset`` away.
    helper = last_axis_frame[:3, 0]
    world = end[:3, 3] + offset * helper + 0.3 * offset * last_axis_frame[:3, 1]
    return (np.linalg.inv(end) @ np.append(world, 1.0))[:3]


def sweep(
    table: DHTable,
    home: np.ndarray,
    point: np.ndarray,
    *,
    span: float = math.radians(120),
    travel: float = 0.2,
    samples: int = 200,
    noise: float = 0.0,
    seed: int = 0,
) -> Recording:
    """The paper's protocol: each joint swept alone (positive direction) around ``home``."""
    rng = np.random.default_rng(seed)
    joints = []
    ph = np.append(point, 1.0)
    for i, jt in enumerate(table.joint_types):
        half = span / 2 if jt == "R" else travel / 2
        q = np.tile(home, (samples, 1))
        q[:, i] = home[i] + np.linspace(-half, half, samples)
        pts = (end_pose(table, q) @ ph)[:, :3]
        if noise:
            pts = pts + rng.normal(0.0, noise, pts.shape)
        joints.append(JointRecording(pts, f"j{i + 1}", f"j{i + 1}"))
    return Recording(tuple(joints))


def end_offset(identified: DHTable, truth: DHTable, home: np.ndarray) -> np.ndarray:
    """X with T_truth(q) X = T_identified(q), from the poses at ``home``."""
    return np.linalg.inv(end_pose(truth, home)) @ end_pose(identified, home)


def fk_error(
    identified: DHTable, truth: DHTable, home: np.ndarray, q: np.ndarray, point: np.ndarray
) -> float:
    """Largest distance (m) of the tracked point between the two chains over q (m, n)."""
    x = end_offset(identified, truth, home)
    ph = np.append(point, 1.0)
    # The tracked point in identified frame n coordinates, from its truth-frame coordinates.
    local = np.linalg.inv(x) @ ph
    a = (end_pose(identified, q) @ local)[:, :3]
    b = (end_pose(truth, q) @ ph)[:, :3]
    return float(np.linalg.norm(a - b, axis=1).max())


def pose_error(identified: DHTable, truth: DHTable, home: np.ndarray, q: np.ndarray) -> float:
    """Largest entry-wise difference of T_truth(q) X and T_identified(q) over q."""
    x = end_offset(identified, truth, home)
    return float(np.abs(end_pose(truth, q) @ x - end_pose(identified, q)).max())


# Classic arms (standard DH, SI), from Corke's Robotics Toolbox models (puma560, Stanford)
# and a textbook SCARA; joint types and a reasonable recording pose.
PUMA560 = DHTable.from_array(
    [
        [0, math.pi / 2, 0.6718, 0],
        [0.4318, 0, 0, 0],
        [0.0203, -math.pi / 2, 0.15005, 0],
        [0, math.pi / 2, 0.4318, 0],
        [0, -math.pi / 2, 0, 0],
        [0, 0, 0.0563, 0],
    ],
    "RRRRRR",
)
STANFORD = DHTable.from_array(
    [
        [0, -math.pi / 2, 0.412, 0],
        [0, math.pi / 2, 0.154, 0],
        [0, 0, 0.3, -math.pi / 2],
        [0, -math.pi / 2, 0, 0],
        [0, math.pi / 2, 0, 0],
        [0, 0, 0.263, 0],
    ],
    "RRPRRR",
)
SCARA = DHTable.from_array(
    [[0.35, 0, 0.4, 0], [0.3, math.pi, 0, 0], [0, 0, 0.1, 0], [0, 0, 0.05, 0]],
    "RRPR",
)


UR3 = DHTable.from_array(
    [
        [0.0, -math.pi / 2, 0.1519, 0.0],
        [0.24365, 0.0, 0.0, 0.0],
        [0.21325, 0.0, 0.0, 0.0],
        [0.0, -math.pi / 2, 0.11235, 0.0],
        [0.0, math.pi / 2, 0.08535, 0.0],
        [0.0, 0.0, 0.0819, 0.0],
    ],
    "RRRRRR",
)
"""UR3 nominal standard DH (a, alpha, d, theta; m, rad), base = identity."""

COBRA_LIKE = DHTable.from_array(
    [[0.4, 0.0, 0.205, 0.0], [0.25, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]],
    "RRPR",
)
"""A COBRA-like SCARA: parallel axes 1-2-3-4, identical axes 3-4, a prismatic joint."""

RECORDING_POSES = {
    "RRRRRR": np.array([0.1, -0.4, 0.6, -0.3, 0.5, 0.2]),
    "RRPR": np.array([0.2, 0.3, 0.05, 0.1]),
}
"""Joint values at the recording pose (rad, m), by joint types: non-zero, to exercise
the compensation of theta and d."""


STRETCHED_SCARA_POSE = np.zeros(4)
"""The paper's COBRA recording pose: joints 0 0 0 0, the SCARA stretched out, so that
axes 1, 2, 4 and a tracked point along x_4 lie on one line."""


def with_tracked_offset(rec: Recording, joint: int, offset: np.ndarray) -> Recording:
    """The recording with joint ``joint`` (1-based) having tracked another point: its
    samples moved by ``offset`` (m, base frame), as the paper's COBRA joint 3 was."""
    joints = list(rec.joints)
    jr = joints[joint - 1]
    joints[joint - 1] = JointRecording(jr.points + offset, jr.source, jr.name)
    return Recording(tuple(joints))
