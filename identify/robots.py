"""Robots: the bundled ones (the paper's six) and robot YAML files (also ``--nominal FILE``).

A robot file says what the identification needs besides the points (joint types,
initial positions, tracked-point offsets, the nominal DH table) and what a
simulation needs (joint limits, the recording protocol, a tracked point), with
where every number comes from. Bundled robots live in ``assets/robots/NAME.yaml``;
their names are :func:`bundled_robot_names`, and the paper's folder names are
accepted as aliases (``abb``, ``kuka``, ``cobra``, ``sawyer1``...).

YAML schema (``yaml.safe_load``; unknown keys are an error, to catch typos)::

    name: ur3                      # default: the file's stem
    description: one line          # default: empty
    units: {length: m, angle: deg} # how the numbers below are written:
                                   #   length m|mm, angle deg|rad (default m, rad);
                                   #   bundled files use m + deg for readability
    joint_types: RRRRRR            # R (revolute) or P (prismatic), one per joint
    convention: standard           # optional: standard (default) or modified (Craig)
    dh:                            # standard DH rows i = 1..n: [a, alpha, d, theta]
      - [0, -90, 0.1519, 0]        #   modified: [a_{i-1}, alpha_{i-1}, d_i, theta_i], and
                                   #   optionally row n+1, the fixed flange (Franka's table)
    base: [[1,0,0,0], [0,1,0,0], [0,0,1,0], [0,0,0,1]]   # optional: pose of frame 0
    joints:                        # optional, one per joint, every key optional
      - {name: j1, lower: -360, upper: 360, home: 0, start: -90, end: 90}
    tracked_offsets: {3: [0.1, 0, 0]}  # optional: joint (1-based) -> offset of the
                                   #   tracked point from that joint's axis, base frame
    tracked_point: [0.1, 0, 0]     # optional: point tracked in frame n (for simulate)
    urdf: urdf/ur3/urdf/ur3_robot.urdf  # optional: relative to the yaml, inside its folder
    sources: |                     # optional text: where each number comes from
      ...

Joint values (``lower upper home start end``) are angles for R joints and lengths
for P joints, in the file's units; every length (``dh`` a and d, ``base``
translation, offsets, tracked point) is in ``units.length``. Everything is SI once
read (m, rad). Defaults for a missing ``joints`` entry: name ``jI``, limits one turn
(R) or :data:`DEFAULT_PRISMATIC_LIMITS` (P), home 0, and a sweep over the middle
third of the range around home (the paper found a third of the range enough).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any, Literal

import numpy as np
import yaml

from dhscope.identify.dh import DHTable
from dhscope.identify.errors import InputError
from dhscope.identify.modified import (
    DH_CONVENTIONS,
    DHConvention,
    dh_table_in,
    standard_to_modified,
)
from dhscope.identify.yaml_safe import load_yaml_nodes

ROBOTS_DIR: Path = Path(__file__).resolve().parents[1] / "assets" / "robots"
"""Where the bundled robot files are."""

ALIASES: dict[str, str] = {
    "abb": "irb140",
    "irb140": "irb140",
    "kuka": "iiwa7",
    "iiwa": "iiwa7",
    "cobra": "cobra650",
    "sawyer1": "sawyer",
}
"""Other names of bundled robots (the paper's data folder names among them)."""

MAX_ROBOT_BYTES: int = 1 * 2**20
"""Largest robot file read (bytes); a real one is 2-4 kB."""

MAX_JOINTS: int = 64
"""Most joints in a robot file (serial arms have fewer than 10)."""

MAX_ABS_LENGTH: float = 1e3
"""Largest accepted length (m): no arm is a kilometre long; this keeps absurd or
hostile numbers (1e308) out of the arithmetic."""

MAX_ABS_ANGLE: float = 200 * math.pi
"""Largest accepted angle (rad): 100 turns, beyond any multi-turn joint's limit."""

BASE_ROTATION_TOLERANCE: float = 1e-3
"""A ``base`` rotation must be orthonormal to this (|R^T R - I|): values typed with
4-5 digits pass and are re-orthonormalised; anything else is not a rotation."""

DEFAULT_REVOLUTE_LIMITS: tuple[float, float] = (-math.pi, math.pi)
"""Limits (rad) of a revolute joint the file gives none for: one turn."""

DEFAULT_PRISMATIC_LIMITS: tuple[float, float] = (-0.1, 0.1)
"""Limits (m) of a prismatic joint the file gives none for."""

DEFAULT_SWEEP_FRACTION: float = 1.0 / 3.0
"""Without a protocol, a joint sweeps this fraction of its range around home (paper IV:
about a third of the range gives parameters as good as the full range)."""

LengthUnit = Literal["m", "mm"]
AngleUnit = Literal["deg", "rad"]
_LENGTH_SCALE: dict[str, float] = {"m": 1.0, "mm": 1e-3}
_ANGLE_SCALE: dict[str, float] = {"rad": 1.0, "deg": math.pi / 180.0}
_TOP_KEYS = (
    "name",
    "description",
    "units",
    "joint_types",
    "dh",
    "convention",
    "base",
    "joints",
    "tracked_offsets",
    "tracked_point",
    "urdf",
    "sources",
)
_JOINT_KEYS = ("name", "lower", "upper", "home", "start", "end")
_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")
_NUMBER_RE = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


@dataclass(frozen=True)
class RobotJoint:
    """One joint of a robot: its limits and the recording protocol (SI: rad or m)."""

    name: str
    """Joint name (the URDF's, where the robot has one)."""
    type: Literal["R", "P"]
    """R (revolute) or P (prismatic)."""
    lower: float
    """Lower limit, in the nominal table's joint values (rad or m)."""
    upper: float
    """Upper limit (rad or m)."""
    home: float
    """Initial position: held while the other joints move (rad or m)."""
    start: float
    """Where this joint's recorded sweep starts (rad or m)."""
    end: float
    """Where this joint's recorded sweep ends (rad or m); positive motion if end > start."""


@dataclass(frozen=True)
class RobotModel:
    """A robot: nominal DH, joints, protocol, tracked point, URDF and sources."""

    name: str
    """Short name (``ur3``)."""
    description: str
    """One line saying what the robot is."""
    dh: DHTable
    """The nominal standard DH table (SI), with its base transform."""
    joints: tuple[RobotJoint, ...]
    """Joints 1..n: limits and protocol."""
    tracked_offsets: dict[int, np.ndarray]
    """Joint (1-based) -> offset (m, base frame) of the tracked point from that
    joint's axis in the recordings, subtracted before fitting (COBRA joint 3)."""
    tracked_point: np.ndarray | None
    """Point tracked in DH frame n of the nominal (m), for simulations; None: choose one."""
    urdf: Path | None
    """The robot's URDF (absolute path), for the viewer and simulations."""
    sources: str
    """Where each number comes from."""
    path: Path | None = field(default=None, compare=False)
    """The YAML file this was read from."""
    dh_convention: DHConvention = "standard"
    """How the file wrote ``dh``; ``dh`` itself is always the standard table (exactly
    converted, ``identify.modified``), and a modified nominal is compared in modified DH."""

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.dh.n

    @property
    def joint_types(self) -> str:
        """R/P per joint, e.g. ``RRPR``."""
        return self.dh.joint_types

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in order."""
        return tuple(j.name for j in self.joints)

    @property
    def home(self) -> np.ndarray:
        """Initial positions (rad, m)."""
        return np.array([j.home for j in self.joints])

    @property
    def start(self) -> np.ndarray:
        """Sweep starts (rad, m)."""
        return np.array([j.start for j in self.joints])

    @property
    def end(self) -> np.ndarray:
        """Sweep ends (rad, m)."""
        return np.array([j.end for j in self.joints])

    @property
    def limits(self) -> np.ndarray:
        """(n, 2) lower and upper limits (rad, m)."""
        return np.array([[j.lower, j.upper] for j in self.joints]).reshape(-1, 2)


def bundled_robot_names() -> list[str]:
    """Names of the bundled robots, sorted."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.yaml"))


