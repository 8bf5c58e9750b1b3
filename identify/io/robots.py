"""Robots: the bundled ones (the paper's six) and robot YAML files (also ``--nominal FILE``).

A robot file says what the identification needs besides the points (joint types,
initial positions, tracked-point offsets, the nominal DH table) and what a
simulation needs (joint limits, the recording protocol, a tracked point), with
where every number comes from. Bundled robots live in ``assets/robots/NAME.yaml``;
their names are :func:`bundled_robot_names`, and the paper's folder names are
accepted as aliases (``abb``, ``kuka``, ``cobra``, ``sawyer1``...).

YAML schema (:class:`_RobotFile`, checked by :func:`identify.schema.convert`; unknown
keys are an error, to catch typos)::

    name: ur3                      # default: the file's stem
    description: one line          # default: empty
    units: {length: m, angle: deg} # how the numbers below are written:
                                   #   length m|mm, angle deg|rad (default m, rad);
                                   #   bundled files use m + deg for readability
    joint_types: RRRRRR            # R (revolute) or P (prismatic), one per joint
    dh:                            # DH rows i = 1..n: [a, alpha, d, theta]
      - [0, -90, 0.1519, 0]        #   modified: [a_{i-1}, alpha_{i-1}, d_i, theta_i], and
                                   #   optionally row n+1, the fixed flange (Franka's table)
    convention: standard           # optional: standard (default) or modified DH rows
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
from typing import Annotated, Any, Literal

import msgspec
import numpy as np
import yaml
from msgspec import Meta

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHTable
from dhscope.identify.forms.modified import DHConvention, dh_table_in, standard_to_modified
from dhscope.identify.io.recording import as_joint_type
from dhscope.identify.io.schema import (
    MAX_ABS_ANGLE,
    MAX_ABS_LENGTH,
    MAX_JOINTS,
    Finite,
    JointTypes,
    Vector3,
    convert,
    dotted,
    line_of,
)
from dhscope.identify.io.yaml_safe import load_yaml_nodes

ROBOTS_DIR: Path = Path(__file__).resolve().parents[2] / "assets" / "robots"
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

BASE_ROTATION_TOLERANCE: float = 1e-3
"""A ``base`` rotation must be orthonormal to this (|R^T R - I|): values typed with
4-5 digits pass and are re-orthonormalised; anything else is not a rotation."""

MAX_ABS_BASE_ROTATION: float = 2.0
"""Largest entry of a ``base`` rotation as typed (a rotation's are at most 1)."""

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
_NAME_RE = re.compile(r"[A-Za-z0-9_.-]+")
_DH_COLUMNS = ("a", "alpha", "d", "theta")


# --------------------------------------------------------------------------- the file schema


class _Units(msgspec.Struct, forbid_unknown_fields=True):
    length: LengthUnit = "m"
    angle: AngleUnit = "rad"


class _JointEntry(msgspec.Struct, forbid_unknown_fields=True):
    name: str | int | None = None
    lower: Finite | None = None
    upper: Finite | None = None
    home: Finite | None = None
    start: Finite | None = None
    end: Finite | None = None


_Row4 = tuple[Finite, Finite, Finite, Finite]
_DHRow = Annotated[_Row4, Meta(extra={"help": "[a, alpha, d, theta]"})]


class _RobotFile(msgspec.Struct, forbid_unknown_fields=True):
    """A robot YAML file as written (file units); see the module docstring."""

    joint_types: Annotated[JointTypes, Meta(extra={"help": "R or P per joint, e.g. RRRRRR"})]
    dh: Annotated[
        list[_DHRow],
        Meta(max_length=MAX_JOINTS, extra={"help": "one [a, alpha, d, theta] row per joint"}),
    ]
    name: str | None = None
    description: str | None = None
    units: _Units | None = None
    convention: DHConvention = "standard"
    base: tuple[_Row4, _Row4, _Row4, _Row4] | None = None
    joints: Annotated[list[_JointEntry], Meta(max_length=MAX_JOINTS)] | None = None
    tracked_offsets: dict[int, Vector3] | None = None
    tracked_point: Vector3 | None = None
    urdf: Annotated[str, Meta(max_length=4096)] | None = None
    sources: str | None = None


def _field_name(path: tuple[str | int, ...]) -> str:
    """How a robot file's field is called in messages: ``dh row 2: alpha``, ``joint 1: home``."""
    match path:
        case ("dh", int(i)):
            return f"dh row {i + 1}"
        case ("dh", int(i), int(k)):
            return f"dh row {i + 1}: {_DH_COLUMNS[k]}"
        case ("joints", int(i)):
            return f"joint {i + 1}"
        case ("joints", int(i), str(key), *_):
            return f"joint {i + 1}: {key}"
        case ("base", int(i), int(k)):
            return f"base[{i}][{k}]"
        case ("tracked_point", *_):
            return "tracked_point"
        case ("tracked_offsets", joint, *_):
            return f"tracked_offsets[{joint}]"
    return dotted(path)


# --------------------------------------------------------------------------- the model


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
    """The nominal DH table (SI), with its base transform."""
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
    """How the file wrote its rows (its ``convention``): ``standard`` or ``modified``
    (Craig) DH. :attr:`dh` is always the standard table of the same chain (converted
    exactly by ``identify.modified``), and a modified nominal is compared in modified DH."""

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


# --------------------------------------------------------------------------- reading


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
    spec = convert(doc, _RobotFile, source, root=root, name=_field_name, subject="a robot file")
    return _Builder(source, root, spec).robot(folder, path)


class _Builder:
    """The rules between fields of a checked file, and its conversion to SI."""

    def __init__(self, source: str, root: yaml.Node | None, spec: _RobotFile):
        self.source, self.root, self.spec = source, root, spec
        units = spec.units or _Units()
        self.length, self.angle = _LENGTH_SCALE[units.length], _ANGLE_SCALE[units.angle]

    def fail(self, problem: str, *path: str | int) -> InputError:
        sep = "" if problem.startswith(":") else " "
        return InputError(
            f"{_field_name(path)}{sep}{problem}", self.source, line_of(self.root, path)
        )

    def si(self, value: float, scale: float, bound: float, *path: str | int) -> float:
        """``value`` in SI, refused beyond ``bound`` (SI) as typed."""
        out = value * scale
        if not abs(out) <= bound:
            raise self.fail(f"= {value!r} is out of range", *path)
        return out

    def robot(self, folder: Path | None, path: Path | None) -> RobotModel:
        spec = self.spec
        n = len(spec.joint_types)
        flange = spec.convention == "modified"  # may add row n+1, the fixed flange
        if len(spec.dh) != n and not (flange and len(spec.dh) == n + 1):
            extra = " (or one more: the flange)" if flange else ""
            raise self.fail(f"has {len(spec.dh)} rows for {n} joint types{extra}", "dh")
        rows = np.array(
            [
                [
                    self.si(v, self.length if k % 2 == 0 else self.angle, bound, "dh", i, k)
                    for k, (v, bound) in enumerate(zip(row, _DH_BOUNDS, strict=True))
                ]
                for i, row in enumerate(spec.dh)
            ]
        ).reshape(-1, 4)
        try:
            table = dh_table_in(spec.convention, rows, str(spec.joint_types), self.base())
        except ValueError as exc:
            raise self.fail(f": {exc}", "dh") from None
        default_name = path.stem if path is not None else "robot"
        offsets = {}
        for joint, vec in (spec.tracked_offsets or {}).items():
            if not 1 <= joint <= n:
                raise self.fail(f": {joint!r} is not a joint number 1..{n}", "tracked_offsets")
            offsets[joint] = self.vector(vec, "tracked_offsets", joint)
        return RobotModel(
            name=(spec.name or "").strip() or default_name,
            description=" ".join((spec.description or "").split()),
            dh=table,
            joints=self.joints(),
            tracked_offsets=offsets,
            tracked_point=None
            if spec.tracked_point is None
            else self.vector(spec.tracked_point, "tracked_point"),
            urdf=self.urdf(folder),
            sources=(spec.sources or "").strip(),
            path=path,
            dh_convention=spec.convention,
        )

    def vector(self, vec: tuple[float, ...], *path: str | int) -> np.ndarray:
        return np.array([self.si(v, self.length, MAX_ABS_LENGTH, *path) for v in vec])

    def base(self) -> np.ndarray:
        if self.spec.base is None:
            return np.eye(4)
        pose = np.array(
            [
                [
                    self.si(v, self.length, MAX_ABS_LENGTH, "base", i, k)
                    if k == 3 and i < 3
                    else self.si(v, 1.0, MAX_ABS_BASE_ROTATION, "base", i, k)
                    for k, v in enumerate(row)
                ]
                for i, row in enumerate(self.spec.base)
            ]
        )
        rot = pose[:3, :3]
        if (
            np.abs(pose[3] - [0, 0, 0, 1]).max() > 0
            or np.abs(rot.T @ rot - np.eye(3)).max() > BASE_ROTATION_TOLERANCE
            or np.linalg.det(rot) <= 0
        ):
            raise self.fail(
                "is not a rigid transform (rotation and translation, last row 0 0 0 1)", "base"
            )
        u, _, vt = np.linalg.svd(rot)
        pose[:3, :3] = u @ vt
        return pose

    def joints(self) -> tuple[RobotJoint, ...]:
        joint_types = str(self.spec.joint_types)
        entries = self.spec.joints
        if entries is None:
            entries = [_JointEntry() for _ in joint_types]
        if len(entries) != len(joint_types):
            raise self.fail(
                f"has {len(entries)} entries for {len(joint_types)} joint types", "joints"
            )
        out, names = [], set()
        for i, (entry, jt) in enumerate(zip(entries, joint_types, strict=True)):
            where = ("joints", i)
            name = f"j{i + 1}" if entry.name is None else str(entry.name).strip()
            if not name:
                raise self.fail("name must be text", *where)
            if name in names:
                raise self.fail(f"name {name!r} is used twice", *where)
            names.add(name)
            scale, bound = (
                (self.angle, MAX_ABS_ANGLE) if jt == "R" else (self.length, MAX_ABS_LENGTH)
            )
            values = {
                key: None
                if (v := getattr(entry, key)) is None
                else self.si(v, scale, bound, *where, key)
                for key in ("lower", "upper", "home", "start", "end")
            }
            try:
                out.append(_joint(name, as_joint_type(jt), **values))
            except ValueError as exc:
                raise self.fail(str(exc), *where) from None
        return tuple(out)

    def urdf(self, folder: Path | None) -> Path | None:
        value = self.spec.urdf
        if value is None:
            return None
        if not value.strip():
            raise self.fail("must be a relative path, not empty", "urdf")
        posix = value.replace("\\", "/")
        parts = PurePosixPath(posix).parts
        outside = f"{value!r} must be a path inside the robot file's folder"
        if (
            posix.startswith("/")
            or re.match(r"[A-Za-z]:", posix)
            or ".." in parts
            or "\x00" in posix
        ):
            raise self.fail(outside, "urdf")
        if folder is None:
            return None
        target = (folder / posix).resolve()
        if not target.is_relative_to(folder):
            raise self.fail(outside, "urdf")
        if not target.is_file():
            raise self.fail(f"{value!r} does not exist", "urdf")
        return target


_DH_BOUNDS = (MAX_ABS_LENGTH, MAX_ABS_ANGLE, MAX_ABS_LENGTH, MAX_ABS_ANGLE)
"""Bounds (SI) of a DH row's a, alpha, d, theta."""


def _joint(
    name: str,
    jt: Literal["R", "P"],
    lower: float | None = None,
    upper: float | None = None,
    home: float | None = None,
    start: float | None = None,
    end: float | None = None,
) -> RobotJoint:
    """A joint with the defaults of the module docstring; ValueError for limits or a sweep
    that cannot be."""
    lo_default, hi_default = DEFAULT_REVOLUTE_LIMITS if jt == "R" else DEFAULT_PRISMATIC_LIMITS
    lower = lo_default if lower is None else lower
    upper = hi_default if upper is None else upper
    if not lower < upper:
        raise ValueError("lower limit must be below the upper one")
    home = 0.0 if home is None else home
    half = 0.5 * DEFAULT_SWEEP_FRACTION * (upper - lower)
    start = max(lower, home - half) if start is None else start
    end = min(upper, home + half) if end is None else end
    if start == end:
        raise ValueError("start and end are the same: the joint would not move")
    return RobotJoint(name, jt, lower, upper, home, start, end)


def robot_to_yaml(robot: RobotModel, *, angle: AngleUnit = "deg") -> str:
    """The robot as a robot YAML document (lengths in m), e.g. to save an identified table."""
    scale = 180.0 / math.pi if angle == "deg" else 1.0
    arr = robot.dh.as_array()
    if robot.dh_convention == "modified":
        arr = standard_to_modified(robot.dh).with_flange()  # as the file wrote it

    def joint_value(v: float, jt: str) -> float:
        return float(v * scale) if jt == "R" else float(v)

    doc: dict[str, Any] = {
        "name": robot.name,
        "description": robot.description,
        "units": {"length": "m", "angle": angle},
        "joint_types": robot.joint_types,
        **({"convention": robot.dh_convention} if robot.dh_convention != "standard" else {}),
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
        joints = tuple(
            _joint(f"j{i}", as_joint_type(jt)) for i, jt in enumerate(table.joint_types, start=1)
        )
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
    "MAX_ABS_ANGLE",
    "MAX_ABS_LENGTH",
    "MAX_JOINTS",
    "MAX_ROBOT_BYTES",
    "ROBOTS_DIR",
    "DHConvention",
    "RobotJoint",
    "RobotModel",
    "bundled_robot_names",
    "dh_robot",
    "load_robot",
    "parse_robot",
    "read_robot_file",
    "robot_to_yaml",
]
