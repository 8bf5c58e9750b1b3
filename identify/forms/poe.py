"""The product of exponentials (POE), defined once: screw axes and the home pose.

Brockett's formula, in the space form of Lynch and Park (*Modern Robotics*, 2017,
eq. 4.14):

    T(q) = exp([S_1] q_1) exp([S_2] q_2) ... exp([S_n] q_n) M

S_i = (omega_i, v_i) is joint i's screw axis in the world frame (the frame of
``base`` and ``frames`` in the report) at q = 0: for a revolute joint omega_i is
the unit axis direction and v_i = -omega_i x p_i for any point p_i on it; for a
prismatic one omega_i = 0 and v_i is the unit direction of motion. M is the pose
of the last frame at q = 0 (Lynch and Park's "home configuration"; not the
recording's initial positions, the report's ``home``): the standard frame n,
whose origin is the tracked point's foot on the last axis. q is in the robot's
own joint values, as in the DH tables. The screws are written from the same
frames as the DH tables (:func:`poe_from_table`), not identified again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import frame_poses


@dataclass(frozen=True)
class PoeModel:
    """A serial chain as screw axes (world frame, q = 0) and the home pose M."""

    screws: np.ndarray
    """(n, 6) screw axes S_i = (omega_i, v_i): omega unit (R) or 0 (P)."""
    joint_types: str
    """One letter per joint, R or P."""
    home: np.ndarray
    """(4, 4) M: world pose of the last frame at q = 0."""

    @property
    def n(self) -> int:
        return len(self.joint_types)


def poe_from_table(table: DHTable) -> PoeModel:
    """Screw axes and M of a standard DH chain: axis i is z_{i-1} through origin i-1 at q = 0."""
    poses = frame_poses(table, np.zeros(table.n))
    screws = np.zeros((table.n, 6))
    for i, jt in enumerate(table.joint_types):
        z, p = poses[i][:3, 2], poses[i][:3, 3]
        if jt == "R":
            screws[i] = np.concatenate([z, -np.cross(z, p)])
        else:
            screws[i, 3:] = z
    return PoeModel(screws, table.joint_types, poses[-1].copy())


def _hat(w: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) skew-symmetric matrices [w]."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def screw_exponentials(model: PoeModel, q: np.ndarray) -> np.ndarray:
    """exp([S_i] q_i) for every joint: q (..., n) -> (..., n, 4, 4).

    Closed forms (Lynch and Park eq. 3.51, 3.88): a unit rotation screw gives
    R = I + sin(q) [w] + (1 - cos q) [w]^2 and p = (I q + (1 - cos q) [w] +
    (q - sin q) [w]^2) v; a pure translation gives R = I, p = v q.
    """
    q = np.asarray(q, dtype=float)[..., None, None]  # (..., n, 1, 1)
    w = model.screws[:, :3]
    v = model.screws[:, 3:]
    w_hat = _hat(w)  # (n, 3, 3)
    w_hat2 = w_hat @ w_hat
    eye = np.eye(3)
    s, c = np.sin(q), np.cos(q)
    rot = eye + s * w_hat + (1 - c) * w_hat2
    g = eye * q + (1 - c) * w_hat + (q - s) * w_hat2
    revolute = np.array([t == "R" for t in model.joint_types])[:, None, None]
    rot = np.where(revolute, rot, eye)
    g = np.where(revolute, g, eye * q)
    out = np.zeros((*rot.shape[:-2], 4, 4))
    out[..., :3, :3] = rot
    out[..., :3, 3] = (g @ v[..., None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def poe_end_pose(model: PoeModel, q: np.ndarray) -> np.ndarray:
    """World pose of the last frame: q (..., n) -> (..., 4, 4)."""
    exps = screw_exponentials(model, q)
    out = np.broadcast_to(np.eye(4), (*exps.shape[:-3], 4, 4)).copy()
    for i in range(model.n):
        out = out @ exps[..., i, :, :]
    return out @ model.home


__all__ = ["PoeModel", "poe_end_pose", "poe_from_table", "screw_exponentials"]