def load_robot(name_or_path: str | Path) -> RobotModel:
    """A bundled robot by name (or alias), or a robot YAML file.

    Raises:
        InputError: an unknown name, or a file that is missing, too large, not
            YAML, or malformed (one line naming the file, the line and the problem).
    """
    text = str(name_or_path)
    key = text.strip().lower()
    looks_like_file = isinstance(name_or_path, Path) or "/" in text or "\\" in text
    if not looks_like_file and not key.endswith((".yaml", ".yml")):
        bundled = ALIASES.get(key, key)
        if _NAME_RE.fullmatch(bundled) and (ROBOTS_DIR / f"{bundled}.yaml").is_file():
            return read_robot_file(ROBOTS_DIR / f"{bundled}.yaml")
        if not Path(text).is_file():
            names = ", ".join(bundled_robot_names())
            raise InputError(
                f"unknown robot {text!r}: bundled robots are {names}; or give a robot YAML file",
                "--robot",
            )
    return read_robot_file(Path(text))


def read_robot_file(path: Path) -> RobotModel:
    """Read and validate one robot YAML file (schema: module docstring)."""
    source = str(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise InputError("does not exist", source) from None
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", source) from None
    if not path.is_file():
        raise InputError("not a regular file", source)
    if info.st_size > MAX_ROBOT_BYTES:
        raise InputError(f"{info.st_size:,} bytes is over the limit of {MAX_ROBOT_BYTES:,}", source)
    try:
        data = path.read_bytes()[: MAX_ROBOT_BYTES + 1]
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source) from None
    return parse_robot(data, source, folder=path.resolve().parent, path=path)


