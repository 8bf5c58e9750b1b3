"""Forward kinematics of a standard-DH chain, defined once.

T(q) = base . prod_i A_i(q_i) with
A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) for a revolute joint and
A_i = Rz(theta_i) Tz(d_i + q_i) Tx(a_i) Rx(alpha_i) for a prismatic one,
q in the robot's own joint values (rad, m). Vectorised over configurations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from dhscope.identify.forms.dh import DHTable


def dh_matrices(a: ArrayLike, alpha: ArrayLike, d: ArrayLike, theta: ArrayLike) -> np.ndarray:
    """Stack of A = Rz(theta) Tz(d) Tx(a) Rx(alpha), shape (..., 4, 4)."""
    a, alpha, d, theta = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (a, alpha, d, theta))
    )
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros((*a.shape, 4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = st * sa
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -ct * sa
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


def with_joint_values(
    rows: np.ndarray, joint_types: str, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A table's (n, 4) rows (a, alpha, d, theta in either DH convention) with the joint
    values added: q to theta for a revolute joint, to d for a prismatic one.

    Returns a, alpha, d, theta, the last two broadcast to q's shape (..., n).
    """
    q = np.asarray(q, dtype=float)
    revolute = np.array([t == "R" for t in joint_types])
    theta = rows[:, 3] + np.where(revolute, q, 0.0)
    d = rows[:, 2] + np.where(revolute, 0.0, q)
    return rows[:, 0], rows[:, 1], d, theta


def chain_poses(base: np.ndarray, mats: np.ndarray, extra: int = 0) -> np.ndarray:
    """World poses of frames 0..n from the base and the joints' transforms (..., n, 4, 4):
    (..., n+1+extra, 4, 4), the last ``extra`` poses left for the caller to fill."""
    n = mats.shape[-3]
    out = np.empty((*mats.shape[:-3], n + 1 + extra, 4, 4))
    out[..., 0, :, :] = base
    for i in range(n):
        out[..., i + 1, :, :] = out[..., i, :, :] @ mats[..., i, :, :]
    return out


def joint_transforms(table: DHTable, q: np.ndarray) -> np.ndarray:
    """A_i(q_i) for every joint: q (..., n) -> (..., n, 4, 4)."""
    return dh_matrices(*with_joint_values(table.as_array(), table.joint_types, q))


def frame_poses(table: DHTable, q: np.ndarray) -> np.ndarray:
    """World poses of frames 0..n: q (..., n) -> (..., n+1, 4, 4)."""
    return chain_poses(table.base, joint_transforms(table, q))


def end_pose(table: DHTable, q: np.ndarray) -> np.ndarray:
    """World pose of frame n: q (..., n) -> (..., 4, 4)."""
    return frame_poses(table, q)[..., -1, :, :]


def fk_deviation(
    table: DHTable,
    reference: DHTable,
    q: np.ndarray,
    point: np.ndarray | None = None,
) -> np.ndarray:
    """Distance (m) between the two chains' end points at configurations q (m, n).

    Args:
        table, reference: Chains with the same joint count.
        q: (m, n) joint values.
        point: A point in frame n of ``table`` (default its origin); in the
            reference it is taken at the same place relative to frame n.
    """
    p = np.zeros(3) if point is None else np.asarray(point, dtype=float)
    ph = np.append(p, 1.0)
    a = end_pose(table, q) @ ph
    b = end_pose(reference, q) @ ph
    return np.linalg.norm(a[..., :3] - b[..., :3], axis=-1)


__all__ = ["dh_matrices", "end_pose", "fk_deviation", "frame_poses", "joint_transforms"]
