"""How well a DH table explains the recorded points: the RMS distance of each joint's
points from the path the model predicts for the tracked point.

Each recording moved one joint with the others at their initial positions, so the
model predicts, for joint j, a circle (revolute) or a line (prismatic) traced by the
tracked point about or along the model's axis j at the initial pose. The tracked
point's place in the last frame is not known (a marker on the flange, not frame n's
origin), so it is estimated for each model by alternating least squares: given the
point, each sample's joint value is found in closed form; given those, the point is
linear. Both tables of a change are scored alike, each with its own best point. A
prismatic joint's line is scored by its direction only (its points' spread across the
model's axis direction): where the line sits is not measurable (a tracked offset
moves it), as in the identification itself.
Pure numpy; SI.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses

POINT_ITERATIONS = 60
"""Most alternations of the tracked-point estimate. It converges linearly: on a
simulated UR3 the point is 0.5 mm off after 8, 2 um after 16, 1e-11 m after 32."""

POINT_TOLERANCE = 1e-9
"""Stop once the estimated point moves by less than this (m) in one alternation."""


def _rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (m, 3, 3) about unit ``axis`` by ``angles`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def model_rms(
    table: DHTable, home: Sequence[float] | np.ndarray, points: Sequence[np.ndarray]
) -> tuple[float, np.ndarray]:
    """RMS distance (m) of every joint's recorded points from the model's path.

    Args:
        table: The model.
        home: Joint values during the recording (rad, m).
        points: Per joint, its (m_j, 3) points (tracked offsets already removed).

    Returns:
        The RMS over all points, and the estimated tracked point in frame n (m).
    """
    poses = frame_poses(table, np.asarray(home, dtype=float))
    rot_n, t_n = poses[-1][:3, :3], poses[-1][:3, 3]
    p_n = np.zeros(3)
    residuals = np.zeros(0)
    across: list[np.ndarray] = []
    for j, x in enumerate(points):
        if table.joint_types[j] != "R":
            z = poses[j][:3, 2]
            rel = np.asarray(x, dtype=float) - np.mean(x, axis=0)
            across.append((rel - np.outer(rel @ z, z)).reshape(-1))
    if not any(t == "R" for t in table.joint_types[: len(points)]):
        flat = np.concatenate(across) if across else np.zeros(3)
        return float(np.sqrt(np.mean(flat.reshape(-1, 3) ** 2) * 3)), p_n
    for _ in range(POINT_ITERATIONS):
        rows_a, rows_b = [], []
        p_home = rot_n @ p_n + t_n
        for j, x in enumerate(points):
            x = np.asarray(x, dtype=float)
            z, o = poses[j][:3, 2], poses[j][:3, 3]
            if table.joint_types[j] == "R":
                u = p_home - o
                u -= (u @ z) * z
                v = x - o
                v -= np.outer(v @ z, z)
                angles = np.arctan2(np.cross(u, v) @ z, v @ u)
                rot = _rotations(z, angles)
                rows_a.append(rot @ rot_n)
                rows_b.append(x - o - np.einsum("mij,j->mi", rot, t_n - o))
        a = np.concatenate(rows_a).reshape(-1, 3)
        b = np.concatenate(rows_b).reshape(-1)
        previous, (p_n, *_) = p_n, np.linalg.lstsq(a, b, rcond=None)
        residuals = a @ p_n - b
        if np.linalg.norm(p_n - previous) < POINT_TOLERANCE:
            break
    flat = np.concatenate([residuals, *across])
    rms = float(np.sqrt(np.mean(flat.reshape(-1, 3) ** 2) * 3))
    return rms, p_n


__all__ = ["POINT_ITERATIONS", "POINT_TOLERANCE", "model_rms"]