def parse_robot(
    data: bytes | str, source: str, *, folder: Path | None = None, path: Path | None = None
) -> RobotModel:
    """Validate robot YAML content (``folder``: where a relative ``urdf`` is looked up)."""
    if len(data) > MAX_ROBOT_BYTES:
        raise InputError(f"{len(data):,} bytes is over the limit of {MAX_ROBOT_BYTES:,}", source)
    if isinstance(data, bytes):
        try:
            data = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(f"not UTF-8 text (offset {exc.start})", source) from None
    doc, root = load_yaml_nodes(data.removeprefix("\ufeff"), source)
    return _Parser(source, root, folder).robot(doc, path)


def _kind(value: Any) -> str:
    return {dict: "a mapping", list: "a list", str: "text", type(None): "empty"}.get(
        type(value), type(value).__name__
    )


class _Parser:
    """Validation of one document, with line numbers from the YAML node tree."""

    def __init__(self, source: str, root: yaml.Node | None, folder: Path | None):
        self.source, self.root, self.folder = source, root, folder
        self.length, self.angle = 1.0, 1.0

    def fail(self, problem: str, *path: str | int) -> InputError:
        return InputError(problem, self.source, self.line(*path))

    def line(self, *path: str | int) -> int | None:
        node = self.root
        if node is None:
            return None
        for key in path:
            child = None
            if isinstance(node, yaml.MappingNode):
                child = next(
                    (
                        v
                        for k, v in node.value
                        if isinstance(k, yaml.ScalarNode) and k.value == str(key)
                    ),
                    None,
                )
            elif isinstance(node, yaml.SequenceNode) and isinstance(key, int):
                child = node.value[key] if 0 <= key < len(node.value) else None
            if child is None:
                break
            node = child
        return node.start_mark.line + 1

    def number(self, value: Any, what: str, *path: str | int, scale: float, bound: float) -> float:
        if isinstance(value, str) and _NUMBER_RE.fullmatch(value.strip()):
            value = float(value)  # YAML 1.1 reads 1e-3 (no dot) as text: accept it
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(f"{what} must be a number, not {_kind(value)}", *path)
        out = float(value)
        if not math.isfinite(out):
            raise self.fail(f"{what} must be finite, not {out}", *path)
        out *= scale
        if abs(out) > bound:
            raise self.fail(f"{what} = {value} is out of range", *path)
        return out

    def length_value(self, value: Any, what: str, *path: str | int) -> float:
        return self.number(value, what, *path, scale=self.length, bound=MAX_ABS_LENGTH)

    def angle_value(self, value: Any, what: str, *path: str | int) -> float:
        return self.number(value, what, *path, scale=self.angle, bound=MAX_ABS_ANGLE)

    def vector3(self, value: Any, what: str, *path: str | int) -> np.ndarray:
        if not isinstance(value, list) or len(value) != 3:
            raise self.fail(f"{what} must be [x, y, z], not {_kind(value)}", *path)
        return np.array([self.length_value(v, what, *path) for v in value])

    def text(self, doc: dict[str, Any], key: str, default: str) -> str:
        value = doc.get(key, default)
        if value is None:
            return default
        if not isinstance(value, str):
            raise self.fail(f"{key} must be text, not {_kind(value)}", key)
        return value

    def robot(self, doc: Any, path: Path | None) -> RobotModel:
        if not isinstance(doc, dict):
            raise self.fail(
                f"a robot file must be a mapping (name, joint_types, dh...), not {_kind(doc)}"
            )
        unknown = [str(k) for k in doc if k not in _TOP_KEYS]
        if unknown:
            raise self.fail(
                f"unknown key {unknown[0]!r} (known: {', '.join(_TOP_KEYS)})", unknown[0]
            )
        self.units(doc.get("units"))
        default_name = path.stem if path is not None else "robot"
        name = self.text(doc, "name", default_name).strip() or default_name
        joint_types = self.joint_types(doc.get("joint_types"))
        convention = self.convention(doc.get("convention"))
        rows = self.dh(doc.get("dh"), len(joint_types), flange=convention == "modified")
        try:
            table = dh_table_in(convention, rows, joint_types, self.base(doc.get("base")))
        except ValueError as exc:
            raise self.fail(str(exc), "dh") from None
        joints = self.joints(doc.get("joints"), joint_types)
        return RobotModel(
            name=name,
            description=" ".join(self.text(doc, "description", "").split()),
            dh=table,
            joints=joints,
            tracked_offsets=self.offsets(doc.get("tracked_offsets"), len(joint_types)),
            tracked_point=(
                None
                if doc.get("tracked_point") is None
                else self.vector3(doc["tracked_point"], "tracked_point", "tracked_point")
            ),
            urdf=self.urdf(doc.get("urdf")),
            sources=self.text(doc, "sources", "").strip(),
            path=path,
            dh_convention=convention,
        )

    def convention(self, value: Any) -> DHConvention:
        if value is None:
            return "standard"
        if value not in DH_CONVENTIONS:
            raise self.fail(
                f"convention must be {' or '.join(DH_CONVENTIONS)}, not {value!r}", "convention"
            )
        return value

    def units(self, units: Any) -> None:
        if units is None:
            return
        if not isinstance(units, dict):
            raise self.fail(
                f"units must be a mapping like {{length: m, angle: deg}}, not {_kind(units)}",
                "units",
            )
        extra = [str(k) for k in units if k not in ("length", "angle")]
        if extra:
            raise self.fail(f"units: unknown key {extra[0]!r} (length, angle)", "units")
        length, angle = units.get("length", "m"), units.get("angle", "rad")
        if length not in _LENGTH_SCALE:
            raise self.fail(f"units.length must be m or mm, not {length!r}", "units", "length")
        if angle not in _ANGLE_SCALE:
            raise self.fail(f"units.angle must be deg or rad, not {angle!r}", "units", "angle")
        self.length, self.angle = _LENGTH_SCALE[length], _ANGLE_SCALE[angle]

    def joint_types(self, value: Any) -> str:
        if value is None:
            raise self.fail("missing joint_types (R or P per joint, e.g. RRRRRR)")
        if not isinstance(value, str):
            raise self.fail(
                f"joint_types must be text like RRPR, not {_kind(value)}", "joint_types"
            )
        jt = value.strip().upper()
        bad = sorted(set(jt) - {"R", "P"})
        if not jt or bad:
            shown = bad[0] if bad else "nothing"
            raise self.fail(
                f"joint_types: unknown joint type {shown!r} (R revolute, P prismatic)",
                "joint_types",
            )
        if len(jt) > MAX_JOINTS:
            raise self.fail(f"{len(jt)} joints: at most {MAX_JOINTS}", "joint_types")
        return jt

    def dh(self, rows: Any, n: int, *, flange: bool = False) -> np.ndarray:
        if rows is None:
            raise self.fail("missing dh: one [a, alpha, d, theta] row per joint")
        if not isinstance(rows, list):
            raise self.fail(
                f"dh must be a list of [a, alpha, d, theta] rows, not {_kind(rows)}", "dh"
            )
        if len(rows) != n and not (flange and len(rows) == n + 1):
            extra = " (or one more: the flange)" if flange else ""
            raise self.fail(f"dh has {len(rows)} rows for {n} joint types{extra}", "dh")
        out = np.empty((len(rows), 4))
        for i, row in enumerate(rows):
            if not isinstance(row, list) or len(row) != 4:
                count = len(row) if isinstance(row, list) else _kind(row)
                raise self.fail(
                    f"dh row {i + 1} must be [a, alpha, d, theta], not {count} values", "dh", i
                )
            a, alpha, d, theta = row
            out[i] = (
                self.length_value(a, f"dh row {i + 1}: a", "dh", i),
                self.angle_value(alpha, f"dh row {i + 1}: alpha", "dh", i),
                self.length_value(d, f"dh row {i + 1}: d", "dh", i),
                self.angle_value(theta, f"dh row {i + 1}: theta", "dh", i),
            )
        return out

    def base(self, value: Any) -> np.ndarray:
        if value is None:
            return np.eye(4)
        if (
            not isinstance(value, list)
            or len(value) != 4
            or not all(isinstance(r, list) and len(r) == 4 for r in value)
        ):
            raise self.fail("base must be a 4x4 matrix (4 rows of 4 numbers)", "base")
        pose = np.empty((4, 4))
        for i, row in enumerate(value):
            for k, v in enumerate(row):
                scale = self.length if (k == 3 and i < 3) else 1.0
                bound = MAX_ABS_LENGTH if (k == 3 and i < 3) else 2.0
                pose[i, k] = self.number(v, f"base[{i}][{k}]", "base", i, scale=scale, bound=bound)
        rot = pose[:3, :3]
        if (
            np.abs(pose[3] - [0, 0, 0, 1]).max() > 0
            or np.abs(rot.T @ rot - np.eye(3)).max() > BASE_ROTATION_TOLERANCE
            or np.linalg.det(rot) <= 0
        ):
            raise self.fail(
                "base is not a rigid transform (rotation and translation, last row 0 0 0 1)", "base"
            )
        u, _, vt = np.linalg.svd(rot)
        pose[:3, :3] = u @ vt
        return pose

    def joints(self, value: Any, joint_types: str) -> tuple[RobotJoint, ...]:
        n = len(joint_types)
        if value is None:
            value = [{} for _ in range(n)]
        if not isinstance(value, list):
            raise self.fail(f"joints must be a list, not {_kind(value)}", "joints")
        if len(value) != n:
            raise self.fail(f"joints has {len(value)} entries for {n} joint types", "joints")
        out, names = [], set()
        for i, entry in enumerate(value):
            where = ("joints", i)
            if not isinstance(entry, dict):
                raise self.fail(
                    f"joint {i + 1} must be a mapping like {{name: j{i + 1}, lower: ...}}", *where
                )
            extra = [str(k) for k in entry if k not in _JOINT_KEYS]
            if extra:
                raise self.fail(
                    f"joint {i + 1}: unknown key {extra[0]!r} ({', '.join(_JOINT_KEYS)})", *where
                )
            jt = joint_types[i]
            name = entry.get("name", f"j{i + 1}")
            if isinstance(name, bool) or not isinstance(name, str | int) or not str(name).strip():
                raise self.fail(f"joint {i + 1}: name must be text", *where)
            name = str(name).strip()
            if name in names:
                raise self.fail(f"joint {i + 1}: name {name!r} is used twice", *where)
            names.add(name)
            value_of = self.angle_value if jt == "R" else self.length_value
            values: dict[str, float | None] = {
                key: None
                if entry.get(key) is None
                else value_of(entry[key], f"joint {i + 1}: {key}", *where, key)
                for key in ("lower", "upper", "home", "start", "end")
            }
            lo_default, hi_default = (
                DEFAULT_REVOLUTE_LIMITS if jt == "R" else DEFAULT_PRISMATIC_LIMITS
            )
            lower = lo_default if values["lower"] is None else values["lower"]
            upper = hi_default if values["upper"] is None else values["upper"]
            if not lower < upper:
                raise self.fail(f"joint {i + 1}: lower limit must be below the upper one", *where)
            home = 0.0 if values["home"] is None else values["home"]
            half = 0.5 * DEFAULT_SWEEP_FRACTION * (upper - lower)
            start = max(lower, home - half) if values["start"] is None else values["start"]
            end = min(upper, home + half) if values["end"] is None else values["end"]
            if start == end:
                raise self.fail(
                    f"joint {i + 1}: start and end are the same: the joint would not move", *where
                )
            out.append(RobotJoint(name, jt, lower, upper, home, start, end))  # type: ignore[arg-type]
        return tuple(out)

    def offsets(self, value: Any, n: int) -> dict[int, np.ndarray]:
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self.fail(
                f"tracked_offsets must be a mapping like {{3: [0.1, 0, 0]}}, not {_kind(value)}",
                "tracked_offsets",
            )
        out = {}
        for key, vec in value.items():
            if isinstance(key, bool) or not isinstance(key, int) or not 1 <= key <= n:
                raise self.fail(
                    f"tracked_offsets: {key!r} is not a joint number 1..{n}", "tracked_offsets"
                )
            out[key] = self.vector3(vec, f"tracked_offsets[{key}]", "tracked_offsets", key)
        return out

    def urdf(self, value: Any) -> Path | None:
        if value is None:
            return None
        if not isinstance(value, str) or not value.strip():
            raise self.fail(f"urdf must be a relative path, not {_kind(value)}", "urdf")
        posix = value.replace("\\", "/")
        parts = PurePosixPath(posix).parts
        if (
            posix.startswith("/")
            or re.match(r"[A-Za-z]:", posix)
            or ".." in parts
            or "\x00" in posix
        ):
            raise self.fail(f"urdf {value!r} must be a path inside the robot file's folder", "urdf")
        if self.folder is None:
            return None
        target = (self.folder / posix).resolve()
        if not target.is_relative_to(self.folder):
            raise self.fail(f"urdf {value!r} must be a path inside the robot file's folder", "urdf")
        if not target.is_file():
            raise self.fail(f"urdf {value!r} does not exist", "urdf")
        return target


