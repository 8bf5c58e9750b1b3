"""The ``recording.yaml`` schema: what a recording folder says of its joints.

A ``recording.yaml`` lists the joints in order, each with its point file (relative
to the yaml's folder, never leaving it), its type and, optionally, its name, home,
start and end (rad or m); at the top, optionally, a tracked point and tracked-point
offsets (m), the URDF's end link, the source robot and the unit of the point files::

    joints:
      - {name: shoulder_pan_joint, type: R, home: 0.0, start: -1.57, end: 1.57, file: j1.csv}
    tracked_point: [0.1, 0.0, 0.0]
    tracked_offsets: {3: [0.1, 0, 0]}
    end_link: tool0
    source: ur3
    units: m          # m, mm or auto

A continuous take (one tracker file in which the joints were jogged in turn) names its
file once, at the top, and the joints without files; ``take_order`` says which joint
each sweep is, in time order (default: sweep k is joint k)::

    take: take.c3d
    take_order: [6, 5, 4, 3, 2, 1]
    joints:
      - {type: R, home: 0.0}
      ...

Unknown keys are kept as notes, not refused (simulators add their own). The files
themselves are read by :mod:`identify.readers`; this module only checks the text.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Annotated, Literal

import msgspec
import numpy as np
from msgspec import Meta

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.recording import JointMeta, JointType, LengthUnit
from dhscope.identify.io.schema import (
    MAX_JOINTS,
    Finite,
    JointLetter,
    Vector3,
    convert,
    dotted,
    kind,
    line_of,
)
from dhscope.identify.io.value_bounds import joint_value_problem, tracked_offset_problem
from dhscope.identify.io.yaml_safe import load_yaml_nodes

if TYPE_CHECKING:
    import yaml


class _Joint(msgspec.Struct):
    file: str | None = None
    type: JointLetter | None = None
    name: str | int | None = None
    home: Finite | None = None
    start: Finite | None = None
    end: Finite | None = None


class _RecordingFile(msgspec.Struct):
    joints: Annotated[
        list[
            Annotated[
                _Joint, Meta(extra={"help": "a mapping like {name: ..., type: R, file: j1.csv}"})
            ]
        ],
        Meta(max_length=MAX_JOINTS),
    ]
    tracked_point: Annotated[Vector3, Meta(extra={"help": "[x, y, z] in metres"})] | None = None
    tracked_offsets: dict[int, Vector3] | None = None
    end_link: str | None = None
    source: str | None = None
    units: Annotated[Literal["auto", "m", "mm"], Meta(extra={"help": "m or mm"})] | None = None
    take: str | None = None
    take_order: (
        Annotated[list[int], Meta(extra={"help": "joint numbers, e.g. [6, 5, 4, 3, 2, 1]"})] | None
    ) = None


@dataclass(frozen=True)
class FileEntry:
    """One joint's point file, as the yaml names it."""

    joint: int
    """Joint number (1-based)."""
    file: str
    """The path as written (relative to the yaml's folder)."""
    line: int | None
    """Where the yaml says it."""


@dataclass
class YamlSpec:
    """A checked ``recording.yaml`` (SI)."""

    meta: list[JointMeta]
    """Per joint: name, type, home, start, end, file."""
    files: list[FileEntry]
    """Per joint: the point file to read."""
    tracked_point: np.ndarray | None = None
    """Tracked point (m), if given."""
    tracked_offsets: dict[int, np.ndarray] = field(default_factory=dict)
    """Joint (1-based) -> tracked-point offset (m, base frame)."""
    end_link: str | None = None
    """The URDF link the point is on."""
    robot: str | None = None
    """The source robot (``source``)."""
    units: LengthUnit | None = None
    """Unit of the point files, if the yaml says (``auto``: None)."""
    notes: list[str] = field(default_factory=list)
    """Unknown keys ignored, homes taken as 0."""
    take: FileEntry | None = None
    """The continuous take's file (``take``), when the joints were recorded in one;
    :attr:`files` is then empty."""
    take_order: tuple[int, ...] | None = None
    """The joint of each sweep of the take, in time order (``take_order``)."""


def _field_name(path: tuple[str | int, ...]) -> str:
    match path:
        case ("joints", int(i), *rest):
            return f"joint {i + 1}" + (f": {rest[0]}" if rest else "")
        case ("tracked_point" | "tracked_offsets" as key, *_):
            return key
    return dotted(path)


