"""Hayati's parameters for near-parallel axes, defined once: the row, its transform, FK.

A standard DH row of two (nearly) parallel axes is ill-conditioned: the common
normal runs off to infinity as the axes tilt, and d swings with it. Hayati's
row replaces d by a rotation about y and keeps every parameter small and smooth:

    A_i(q_i) = Rz(theta_i + q_i) Tx(a_i) Rx(alpha_i) Ry(beta_i)      (revolute)
    A_i(q_i) = Tz(q_i) Rz(theta_i) Tx(a_i) Rx(alpha_i) Ry(beta_i)    (prismatic)

with no d: frame i's origin is where axis i+1 pierces the plane through frame
i-1's origin normal to z_{i-1} (axis i), theta_i and a_i say where in that plane,
alpha_i and beta_i turn z_{i-1} onto axis i+1. This is the form of
S. A. Hayati, "Robot arm geometric link parameter estimation", Proc. 22nd IEEE
Conference on Decision and Control, 1983, pp. 1477-1482, and of Hayati and
Mirmirani, "Improving the absolute positioning accuracy of robot manipulators",
J. Robotic Systems 2(4), 1985, pp. 397-413, as written in Mooring, Roth and Driels,
*Fundamentals of Manipulator Calibration* (Wiley, 1991), sec. 2.3: rotation theta
about z, translation a along the new x, rotation alpha about that x, rotation beta
about the new y (all about moving axes, so the matrices multiply left to right).

A :class:`HayatiChain` mixes rows: Hayati rows for near-parallel pairs and
standard DH rows (``identify.dh.DHRow``, ``identify.kinematics.dh_matrices``) for
the others, as calibration models do. q is in the robot's own joint values (rad,
m), vectorised over configurations, as in ``identify.kinematics``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from dhscope.identify.forms.dh import DHRow, DHTable, row_between, wrap_angle
from dhscope.identify.forms.kinematics import dh_matrices

MIN_PIERCE_COSINE = 1e-3
"""|z_{i-1} . z_i| under this: axis i+1 runs (almost) inside the plane normal to
axis i, so its piercing point is far away or undefined: no Hayati row there
(Hayati's model is for nearly parallel axes, where this cosine is close to 1)."""


@dataclass(frozen=True)
class HayatiRow:
    """One Hayati row (SI: m, rad): Rz(theta) Tx(a) Rx(alpha) Ry(beta), no d."""

    theta: float
    """Joint angle offset: angle from x_{i-1} to the direction of a, about z_{i-1} (rad)."""
    a: float
    """Distance from frame i-1's origin to axis i+1, in the plane normal to z_{i-1} (m)."""
    alpha: float
    """Rotation about the new x (rad)."""
    beta: float
    """Rotation about the new y (rad): the tilt that replaces d."""

    def as_array(self) -> np.ndarray:
        """theta, a, alpha, beta."""
        return np.array([self.theta, self.a, self.alpha, self.beta])


def _elementary(shape: tuple[int, ...]) -> np.ndarray:
    out = np.zeros((*shape, 4, 4))
    out[..., 3, 3] = 1.0
    return out


def hayati_matrices(
    theta: ArrayLike, a: ArrayLike, alpha: ArrayLike, beta: ArrayLike
) -> np.ndarray:
    """Stack of A = Rz(theta) Tx(a) Rx(alpha) Ry(beta), shape (..., 4, 4)."""
    theta, a, alpha, beta = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (theta, a, alpha, beta))
    )
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    cb, sb = np.cos(beta), np.sin(beta)
    # Rz(theta) Rx(alpha) Ry(beta), multiplied out; the translation is Rz(theta) (a, 0, 0).
    out = _elementary(theta.shape)
    out[..., 0, 0] = ct * cb - st * sa * sb
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = ct * sb + st * sa * cb
    out[..., 1, 0] = st * cb + ct * sa * sb
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = st * sb - ct * sa * cb
    out[..., 2, 0] = -ca * sb
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca * cb
    out[..., 0, 3] = a * ct
    out[..., 1, 3] = a * st
    return out


@dataclass(frozen=True)
class HayatiChain:
    """A serial chain of Hayati rows (near-parallel pairs) and standard DH rows."""

    rows: tuple[HayatiRow | DHRow, ...]
    """Rows 1..n: a :class:`HayatiRow` or a standard ``DHRow`` each."""
    joint_types: str
    """One letter per joint, R or P."""
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    """World pose of frame 0 (4x4)."""

    def __post_init__(self) -> None:
        if len(self.rows) != len(self.joint_types):
            raise ValueError(f"{len(self.rows)} rows for joint types {self.joint_types!r}")

    @property
    def n(self) -> int:
        return len(self.rows)

    @property
    def hayati_rows(self) -> tuple[int, ...]:
        """1-based indices of the Hayati rows."""
        return tuple(i for i, r in enumerate(self.rows, start=1) if isinstance(r, HayatiRow))


def hayati_joint_transforms(chain: HayatiChain, q: np.ndarray) -> np.ndarray:
    """A_i(q_i) for every row of the chain: q (..., n) -> (..., n, 4, 4)."""
    q = np.asarray(q, dtype=float)
    out = np.empty((*q.shape[:-1], chain.n, 4, 4))
    for i, (row, jt) in enumerate(zip(chain.rows, chain.joint_types, strict=True)):
        qi = q[..., i]
        revolute = jt == "R"
        if isinstance(row, HayatiRow):
            mat = hayati_matrices(row.theta + (qi if revolute else 0.0), row.a, row.alpha, row.beta)
            out[..., i, :, :] = np.broadcast_to(mat, out[..., i, :, :].shape)
            if not revolute:
                # Tz(q) first: the joint slides along z_{i-1}, as d would.
                out[..., i, 2, 3] += qi
        else:
            theta = row.theta + (qi if revolute else 0.0)
            d = row.d + (0.0 if revolute else qi)
            out[..., i, :, :] = np.broadcast_to(
                dh_matrices(row.a, row.alpha, d, theta), out[..., i, :, :].shape
            )
    return out