def robot_to_yaml(robot: RobotModel, *, angle: AngleUnit = "deg") -> str:
    """The robot as a robot YAML document (lengths in m), e.g. to save an identified table."""
    scale = 180.0 / math.pi if angle == "deg" else 1.0
    arr = robot.dh.as_array()

    def joint_value(v: float, jt: str) -> float:
        return float(v * scale) if jt == "R" else float(v)

    if robot.dh_convention == "modified":
        arr = standard_to_modified(robot.dh).with_flange()  # as the file wrote it
    doc: dict[str, Any] = {
        "name": robot.name,
        "description": robot.description,
        "units": {"length": "m", "angle": angle},
        "joint_types": robot.joint_types,
        **({"convention": "modified"} if robot.dh_convention == "modified" else {}),
        "dh": [[float(r[0]), float(r[1] * scale), float(r[2]), float(r[3] * scale)] for r in arr],
    }
    if not np.allclose(robot.dh.base, np.eye(4)):
        doc["base"] = [[float(v) for v in row] for row in robot.dh.base]
    doc["joints"] = [
        {
            "name": j.name,
            **{
                k: joint_value(getattr(j, k), j.type)
                for k in ("lower", "upper", "home", "start", "end")
            },
        }
        for j in robot.joints
    ]
    if robot.tracked_offsets:
        doc["tracked_offsets"] = {
            int(k): [float(x) for x in v] for k, v in robot.tracked_offsets.items()
        }
    if robot.tracked_point is not None:
        doc["tracked_point"] = [float(x) for x in robot.tracked_point]
    if robot.sources:
        doc["sources"] = robot.sources
    return yaml.safe_dump(doc, sort_keys=False)


def dh_robot(
    table: DHTable,
    *,
    name: str = "robot",
    joints: tuple[RobotJoint, ...] | None = None,
    description: str = "",
    tracked_point: np.ndarray | None = None,
    tracked_offsets: Mapping[int, np.ndarray] | None = None,
) -> RobotModel:
    """A robot from a bare DH table (joints default as in robot files)."""
    if joints is None:
        parser = _Parser(name, None, None)
        joints = parser.joints(None, table.joint_types)
    return RobotModel(
        name=name,
        description=description,
        dh=table,
        joints=joints,
        tracked_offsets=dict(tracked_offsets or {}),
        tracked_point=None if tracked_point is None else np.asarray(tracked_point, dtype=float),
        urdf=None,
        sources="",
    )


__all__ = [
    "ALIASES",
    "MAX_ROBOT_BYTES",
    "ROBOTS_DIR",
    "RobotJoint",
    "RobotModel",
    "bundled_robot_names",
    "dh_robot",
    "load_robot",
    "parse_robot",
    "read_robot_file",
    "robot_to_yaml",
]
