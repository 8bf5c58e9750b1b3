"""Craig's modified DH, defined once: the table, its forward kinematics, and the
exact conversions to and from the standard table.

Row i = (a_{i-1}, alpha_{i-1}, d_i, theta_i) relates frame i-1 to frame i:

    A_i(q_i) = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i + q_i) Tz(d_i)    (revolute)
    A_i(q_i) = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i + q_i)    (prismatic)

(J. J. Craig, *Introduction to Robotics*, 3rd ed., eq. 3.6), with frame i on axis
i, its x along the common normal towards axis i+1. Frame n is on the last axis;
the fixed ``flange`` row n+1 (a_n, alpha_n, d_{n+1}, theta_{n+1}), as in Franka's
published Panda table, carries frame n to the last frame, which is the standard
table's frame n: so ``base`` (frame 0 in the world) and a point in the last frame
mean the same in both conventions.

A modified table is not identified on its own: it is written from the standard
frames (:func:`standard_to_modified`), which already hold every convention choice
(sign, parallel origin, nominal following). Modified frame i is the standard
frame i-1 turned by theta_i and moved by d_i along axis i (standard
S_i = M_i Tx(a_i) Rx(alpha_i), and Tx, Rx commute), so

    modified row i = (a_{i-1}, alpha_{i-1}, d_i, theta_i) of the standard rows,

with a_0 = alpha_0 = 0, and the last standard row's a_n, alpha_n in the flange.
Where the last frame sits on the last axis (d_n) goes into the flange too when
alpha_n = 0, as Craig recommends (frame n where the normal from axis n-1 meets
axis n, d_n = 0) and as Franka writes it (d_7 = 0, flange d = 0.107 m).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from dhscope.identify.forms.dh import DHRow, DHTable, check_rows, row_difference, wrap_angle
from dhscope.identify.forms.kinematics import chain_poses, with_joint_values
from dhscope.identify.geometry.conventions import DH_CONVENTIONS, DHConvention

ZERO_TWIST = 1e-12
"""|alpha_n| under this (rad) is a last frame parallel to the previous one: its
d_n moves into the flange row. (Exact rows give 0 or a nominal's twist; 1e-12 rad
over a metre-long flange moves nothing measurable, 1e-12 m.)"""


@dataclass(frozen=True)
class ModifiedRow:
    """One modified (Craig) DH row (SI: m, rad)."""

    a: float
    """a_{i-1}: distance from axis i-1 to axis i along x_{i-1} (m)."""
    alpha: float
    """alpha_{i-1}: angle from axis i-1 to axis i about x_{i-1} (rad)."""
    d: float
    """d_i: distance from x_{i-1} to x_i along axis i (m)."""
    theta: float
    """theta_i: angle from x_{i-1} to x_i about axis i (rad)."""

    def as_array(self) -> np.ndarray:
        """a, alpha, d, theta (the standard table's column order)."""
        return np.array([self.a, self.alpha, self.d, self.theta])


ZERO_ROW = ModifiedRow(0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ModifiedTable:
    """A serial chain in Craig's modified DH, with its base and its fixed flange row."""

    rows: tuple[ModifiedRow, ...]
    """Rows 1..n: (a_{i-1}, alpha_{i-1}, d_i, theta_i)."""
    joint_types: str
    """One letter per joint, R or P."""
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    """World pose of frame 0 (4x4)."""
    flange: ModifiedRow = ZERO_ROW
    """Fixed row n+1 (a_n, alpha_n, d_{n+1}, theta_{n+1}): frame n to the last frame."""

    def __post_init__(self) -> None:
        check_rows(len(self.rows), self.joint_types)

    @property
    def n(self) -> int:
        return len(self.rows)

    def as_array(self) -> np.ndarray:
        """(n, 4) columns a_{i-1}, alpha_{i-1}, d_i, theta_i (without the flange)."""
        return np.array([r.as_array() for r in self.rows]).reshape(-1, 4)

    def with_flange(self) -> np.ndarray:
        """(n+1, 4): the rows and the flange row last, as Franka's table is written."""
        return np.vstack([self.as_array(), self.flange.as_array()])

    @classmethod
    def from_array(
        cls, rows: np.ndarray, joint_types: str, base: np.ndarray | None = None
    ) -> ModifiedTable:
        """From an (n, 4) array, or (n+1, 4) with the flange row last."""
        arr = np.asarray(rows, dtype=float).reshape(-1, 4)
        n = len(joint_types)
        if len(arr) not in (n, n + 1):
            raise ValueError(f"{len(arr)} modified DH rows for {n} joints (n, or n+1: flange)")
        flange = ModifiedRow(*map(float, arr[n])) if len(arr) == n + 1 else ZERO_ROW
        return cls(
            tuple(ModifiedRow(*map(float, r)) for r in arr[:n]),
            joint_types,
            np.eye(4) if base is None else np.asarray(base, dtype=float),
            flange,
        )


def modified_matrices(a: ArrayLike, alpha: ArrayLike, d: ArrayLike, theta: ArrayLike) -> np.ndarray:
    """Stack of A = Rx(alpha) Tx(a) Rz(theta) Tz(d), shape (..., 4, 4)."""
    a, alpha, d, theta = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (a, alpha, d, theta))
    )
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros((*a.shape, 4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st
    out[..., 0, 3] = a
    out[..., 1, 0] = st * ca
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -sa
    out[..., 1, 3] = -sa * d
    out[..., 2, 0] = st * sa
    out[..., 2, 1] = ct * sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = ca * d
    out[..., 3, 3] = 1.0
    return out


def modified_joint_transforms(table: ModifiedTable, q: np.ndarray) -> np.ndarray:
    """A_i(q_i) for every joint: q (..., n) -> (..., n, 4, 4)."""
    return modified_matrices(*with_joint_values(table.as_array(), table.joint_types, q))


def modified_frame_poses(table: ModifiedTable, q: np.ndarray) -> np.ndarray:
    """World poses of frames 0..n and of the last (flange) frame: (..., n+2, 4, 4)."""
    out = chain_poses(table.base, modified_joint_transforms(table, q), extra=1)
    out[..., -1, :, :] = out[..., -2, :, :] @ modified_matrices(*table.flange.as_array())
    return out


def modified_end_pose(table: ModifiedTable, q: np.ndarray) -> np.ndarray:
    """World pose of the last (flange) frame, the standard frame n: (..., 4, 4)."""
    return modified_frame_poses(table, q)[..., -1, :, :]


def standard_to_modified(table: DHTable) -> ModifiedTable:
    """The same chain in modified DH: the same frames' numbers, regrouped (exact).

    Modified row i takes a_{i-1}, alpha_{i-1} from standard row i-1 (0 for i = 1)
    and d_i, theta_i from standard row i; the last row's a_n, alpha_n go into the
    flange, and its d_n too when alpha_n = 0 and joint n is revolute (Craig's
    d_n = 0; a prismatic joint keeps its offset in its own d).
    """
    arr = table.as_array()
    n = table.n
    rows = []
    for i in range(n):
        a_prev, alpha_prev = (0.0, 0.0) if i == 0 else (arr[i - 1, 0], arr[i - 1, 1])
        rows.append(ModifiedRow(float(a_prev), float(alpha_prev), float(arr[i, 2]), arr[i, 3]))
    a_n, alpha_n, d_n = (float(v) for v in arr[-1, :3])
    if abs(alpha_n) < ZERO_TWIST and table.joint_types[-1] == "R":
        last = rows[-1]
        rows[-1] = ModifiedRow(last.a, last.alpha, 0.0, last.theta)
        flange = ModifiedRow(a_n, alpha_n, d_n, 0.0)
    else:
        flange = ModifiedRow(a_n, alpha_n, 0.0, 0.0)
    rows = [ModifiedRow(r.a, r.alpha, r.d, float(r.theta)) for r in rows]
    return ModifiedTable(tuple(rows), table.joint_types, np.array(table.base, dtype=float), flange)


def modified_to_standard(table: ModifiedTable) -> DHTable:
    """The same chain in standard DH (exact).

    Row 1's a_0, alpha_0 move into the base (the standard frame 0 sits on axis 1);
    the flange row becomes the last row's a_n, alpha_n, and its d and theta fold
    into d_n, theta_n where they commute with it.

    Raises:
        ValueError: a flange with both a twist or length and a d or theta that a
            standard row cannot hold (Rx Tx Rz Tz with all four non-zero).
    """
    arr = table.as_array()
    n = table.n
    base = np.array(table.base, dtype=float) @ modified_matrices(arr[0, 0], arr[0, 1], 0.0, 0.0)
    a_f, alpha_f, d_f, theta_f = (float(v) for v in table.flange.as_array())
    d_n, theta_n = float(arr[-1, 2]), float(arr[-1, 3])
    if d_f == 0.0 and theta_f == 0.0:
        last = (a_f, alpha_f, d_n, theta_n)
    elif alpha_f == 0.0 and theta_f == 0.0:
        last = (a_f, 0.0, d_n + d_f, theta_n)  # Tx(a) Tz(d) = Tz(d) Tx(a)
    elif alpha_f == 0.0 and a_f == 0.0:
        last = (0.0, 0.0, d_n + d_f, float(wrap_angle(theta_n + theta_f)))  # Rz, Tz commute
    else:
        raise ValueError(
            "the flange row (a, alpha, d, theta all used) has no standard DH form: "
            "give a zero a and alpha, or a zero d and theta"
        )
    rows = [
        DHRow(float(arr[i + 1, 0]), float(arr[i + 1, 1]), float(arr[i, 2]), float(arr[i, 3]))
        for i in range(n - 1)
    ]
    rows.append(DHRow(*last))
    return DHTable(tuple(rows), table.joint_types, base)


def dh_table_in(
    convention: DHConvention, rows: np.ndarray, joint_types: str, base: np.ndarray | None = None
) -> DHTable:
    """The standard table of rows written in ``convention`` (a robot file's ``dh``).

    Args:
        convention: How ``rows`` are written.
        rows: (n, 4) a, alpha, d, theta; modified tables may have row n+1, the flange.
        joint_types: R/P per joint.
        base: World pose of frame 0.

    Raises:
        ValueError: a flange that no standard table holds (:func:`modified_to_standard`).
    """
    if convention == "modified":
        return modified_to_standard(ModifiedTable.from_array(rows, joint_types, base))
    return DHTable.from_array(rows, joint_types, base)


CraigMotion = Literal["alpha", "a", "theta", "d"]
"""The elementary motions of a modified row, in Craig's order (the order they apply)."""

CRAIG_MOTIONS: tuple[CraigMotion, ...] = ("alpha", "a", "theta", "d")
"""Motion k is played for phase in [k, k+1] (the standard stepper plays theta, d, a, alpha)."""


def modified_motion_pose(
    table: ModifiedTable, q: np.ndarray, step: int, phase: float
) -> np.ndarray:
    """(4, 4) pose of frame ``step - 1`` carried part way to frame ``step`` at ``q``.

    Frame step-1 times Rx(s0 alpha) Tx(s1 a) Rz(s2 (theta + q)) Tz(s3 d), with s_k =
    clip(phase - k, 0, 1): at phase 4 it is frame ``step`` of
    :func:`modified_frame_poses`; step n+1 is the flange row. For a stepper showing
    Craig's frames beside the standard ones.

    Raises:
        ValueError: ``step`` outside 1..n+1.
    """
    if not 1 <= step <= table.n + 1:
        raise ValueError(f"step {step} outside 1..{table.n + 1}")
    q = np.asarray(q, dtype=float)
    frames = modified_frame_poses(table, q)
    a, alpha, d, theta = (float(v) for v in table.with_flange()[step - 1])
    if step <= table.n:
        if table.joint_types[step - 1] == "R":
            theta += float(q[step - 1])
        else:
            d += float(q[step - 1])
    s = [min(max(phase - k, 0.0), 1.0) for k in range(4)]
    pieces = modified_matrices(
        [0.0, s[1] * a, 0.0, 0.0],
        [s[0] * alpha, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, s[3] * d],
        [0.0, 0.0, s[2] * theta, 0.0],
    )  # Rx(alpha), Tx(a), Rz(theta), Tz(d)
    out = frames[step - 1].copy()
    for piece in pieces:
        out = out @ piece
    return out


def modified_difference(table: ModifiedTable, reference: ModifiedTable) -> np.ndarray:
    """(n+1, 4) table - reference, flange row last, angles wrapped (m, rad)."""
    return row_difference(table.with_flange(), reference.with_flange())


__all__ = [
    "CRAIG_MOTIONS",
    "DH_CONVENTIONS",
    "ZERO_ROW",
    "ZERO_TWIST",
    "CraigMotion",
    "DHConvention",
    "ModifiedRow",
    "ModifiedTable",
    "dh_table_in",
    "modified_difference",
    "modified_end_pose",
    "modified_frame_poses",
    "modified_joint_transforms",
    "modified_matrices",
    "modified_motion_pose",
    "modified_to_standard",
    "standard_to_modified",
]