def hayati_frame_poses(chain: HayatiChain, q: np.ndarray) -> np.ndarray:
    """World poses of frames 0..n: q (..., n) -> (..., n+1, 4, 4)."""
    mats = hayati_joint_transforms(chain, q)
    out = np.empty((*mats.shape[:-3], chain.n + 1, 4, 4))
    out[..., 0, :, :] = chain.base
    for i in range(chain.n):
        out[..., i + 1, :, :] = out[..., i, :, :] @ mats[..., i, :, :]
    return out


def hayati_end_pose(chain: HayatiChain, q: np.ndarray) -> np.ndarray:
    """World pose of frame n: q (..., n) -> (..., 4, 4)."""
    return hayati_frame_poses(chain, q)[..., -1, :, :]


def hayati_row_between(
    prev: np.ndarray, point: np.ndarray, direction: np.ndarray, x_hint: np.ndarray
) -> tuple[HayatiRow, np.ndarray]:
    """The Hayati row from frame ``prev`` to the line (``point``, ``direction``).

    Args:
        prev: (4, 4) pose of frame i-1 (z on axis i, origin on axis i).
        point, direction: Axis i+1 (direction unit).
        x_hint: The standard frame i's x: a's sign (and so theta) follows it, so
            that theta stays next to the standard table's theta.

    Returns:
        The row and frame i's pose (z on axis i+1, origin where it pierces the
        plane normal to z_{i-1} through frame i-1's origin).

    Raises:
        ValueError: Axis i+1 is (nearly) normal to axis i: no piercing point.
    """
    o, x0, y0, z0 = prev[:3, 3], prev[:3, 0], prev[:3, 1], prev[:3, 2]
    direction = np.asarray(direction, dtype=float)
    cos = float(direction @ z0)
    if abs(cos) < MIN_PIERCE_COSINE:
        raise ValueError("axis i+1 is normal to axis i: no Hayati row")
    pierce = point + direction * float((o - point) @ z0) / cos
    r = pierce - o
    length = float(np.linalg.norm(r))
    u = r / length if length > 0 else np.asarray(x_hint, dtype=float)
    a = length
    if u @ x_hint < 0:
        u, a = -u, -a
    theta = math.atan2(float(u @ y0), float(u @ x0))
    rz = hayati_matrices(theta, a, 0.0, 0.0)
    z_local = (prev @ rz)[:3, :3].T @ direction
    # Rx(alpha) Ry(beta) e_z = (sin b, -sin a cos b, cos a cos b).
    beta = math.asin(max(-1.0, min(1.0, float(z_local[0]))))
    alpha = math.atan2(-float(z_local[1]), float(z_local[2]))
    row = HayatiRow(float(wrap_angle(theta)), a, alpha, beta)
    return row, prev @ hayati_matrices(row.theta, row.a, row.alpha, row.beta)


def hayati_chain(
    standard_frames: Sequence[np.ndarray],
    table: DHTable,
    pairs: Sequence[int],
    home: np.ndarray | None = None,
) -> HayatiChain:
    """The chain with Hayati rows for the given pairs, from the standard frames.

    Args:
        standard_frames: World poses of standard DH frames 0..n at the recording
            pose (``FrameStep.pose``); frame i has z on axis i+1.
        table: The standard table of those frames (joint types, home compensation).
        pairs: 1-based i of the pairs (axis i, axis i+1) written as Hayati rows
            (revolute joints only: a prismatic axis's line is not measured, only its
            direction; i = n has no axis i+1; both stay standard rows).
        home: Joint values at the recording pose (rad, m).

    The other rows are re-read from the frames (``dh.row_between``): a row after a
    Hayati row starts from the Hayati frame, whose origin is elsewhere on the same
    axis, so its d (and theta) change while its a and alpha do not.
    """
    n = table.n
    home_arr = np.zeros(n) if home is None else np.asarray(home, dtype=float)
    chosen = {i for i in pairs if 1 <= i < n}
    prev = np.asarray(standard_frames[0], dtype=float)
    rows: list[HayatiRow | DHRow] = []
    for i in range(1, n + 1):
        std = np.asarray(standard_frames[i], dtype=float)
        jt = table.joint_types[i - 1]
        if i in chosen and jt == "R":
            row, prev = hayati_row_between(prev, std[:3, 3], std[:3, 2], std[:3, 0])
            rows.append(
                HayatiRow(
                    float(wrap_angle(row.theta - home_arr[i - 1])), row.a, row.alpha, row.beta
                )
            )
            continue
        dh = row_between(prev, std)
        if jt == "R":
            dh = DHRow(
                dh.a,
                float(wrap_angle(dh.alpha)),
                dh.d,
                float(wrap_angle(dh.theta - home_arr[i - 1])),
            )
        else:
            dh = DHRow(
                dh.a,
                float(wrap_angle(dh.alpha)),
                dh.d - home_arr[i - 1],
                float(wrap_angle(dh.theta)),
            )
        rows.append(dh)
        prev = std
    return HayatiChain(tuple(rows), table.joint_types, table.base.copy())


__all__ = [
    "MIN_PIERCE_COSINE",
    "HayatiChain",
    "HayatiRow",
    "hayati_chain",
    "hayati_end_pose",
    "hayati_frame_poses",
    "hayati_joint_transforms",
    "hayati_matrices",
    "hayati_row_between",
]
