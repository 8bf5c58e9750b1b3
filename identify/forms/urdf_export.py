"""DH tables to URDF: a model that yourdfpy and viser load and draw, with the table's kinematics.

Layout of the exported URDF, for a table with n joints::

    base_link --(fixed: table.base)--> link0 --joint1--> link1 --joint2--> ... linkN
        --(fixed: row n)--> flange

``link0`` is DH frame 0. Joint i turns (R) or slides (P) about/along the z axis of
its parent's frame, so link i's frame is DH frame i-1 moved by q_i: its z is joint
i's axis. The constant part of DH row i, Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i),
is the origin of joint i+1 (of the fixed ``flange`` joint for i = n), so that at
every q the URDF's link i+1 at q_{i+1} = 0 is DH frame i, and ``flange`` is
frame n. The URDF's joint values are the table's (rad, m).

Each link carries simple visible geometry in its own frame: a cylinder (R) or a box
(P) on its joint axis, a cylinder along d (from the axis along z) and one along a
(along the common normal x_i); ``link0`` a base disc, ``flange`` a small disc. Sizes
scale with the robot's reach. Limits: as given, else one turn for revolute joints
and :data:`DEFAULT_PRISMATIC_LIMITS` for prismatic ones (URDF requires limits).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.kinematics import dh_matrices

FLANGE_LINK: str = "flange"
"""Name of the exported end link: DH frame n."""

BASE_LINK: str = "base_link"
"""Name of the exported root link (the world the table's ``base`` is given in)."""

DEFAULT_REVOLUTE_LIMITS: tuple[float, float] = (-math.pi, math.pi)
"""Limits (rad) of a revolute joint when none are given: one turn."""

DEFAULT_PRISMATIC_LIMITS: tuple[float, float] = (-0.5, 0.5)
"""Limits (m) of a prismatic joint when none are given: wide enough for any arm's axis."""

PLACEHOLDER_EFFORT: float = 100.0
"""URDF requires ``effort`` and ``velocity`` on limits; a DH table has no dynamics,
so these are placeholders (non-zero, so that tools do not take the joint as locked)."""

PLACEHOLDER_VELOCITY: float = 1.0
"""See :data:`PLACEHOLDER_EFFORT` (rad/s or m/s)."""

LINK_RADIUS_PER_REACH: float = 0.035
"""Link cylinder radius as a fraction of the reach (sum of |a| + |d|): a UR3-sized
arm (0.87 m) gets 3 cm, close to its real tube."""

LINK_RADIUS_RANGE: tuple[float, float] = (0.006, 0.05)
"""Smallest and largest link radius (m), so tiny or huge tables stay drawable."""

JOINT_RADIUS_FACTOR: float = 1.35
"""Joint cylinder radius over link radius: joints read as joints."""

JOINT_LENGTH_FACTOR: float = 3.0
"""Joint cylinder length over link radius."""

MIN_SEGMENT: float = 1e-6
"""Segments (a, d) shorter than this (m) are not drawn: zero-length cylinders."""

GIMBAL_TOLERANCE: float = 1e-9
"""|cos(pitch)| below this is taken as pitch = +-90 deg when converting to rpy."""

COLORS: dict[str, tuple[float, float, float, float]] = {
    "dh_link": (0.62, 0.64, 0.68, 1.0),
    "dh_joint": (0.95, 0.55, 0.15, 1.0),
    "dh_base": (0.25, 0.27, 0.30, 1.0),
    "dh_flange": (0.20, 0.45, 0.85, 1.0),
}
"""Materials of the exported geometry (RGBA)."""


def _number(value: float) -> str:
    """Shortest text that reads back as the same float (no ``-0``)."""
    value = float(value)
    return "0" if value == 0.0 else repr(value)


def _vector(values: Sequence[float] | np.ndarray) -> str:
    return " ".join(_number(v) for v in values)


def matrix_to_rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw of a rotation matrix: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r = np.asarray(rotation, dtype=float)
    pitch = math.atan2(-r[2, 0], math.hypot(r[0, 0], r[1, 0]))
    if math.cos(pitch) > GIMBAL_TOLERANCE:
        roll = math.atan2(r[2, 1], r[2, 2])
        yaw = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: yaw and roll turn about the same axis; put it all in roll
        yaw = 0.0
        roll = math.atan2(-r[1, 2], r[1, 1])
    return roll, pitch, yaw


def _origin(parent: ET.Element, pose: np.ndarray) -> None:
    ET.SubElement(
        parent,
        "origin",
        xyz=_vector(pose[:3, 3]),
        rpy=_vector(matrix_to_rpy(pose[:3, :3])),
    )


def _pose_along(start: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """Pose whose z runs from ``start`` to ``stop``, at their midpoint."""
    z = (stop - start) / np.linalg.norm(stop - start)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    out = np.eye(4)
    out[:3, 0], out[:3, 1], out[:3, 2] = x, np.cross(z, x), z
    out[:3, 3] = (start + stop) / 2
    return out


def _visual(
    link: ET.Element,
    pose: np.ndarray,
    material: str,
    *,
    cylinder: tuple[float, float] | None = None,
    box: Sequence[float] | None = None,
) -> None:
    visual = ET.SubElement(link, "visual")
    _origin(visual, pose)
    geometry = ET.SubElement(visual, "geometry")
    if cylinder is not None:
        ET.SubElement(
            geometry, "cylinder", radius=_number(cylinder[0]), length=_number(cylinder[1])
        )
    elif box is not None:
        ET.SubElement(geometry, "box", size=_vector(box))
    ET.SubElement(visual, "material", name=material)


def _segment(link: ET.Element, start: np.ndarray, stop: np.ndarray, radius: float) -> None:
    length = float(np.linalg.norm(stop - start))
    if length < MIN_SEGMENT:
        return
    _visual(link, _pose_along(start, stop), "dh_link", cylinder=(radius, length))


def _checked_limits(
    table: DHTable, limits: Sequence[tuple[float, float]] | None
) -> list[tuple[float, float]]:
    if limits is None:
        return [
            DEFAULT_REVOLUTE_LIMITS if t == "R" else DEFAULT_PRISMATIC_LIMITS
            for t in table.joint_types
        ]
    out = [(float(lo), float(hi)) for lo, hi in limits]
    if len(out) != table.n:
        raise InputError(f"{len(out)} joint limits for {table.n} joints", "limits")
    for i, (lo, hi) in enumerate(out, 1):
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise InputError(f"joint {i}: limits {lo}..{hi} are not an interval", "limits")
    return out


def dh_to_urdf(
    table: DHTable,
    *,
    name: str,
    limits: Sequence[tuple[float, float]] | None = None,
    joint_names: Sequence[str] | None = None,
) -> str:
    """A URDF with the table's kinematics and visible link geometry (layout: module docstring).

    Args:
        table: Any DH table (identified or nominal, revolute and prismatic joints).
        name: The robot's name.
        limits: (lower, upper) per joint (rad, m); default one turn / +-0.5 m.
        joint_names: URDF joint names (default ``joint1`` .. ``jointN``).

    Returns:
        The URDF document (UTF-8 text).

    Raises:
        InputError: limits or joint names that do not fit the table.
    """
    bounds = _checked_limits(table, limits)
    names = (
        [f"joint{i}" for i in range(1, table.n + 1)] if joint_names is None else list(joint_names)
    )
    if len(names) != table.n or len(set(names)) != len(names) or not all(names):
        raise InputError(f"need {table.n} distinct joint names, got {names}", "joint names")
    arr = table.as_array()
    reach = float(np.abs(arr[:, [0, 2]]).sum())
    radius = float(np.clip(LINK_RADIUS_PER_REACH * reach, *LINK_RADIUS_RANGE))
    joint_radius, joint_length = JOINT_RADIUS_FACTOR * radius, JOINT_LENGTH_FACTOR * radius

    robot = ET.Element("robot", name=name)
    for material, rgba in COLORS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=material), "color", rgba=_vector(rgba))

    ET.SubElement(robot, "link", name=BASE_LINK)
    link0 = ET.SubElement(robot, "link", name="link0")
    base_pose = np.eye(4)
    base_pose[2, 3] = -joint_length / 2
    _visual(link0, base_pose, "dh_base", cylinder=(2.0 * joint_radius, 0.3 * joint_length))
    base_joint = ET.SubElement(robot, "joint", name="base_joint", type="fixed")
    _origin(base_joint, np.asarray(table.base, dtype=float))
    ET.SubElement(base_joint, "parent", link=BASE_LINK)
    ET.SubElement(base_joint, "child", link="link0")

    constant = dh_matrices(arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3]).reshape(-1, 4, 4)
    for i in range(table.n):
        a, _, d, theta = arr[i]
        link = ET.SubElement(robot, "link", name=f"link{i + 1}")
        if table.joint_types[i] == "R":
            _visual(link, np.eye(4), "dh_joint", cylinder=(joint_radius, joint_length))
        else:
            side = 1.6 * joint_radius
            _visual(link, np.eye(4), "dh_joint", box=(side, side, joint_length))
        along_d = np.array([0.0, 0.0, d])
        _segment(link, np.zeros(3), along_d, radius)
        _segment(
            link, along_d, along_d + a * np.array([math.cos(theta), math.sin(theta), 0.0]), radius
        )

        joint = ET.SubElement(
            robot,
            "joint",
            name=names[i],
            type="revolute" if table.joint_types[i] == "R" else "prismatic",
        )
        _origin(joint, np.eye(4) if i == 0 else constant[i - 1])
        ET.SubElement(joint, "parent", link=f"link{i}")
        ET.SubElement(joint, "child", link=f"link{i + 1}")
        ET.SubElement(joint, "axis", xyz="0 0 1")
        lower, upper = bounds[i]
        ET.SubElement(
            joint,
            "limit",
            lower=_number(lower),
            upper=_number(upper),
            effort=_number(PLACEHOLDER_EFFORT),
            velocity=_number(PLACEHOLDER_VELOCITY),
        )

    flange = ET.SubElement(robot, "link", name=FLANGE_LINK)
    disc = np.eye(4)
    _visual(flange, disc, "dh_flange", cylinder=(joint_radius, 0.25 * radius))
    flange_joint = ET.SubElement(robot, "joint", name="flange_joint", type="fixed")
    _origin(flange_joint, constant[-1])
    ET.SubElement(flange_joint, "parent", link=f"link{table.n}")
    ET.SubElement(flange_joint, "child", link=FLANGE_LINK)

    ET.indent(robot, space="  ")
    header = (
        '<?xml version="1.0" encoding="utf-8"?>\n'
        f"<!-- generated by dhscope from a DH table ({table.joint_types}) -->\n"
    )
    return header + ET.tostring(robot, encoding="unicode") + "\n"


__all__ = [
    "BASE_LINK",
    "DEFAULT_PRISMATIC_LIMITS",
    "DEFAULT_REVOLUTE_LIMITS",
    "FLANGE_LINK",
    "dh_to_urdf",
    "matrix_to_rpy",
]
