"""What the joint sliders do to the end effector: its pose, and how far the nominal is.

Computed with the identification's own forward kinematics
(:func:`identify.kinematics.end_pose`, the one definition), for the panel to show
beside the sliders: x, y, z of frame n and its roll, pitch, yaw (Z-Y-X: R =
Rz(yaw) Ry(pitch) Rx(roll), as Robotics Toolbox's teach() prints them), and the
distance between the identified and the nominal (or the URDF model's DH) end
points at the same joint values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dhscope.identify.forms.kinematics import end_pose, fk_deviation
from dhscope.identify.identification import Identification
from dhscope.identify.numbers import fmt_angle, fmt_length


@dataclass(frozen=True)
class EndEffectorReadout:
    """The end effector at some joint values."""

    position: np.ndarray
    """(3,) origin of frame n in the base frame (m)."""
    rpy: tuple[float, float, float]
    """Roll, pitch, yaw of frame n (rad, Z-Y-X)."""
    nominal_distance: float | None
    """Distance (m) from the nominal chain's end point at the same q; None without one."""
    nominal_kind: str
    """``nominal`` or ``URDF model``: what the distance is to."""

    def markdown(self) -> str:
        """Two lines for the panel (mm/m/km, deg)."""
        x, y, z = (fmt_length(float(v)) for v in self.position)
        r, p, w = (fmt_angle(v) for v in self.rpy)
        lines = [f"**End effector:** x {x}, y {y}, z {z}; roll {r}, pitch {p}, yaw {w}"]
        if self.nominal_distance is not None:
            lines.append(
                f"**Identified vs {self.nominal_kind}** at these joint values: "
                f"{fmt_length(self.nominal_distance)}"
            )
        return "\n\n".join(lines)


def rpy_of(rotation: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of a 3x3 rotation, R = Rz(yaw) Ry(pitch) Rx(roll)."""
    pitch = math.asin(max(-1.0, min(1.0, -float(rotation[2, 0]))))
    if abs(math.cos(pitch)) < 1e-9:  # gimbal lock: yaw and roll share one axis; put it in yaw
        return 0.0, pitch, math.atan2(-float(rotation[0, 1]), float(rotation[1, 1]))
    roll = math.atan2(float(rotation[2, 1]), float(rotation[2, 2]))
    yaw = math.atan2(float(rotation[1, 0]), float(rotation[0, 0]))
    return roll, pitch, yaw


def end_effector(
    ident: Identification, q: np.ndarray | None = None, *, nominal_kind: str = "nominal"
) -> EndEffectorReadout:
    """The identified chain's end effector at ``q`` (None: the recording pose).

    Args:
        ident: The identification (its table; its comparison's nominal, if any).
        q: Joint values (rad, m).
        nominal_kind: What the nominal is, for the text (``URDF model`` for a URDF source).
    """
    q_arr = np.asarray(ident.home if q is None else q, dtype=float).reshape(ident.table.n)
    pose = end_pose(ident.table, q_arr)
    distance = None
    if ident.comparison is not None:
        distance = float(fk_deviation(ident.table, ident.comparison.nominal, q_arr[None])[0])
    return EndEffectorReadout(pose[:3, 3].copy(), rpy_of(pose[:3, :3]), distance, nominal_kind)


__all__ = ["EndEffectorReadout", "end_effector", "rpy_of"]
