"""Standard DH parameters: the table, and rows read off a pair of frames (paper eq. 28-31).

A row i relates frame i-1 to frame i: d along z_{i-1}, theta about z_{i-1},
a along x_i, alpha about x_i. Angles are wrapped to (-pi, pi]. Joint values at
the recording's initial position are compensated here, so that the table is in
the robot's own joint coordinates (q = 0 at the robot's zero, not at ``home``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dhscope.identify.io.recording import JointType, as_joint_type


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap to (-pi, pi]."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


@dataclass(frozen=True)
class DHRow:
    """One standard DH row (SI: m, rad)."""

    a: float
    """Link length: distance from z_{i-1} to z_i along x_i (m)."""
    alpha: float
    """Link twist: angle from z_{i-1} to z_i about x_i (rad)."""
    d: float
    """Link offset: distance along z_{i-1} to the common normal (m)."""
    theta: float
    """Joint angle offset: angle from x_{i-1} to x_i about z_{i-1} (rad)."""

    def as_array(self) -> np.ndarray:
        return np.array([self.a, self.alpha, self.d, self.theta])


def check_rows(n_rows: int, joint_types: str) -> None:
    """A table's rows match its joint types, one R or P each (any DH convention)."""
    if n_rows != len(joint_types):
        raise ValueError(f"{n_rows} DH rows for joint types {joint_types!r}")
    if set(joint_types) - {"R", "P"}:
        raise ValueError(f"joint types must be R or P, not {joint_types!r}")


@dataclass(frozen=True)
class DHTable:
    """A serial chain in standard DH, with its base transform."""

    rows: tuple[DHRow, ...]
    """Rows 1..n."""
    joint_types: str
    """One letter per joint, R or P (e.g. ``RRPR``)."""
    base: np.ndarray = field(default_factory=lambda: np.eye(4))
    """World pose of frame 0 (4x4)."""

    def __post_init__(self) -> None:
        check_rows(len(self.rows), self.joint_types)

    @property
    def n(self) -> int:
        return len(self.rows)

    def as_array(self) -> np.ndarray:
        """(n, 4) columns a, alpha, d, theta."""
        return np.array([r.as_array() for r in self.rows]).reshape(-1, 4)

    @classmethod
    def from_array(
        cls, rows: np.ndarray, joint_types: str, base: np.ndarray | None = None
    ) -> DHTable:
        """From an (n, 4) array of a, alpha, d, theta."""
        arr = np.asarray(rows, dtype=float).reshape(-1, 4)
        return cls(
            tuple(DHRow(*map(float, r)) for r in arr),
            joint_types,
            np.eye(4) if base is None else np.asarray(base, dtype=float),
        )


def row_between(prev: np.ndarray, cur: np.ndarray) -> DHRow:
    """The DH row from frame ``prev`` to frame ``cur`` (4x4 poses; eq. 28-31).

    Only the x and z columns and the origins are used, as in the paper, so a
    frame whose x was copied from its predecessor gives exactly theta = 0.
    """
    x0, z0, p0 = prev[:3, 0], prev[:3, 2], prev[:3, 3]
    x1, z1, p1 = cur[:3, 0], cur[:3, 2], cur[:3, 3]
    d = float((p1 - p0) @ z0)
    theta = math.atan2(float(np.cross(x0, x1) @ z0), float(x0 @ x1))
    a = float((p1 - p0) @ x1)
    alpha = math.atan2(float(np.cross(z0, z1) @ x1), float(z0 @ z1))
    return DHRow(a, alpha, d, theta)


def joint_offset_row(row: DHRow, joint_type: JointType, home: float) -> DHRow:
    """Remove the joint's value at the recording pose from its variable parameter."""
    if joint_type == "R":
        return DHRow(
            row.a, float(wrap_angle(row.alpha)), row.d, float(wrap_angle(row.theta - home))
        )
    return DHRow(row.a, float(wrap_angle(row.alpha)), row.d - home, float(wrap_angle(row.theta)))


def table_from_frames(
    poses: list[np.ndarray] | np.ndarray, joint_types: str, home: np.ndarray | None = None
) -> DHTable:
    """DH table from the world poses of frames 0..n at the recording pose ``home``."""
    n = len(joint_types)
    home_arr = np.zeros(n) if home is None else np.asarray(home, dtype=float)
    rows = tuple(
        joint_offset_row(
            row_between(poses[i], poses[i + 1]), as_joint_type(joint_types[i]), home_arr[i]
        )
        for i in range(n)
    )
    return DHTable(rows, joint_types, np.array(poses[0], dtype=float))


def row_difference(rows: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(k, 4) rows - reference, the angle columns wrapped to (-pi, pi] (m, rad).

    Both row layouts are (length, angle, length, angle): standard (a_i, alpha_i, d_i,
    theta_i) and modified (a_{i-1}, alpha_{i-1}, d_i, theta_i)."""
    diff = np.asarray(rows, dtype=float) - np.asarray(reference, dtype=float)
    diff[:, 1] = wrap_angle(diff[:, 1])
    diff[:, 3] = wrap_angle(diff[:, 3])
    return diff


def table_difference(table: DHTable, reference: DHTable) -> np.ndarray:
    """(n, 4) table - reference, angles wrapped (m, rad)."""
    return row_difference(table.as_array(), reference.as_array())


__all__ = [
    "DHRow",
    "DHTable",
    "joint_offset_row",
    "row_between",
    "row_difference",
    "table_difference",
    "table_from_frames",
    "wrap_angle",
]