def parse_recording_yaml(data: str, source: str) -> YamlSpec:
    """Check a ``recording.yaml``'s text (decoded) into a spec; files are not read here.

    Raises:
        RecordingError: one line naming the file, the line and the problem.
    """
    doc, root = load_yaml_nodes(data, source, RecordingError)
    if not isinstance(doc, dict):
        raise RecordingError(
            f"must be a mapping with a joints list, not {kind(doc)}", source, line_of(root, ())
        )
    spec = convert(doc, _RecordingFile, source, root=root, name=_field_name, error=RecordingError)
    if not spec.joints:
        raise RecordingError("joints is empty", source, line_of(root, ("joints",)))
    stem = Path(source).name
    notes = _unknown(doc, _RecordingFile, f"{stem}: ")
    out = YamlSpec(meta=[], files=[], notes=notes)
    for number, (joint, raw) in enumerate(zip(spec.joints, doc["joints"], strict=True), 1):
        where = ("joints", number - 1)
        label = f"joint {number} ({joint.name})" if joint.name is not None else f"joint {number}"
        file_line = line_of(root, (*where, "file"))
        if spec.take is not None:
            if joint.file is not None:
                raise RecordingError(
                    f"{label}: a file of its own beside the take ({spec.take}): give one "
                    "or the other",
                    source,
                    file_line,
                )
        elif not joint.file or not joint.file.strip():
            raise RecordingError(f"{label}: no file (the joint's point file)", source, file_line)
        else:
            _check_relative(joint.file, label, source, file_line)
        if joint.type is None:
            raise RecordingError(
                f"{label}: type must be R (revolute) or P (prismatic), not missing",
                source,
                line_of(root, where),
            )
        if joint.home is None:
            notes.append(f"{stem}: {label} has no home; taken as 0")
        elif problem := joint_value_problem(joint.home, joint.type.upper(), angle="rad"):
            raise RecordingError(
                f"{label}: home {problem}", source, line_of(root, (*where, "home"))
            )
        notes.extend(_unknown(raw, _Joint, f"{stem}: {label}: "))
        name = f"j{number}" if joint.name is None else str(joint.name)
        file = joint.file or ""
        letter: JointType = "P" if joint.type in ("P", "p") else "R"
        out.meta.append(JointMeta(name, letter, joint.home or 0.0, joint.start, joint.end, file))
        if spec.take is None:
            out.files.append(FileEntry(number, file, file_line))
    _take(spec, out, source, root)
    if spec.tracked_point is not None:
        out.tracked_point = np.array(spec.tracked_point, dtype=np.float64)
    for joint_no, vec in (spec.tracked_offsets or {}).items():
        if not 1 <= joint_no <= len(out.meta):
            raise RecordingError(
                f"tracked_offsets: {joint_no!r}: expected a joint 1..{len(out.meta)} "
                "and [x, y, z] in metres",
                source,
                line_of(root, ("tracked_offsets",)),
            )
        if problem := tracked_offset_problem(vec):
            raise RecordingError(
                f"tracked_offsets: joint {joint_no}: {problem}",
                source,
                line_of(root, ("tracked_offsets",)),
            )
        out.tracked_offsets[joint_no] = np.array(vec, dtype=np.float64)
    out.end_link, out.robot = spec.end_link, spec.source
    out.units = None if spec.units is None or spec.units == "auto" else spec.units
    return out


def _take(spec: _RecordingFile, out: YamlSpec, source: str, root: yaml.Node | None) -> None:
    """The take's file and order, checked (the order: the joints 1..n, each once)."""
    if spec.take_order is not None and spec.take is None:
        raise RecordingError(
            "take_order applies to a continuous take (a take: file at the top)",
            source,
            line_of(root, ("take_order",)),
        )
    if spec.take is None:
        return
    line = line_of(root, ("take",))
    if not spec.take.strip():
        raise RecordingError("take: no file (the take's point file)", source, line)
    _check_relative(spec.take, "take", source, line)
    out.take = FileEntry(0, spec.take, line)
    if spec.take_order is not None:
        n = len(out.meta)
        if sorted(spec.take_order) != list(range(1, n + 1)):
            shown = ",".join(str(j) for j in spec.take_order)
            raise RecordingError(
                f"take_order {shown} is not the joints 1..{n} each once (the joint each "
                "sweep belongs to, in time order)",
                source,
                line_of(root, ("take_order",)),
            )
        out.take_order = tuple(spec.take_order)


def _unknown(doc: dict[str, object], schema: type[msgspec.Struct], prefix: str) -> list[str]:
    """A note naming the keys of ``doc`` that ``schema`` does not read (none: no note)."""
    known = {f.encode_name for f in msgspec.structs.fields(schema)}
    unknown = [str(k) for k in doc if k not in known]
    return [f"{prefix}ignored unknown keys: {', '.join(unknown)}"] if unknown else []


def _check_relative(file: str, label: str, source: str, line: int | None) -> None:
    """Refuse a joint file that is absolute or climbs out of the yaml's folder (lexically)."""
    posix = file.replace("\\", "/")
    if "\x00" in file or posix.startswith("/") or (len(posix) > 1 and posix[1] == ":"):
        raise RecordingError(
            f"{label}: file {kind(file)} must be relative to the yaml's folder", source, line
        )
    depth = 0
    for part in PurePosixPath(posix).parts:
        depth += -1 if part == ".." else 0 if part in ("", ".") else 1
        if depth < 0:
            raise RecordingError(
                f"{label}: file {kind(file)} is outside the yaml's folder", source, line
            )


__all__ = ["FileEntry", "YamlSpec", "parse_recording_yaml"]
