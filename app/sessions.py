"""Viewer sessions as YAML files: what was identified, and how, to reopen it later.

This module owns the session file format (``sessions/README.md`` documents it for
people), saving a :class:`Session` atomically and loading one from a file or an
upload with every field checked by a declarative schema (``_SessionFile``:
msgspec types, converted by :func:`identify.schema.convert`). A session holds
inputs, not results: the identification is recomputed on load, so a session stays
valid when dhscope's numbers improve.

The file is for people as well as the program: angles are in degrees and lengths
in millimetres wherever a person reads or types them, and the unit is in the key's
name (``home_deg_mm``, ``angle_tolerance_deg``, ``noise_mm``); only embedded point
arrays stay in metres (``points_m``). Inside, a :class:`Session` is SI (m, rad).

Safety rules, because a session file may come from anyone (an e-mail, a repository,
a browser upload to a viewer that other people can reach):

* Only the safe loader of :mod:`identify.yaml_safe` reads it: no Python tags. Files
  over :data:`MAX_SESSION_BYTES` are refused before being read, and YAML aliases are
  refused (they are how a small file expands into a huge structure). A session file
  that is a symlink out of its own folder is not read, and a file that does not say
  ``dhscope_session`` is refused before any of it is quoted in a message.
* Every number the viewer's inputs bound is bounded the same way here (e.g.
  :data:`MAX_SIMULATION_SAMPLES`): a session cannot ask the server for more work than
  a person in the browser can.
* **Paths inside a session are relative to the session file's folder and must
  resolve (symlinks included) inside that folder.** Absolute paths, ``~`` and
  ``..`` that leave the folder are refused. Whoever loads a session named only
  that file, not the files it mentions, so a session cannot make dhscope read
  anything outside its own folder. A session that is not a file (an upload) has
  no folder and may not mention files at all: its recordings must be embedded.
* Names given to :func:`save_session` as a ``str`` are untrusted (typed into the
  viewer) and must be bare, portable file names: anything else is **refused** with
  a message saying what is allowed, never silently changed. A :class:`~pathlib.Path`
  is a destination chosen by the program's caller (a command-line argument) and
  is used as given.

Long because a session file is a public format: its schema, the validation of every
field (each a one-line error) and the atomic save and validated load are one contract,
kept in one place.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import stat
import tempfile
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Annotated, Any, Literal

import msgspec
import numpy as np
import yaml
from msgspec import Meta

from dhscope.app.session_dirs import user_sessions_dir
from dhscope.identify.errors import InputError
from dhscope.identify.geometry.conventions import (
    PRESETS,
    Conventions,
    DHConvention,
    Preset,
    choices,
    resolve_conventions,
)
from dhscope.identify.io.readers import MIN_DISTINCT_POINTS, UnitsOption
from dhscope.identify.io.recording import JointRecording, Recording
from dhscope.identify.io.robots import bundled_robot_names
from dhscope.identify.io.schema import (
    MAX_ABS_LENGTH,
    MAX_JOINTS,
    JointTypes,
    check_one_line,
    convert,
    kind,
    line_of,
    positive,
)
from dhscope.identify.io.yaml_safe import load_yaml_nodes

SESSION_FORMAT = 1
"""Version of the file format, written as ``dhscope_session: 1``; a file of another
version is refused with a message rather than misread."""

SESSIONS_DIR_DEFAULT = user_sessions_dir()
"""Where a session saved under a bare name goes: the per-user data folder
(:mod:`app.session_dirs`; ``dhscope serve --sessions-dir`` changes it)."""

MAX_SESSION_BYTES = 8 * 2**20
"""Largest session file (8 MiB), refused before it is read and never written. Embedded
points are text, ~60 bytes a point, so this holds ~140k points in all, hundreds of
times the paper's recordings (~370 a joint). ``yaml.safe_load`` is pure Python and
reads ~1.4 MB/s, so a full-size file takes ~6 s: bigger recordings belong in files
beside the session (``recording_files``), which are read at C speed."""

MAX_YAML_NODES = 100_000
"""Most YAML values (mappings, lists, scalars) in a session. A real one has a few
hundred (each recording's points are one text block); more means a file that is
not a session, and the count is checked before anything walks the document."""

MAX_YAML_DEPTH = 32
"""Deepest bracket nesting (``[`` / ``{``) accepted, checked at C speed before parsing.
A session nests five deep; PyYAML's parser is recursive and spends seconds on a file
of thousands of brackets before it fails."""

MAX_NAME_CHARS = 100
"""Longest session, robot, file or joint name. File systems allow 255 bytes; 100
characters leaves room for the ``.yaml`` suffix and multi-byte UTF-8."""

MAX_DESCRIPTION_CHARS = 10_000
"""Longest description: a few paragraphs, not a place for data."""

MAX_PATH_CHARS = 4096
"""Longest path in a session (PATH_MAX on Linux)."""

MIN_SIMULATION_SAMPLES = 10
"""Fewest simulated samples per joint, as the viewer's input allows (a circle or a
line needs 3 distinct points; 10 leave some over for noise)."""

MAX_SIMULATION_SAMPLES = 20_000
"""Most simulated samples per joint, as the viewer's input allows: a session may not
ask the server for more than a person can (a million took 26 s and 2.6 GB)."""

MAX_SIMULATION_NOISE = 0.01
"""Largest simulated tracker noise (m, 10 mm): beyond it no arc of a real arm can be
fitted, so a larger value is a mistake (often metres typed for millimetres)."""

MAX_SEED = 2**31 - 1
"""Largest random seed, as the viewer's input allows: 31 bits, which numpy's legacy
seeding takes and which is exactly representable everywhere YAML or JSON goes."""

MM_PER_M = 1000.0
"""Millimetres in a metre."""

HUMAN_VALUE_ULPS = 4
"""How far (in float steps) a value written in degrees or mm is nudged, at most, so
that it converts back to the very same SI float: one or two steps always suffice for
x * 180/pi and x * 1000; beyond that the value is written as is (1 ulp off)."""

SweepRanges = Literal["protocol", "limits"]
"""Simulated sweeps: the paper's protocol ranges, or each joint's limits."""

DEFAULT_SIMULATION_SAMPLES = 200
"""Samples per simulated joint: the paper's recordings have 240-370, and 200 keeps
six joints far below what software WebGL draws smoothly (the viewer's demo value)."""

DEFAULT_SIMULATION_NOISE = 0.05e-3
"""Simulated tracker noise (m): 0.05 mm, the level of the paper's simulated data."""

_ROBOT_NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
"""A bundled robot's name: a file stem of ``assets/robots`` (no separators)."""

_WINDOWS_RESERVED = frozenset(
    ["con", "prn", "aux", "nul"]
    + [f"com{i}" for i in range(1, 10)]
    + [f"lpt{i}" for i in range(10)]
)
"""Device names Windows will not create as files, whatever the extension."""

_NAME_PUNCTUATION = frozenset(" ._-")
"""Characters allowed in a session name besides letters and digits."""

_YAML_SUFFIXES = (".yaml", ".yml")

HEADER = (
    "# dhscope session (format: sessions/README.md). Open it with: dhscope serve <this file>\n"
    "# Units are in the key names: _deg degrees, _mm millimetres, points_m metres.\n"
    "# Paths are relative to this file's folder and must stay inside it.\n"
)
"""Comment lines at the top of every saved session."""


# --------------------------------------------------------------------------- the data


@dataclass(frozen=True, eq=False)
class EmbeddedRecording:
    """One joint's recorded points, stored in the session itself (e.g. from an upload)."""

    file_name: str
    """Name of the file the points came from: shown to people, never opened."""
    points: np.ndarray
    """(N, 3) float64 positions in metres, base frame, in recording order."""
    joint_name: str = ""
    """Joint name, when known."""

    # Defining __eq__ leaves the class unhashable (__hash__ None): a mutable array inside.
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EmbeddedRecording):
            return NotImplemented
        return (
            self.file_name == other.file_name
            and self.joint_name == other.joint_name
            and np.array_equal(self.points, other.points)
        )


@dataclass(frozen=True)
class SimulationSettings:
    """How recordings are simulated for a robot or URDF source (SI)."""

    samples: int = DEFAULT_SIMULATION_SAMPLES
    """Samples per joint."""
    noise: float = DEFAULT_SIMULATION_NOISE
    """Standard deviation of the tracker noise (m); ``noise_mm`` in the file."""
    seed: int = 0
    """Random seed, so that a session reopens with the same points."""
    ranges: SweepRanges = "protocol"
    """Sweep ranges: the paper's protocol, or each joint's limits."""


@dataclass(frozen=True)
class Session:
    """A viewer session: its inputs and choices, in SI. Build one, :func:`save_session` it.

    The sources combine as the viewer's do: a bundled ``robot`` or a URDF (``urdf_path``
    or embedded ``urdf_text``, not both, and not with a robot) gives the nominal and
    joint data and, without recordings, is simulated; recordings are files
    (``recording_paths``) or embedded points (``recordings``), not both. At least one
    source is needed.
    """

    robot: str | None = None
    """Bundled robot name (``assets/robots/NAME.yaml``)."""
    urdf_path: Path | None = None
    """URDF file (absolute in memory; relative to the session's folder in the file)."""
    urdf_text: str | None = None
    """URDF embedded in the session (e.g. uploaded in the browser)."""
    urdf_name: str = ""
    """File name of the embedded URDF, for display (never opened)."""
    recording_paths: tuple[Path, ...] = ()
    """Recording folder, ``recording.yaml`` or point files in joint order (absolute in
    memory; relative to the session's folder in the file)."""
    recordings: tuple[EmbeddedRecording, ...] = ()
    """Recordings embedded in the session, in joint order (points in metres)."""
    joint_types: str | None = None
    """R/P per joint; None: from the recording, robot or URDF."""
    home: tuple[float, ...] | None = None
    """Joint values during the recording (rad for R, m for P); None: from the source.
    ``home_deg_mm`` in the file (degrees for R, mm for P: needs ``joint_types``)."""
    tracked_offsets: tuple[tuple[int, tuple[float, float, float]], ...] | None = None
    """(1-based joint, offset in m, base frame) subtracted from that joint's points;
    None: the robot's own. ``tracked_offsets_mm`` in the file."""
    units: UnitsOption = "auto"
    """Length unit of the recording files (embedded points are always metres)."""
    nominal: str | None = None
    """Bundled robot whose DH table is the nominal, when not the session's ``robot``."""
    nominal_file: Path | None = None
    """Nominal DH YAML file (absolute in memory; relative in the file)."""
    preset: Preset = "recommended"
    """Conventions preset the ``overrides`` apply to."""
    overrides: tuple[tuple[str, object], ...] = ()
    """(Conventions field, SI value) the user set differently from the preset."""
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    """Settings of simulated recordings (robot and URDF sources without recordings)."""
    name: str = ""
    """Session name, for display (defaults to the file's stem on load)."""
    description: str = ""
    """Free text: what the session shows."""
    dh_convention: DHConvention = "standard"
    """How the viewer writes the DH table (its Standard / Modified switch): the table,
    the nominal comparison, the downloads and the stepper follow it. A choice of
    presentation: the identification is the same either way. Sessions saved before
    the switch was stored have no ``dh_convention`` and open as standard."""

    def __post_init__(self) -> None:
        # Canonical forms, so that equal sessions compare equal however they were built.
        set_ = object.__setattr__
        set_(self, "recording_paths", tuple(Path(p) for p in self.recording_paths))
        set_(self, "recordings", tuple(self.recordings))
        if self.home is not None:
            set_(self, "home", tuple(float(v) for v in self.home))
        if self.tracked_offsets is not None:
            offsets = ((int(j), tuple(float(v) for v in off)) for j, off in self.tracked_offsets)
            set_(self, "tracked_offsets", tuple(sorted(offsets)))
        # Overrides in field order, without those equal to the preset's own value (a
        # reloaded file cannot tell them apart from the preset). Unknown names and
        # presets stay for session_conventions / saving to refuse.
        order = {f.name: k for k, f in enumerate(fields(Conventions))}
        overrides = sorted(self.overrides, key=lambda kv: order.get(kv[0], len(order)))
        if self.preset in PRESETS:
            base = resolve_conventions(self.preset, has_nominal=self.has_nominal)
            overrides = [(k, v) for k, v in overrides if k not in order or getattr(base, k) != v]
        set_(self, "overrides", tuple(overrides))

    @property
    def has_recordings(self) -> bool:
        """Measured recordings are given (else the robot or URDF is simulated)."""
        return bool(self.recording_paths or self.recordings)

    @property
    def has_urdf(self) -> bool:
        """A URDF is given (path or embedded)."""
        return self.urdf_path is not None or self.urdf_text is not None

    @property
    def has_nominal(self) -> bool:
        """A nominal table is known: a robot, a URDF (its model DH) or a nominal."""
        return bool(self.robot or self.has_urdf or self.nominal or self.nominal_file)


# --------------------------------------------------------------------------- public API


def session_conventions(session: Session) -> Conventions:
    """The conventions a session identifies with, by the one definition.

    ``resolve_conventions(session.preset, has_nominal=session.has_nominal,
    **overrides)``: with the ``recommended`` preset and a nominal (a robot, a URDF or
    a nominal file), the free choices follow the nominal, as on the command line.

    Raises:
        InputError: an override that is not a convention or is outside its values.
    """
    try:
        return resolve_conventions(
            session.preset, has_nominal=session.has_nominal, **dict(session.overrides)
        )
    except ValueError as exc:
        raise InputError(str(exc), session.name or "session") from None


def embed_recording(recording: Recording) -> tuple[EmbeddedRecording, ...]:
    """A recording's points as embedded recordings (e.g. to save uploaded files).

    File names are reduced to their last part and cleaned so that they are valid
    session names; the points are the recording's, in metres.
    """
    out = []
    for i, joint in enumerate(recording.joints, start=1):
        base = PurePosixPath(joint.source.replace("\\", "/")).name
        file_name = _clean_line(base)[:MAX_NAME_CHARS]
        if file_name in ("", ".", ".."):
            file_name = f"j{i}"
        out.append(
            EmbeddedRecording(
                file_name=file_name,
                points=np.array(joint.points, dtype=float),
                joint_name=_clean_line(joint.name)[:MAX_NAME_CHARS],
            )
        )
    return tuple(out)


def session_recording(session: Session) -> Recording | None:
    """The session's recording, or None for a simulated (robot or URDF) session.

    Embedded points are used as they are (metres); files are read with
    :func:`identify.readers.read_recording` and the session's ``units``.

    Raises:
        InputError: a recording file that cannot be read.
    """
    if session.recordings:
        joints = tuple(
            JointRecording(np.array(r.points, dtype=float), r.file_name, r.joint_name)
            for r in session.recordings
        )
        return Recording(joints, unit="m", unit_note="embedded in the session (metres)")
    if session.recording_paths:
        from dhscope.identify.io.readers import read_recording

        return read_recording(list(session.recording_paths), units=session.units)
    return None


def save_session(
    session: Session, name_or_path: str | Path, *, sessions_dir: Path = SESSIONS_DIR_DEFAULT
) -> Path:
    """Write a session as YAML, atomically; return where.

    Args:
        session: The session (its paths may be relative to the working directory).
        name_or_path: A ``str`` is a bare session name (untrusted: typed in the
            viewer), saved as ``sessions_dir/NAME.yaml``; a ``.yaml``/``.yml`` suffix
            is optional. A name with a path separator, ``..``, a leading dot, a
            control or reserved character, or a reserved device name is refused.
            A :class:`~pathlib.Path` is a file path chosen by the caller, used as is
            (its folder must exist).
        sessions_dir: Folder of named sessions (created if missing).

    Returns:
        The path written.

    Raises:
        InputError: a refused name, a file path of the session outside the
            destination's folder, or a session that :func:`load_session` would refuse.
        OSError: the file system refused the write (the old file, if any, is intact).
    """
    dest = _destination(name_or_path, sessions_dir)
    folder = dest.parent.resolve()
    doc = _to_document(session, folder, str(dest))
    # Never write what loading would refuse: check the document as a loaded file is.
    _from_document(doc, str(dest), folder, default_name=dest.stem)
    _write_atomic(dest, doc)
    return dest


def load_session(source: str | Path | bytes, *, name: str = "") -> Session:
    """Read and check a session file or upload.

    Args:
        source: A path to the session file, or the bytes of an uploaded one (whose
            paths are then refused: an upload has no folder; embed recordings).
        name: What to call the source in messages (e.g. the upload's file name);
            default: the path, or ``session upload``.

    Returns:
        The session, SI inside, paths absolute.

    Raises:
        InputError: a one-line message naming the file and the problem, for
            anything wrong: size, encoding, YAML syntax, tags, aliases, unknown keys,
            wrong types, non-finite numbers, options outside their values, counts
            that disagree, paths that leave the session's folder or do not exist.
    """
    if isinstance(source, bytes | bytearray):
        label = name or "session upload"
        if len(source) > MAX_SESSION_BYTES:
            raise InputError(_too_big(len(source)), label)
        data, folder, stem = bytes(source), None, PurePosixPath(label.replace("\\", "/")).stem
    else:
        path = Path(source)
        label = name or str(path)
        data = _read_capped(path, label)
        folder, stem = path.absolute().parent.resolve(), path.stem
    doc, root = _parse_yaml(data, label)
    default_name = _clean_line(stem)[:MAX_NAME_CHARS]
    return _from_document(doc, label, folder, default_name=default_name, root=root)


# --------------------------------------------------------------------------- reading


def _too_big(size: int) -> str:
    cap = MAX_SESSION_BYTES
    return f"{size} bytes: a session is at most {cap} bytes ({cap // 2**20} MiB)"


def _read_capped(path: Path, label: str) -> bytes:
    """The file's bytes, refusing non-regular files, symlinks out of the file's folder
    and files over the size cap (nothing of a refused file is read)."""
    try:
        info = os.stat(path)
        inside = path.resolve().is_relative_to(path.absolute().parent.resolve())
    except (OSError, ValueError, RuntimeError) as exc:  # RuntimeError: a symlink loop
        raise InputError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", label) from None
    if not inside:
        raise InputError("a symlink to a file outside its folder: not followed", label)
    if not stat.S_ISREG(info.st_mode):
        raise InputError("not a regular file", label)
    if info.st_size > MAX_SESSION_BYTES:
        raise InputError(_too_big(info.st_size), label)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SESSION_BYTES + 1)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", label) from None
    if len(data) > MAX_SESSION_BYTES:  # grew since the stat
        raise InputError(_too_big(len(data)), label)
    return data


def _parse_yaml(data: bytes, label: str) -> tuple[object, yaml.Node | None]:
    """Decode and load (:mod:`identify.yaml_safe`: no tags, no aliases, bounded)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", label) from None
    return load_yaml_nodes(text, label, max_depth=MAX_YAML_DEPTH, max_nodes=MAX_YAML_NODES)


def _human_keys() -> dict[str, tuple[str, Callable[[float], float], Callable[[float], float]]]:
    """Conventions fields written in human units: file key, to-human, to-SI."""
    return {
        "angle_tolerance": ("angle_tolerance_deg", math.degrees, math.radians),
        "distance_tolerance": ("distance_tolerance_mm", _m_to_mm, _mm_to_m),
    }


def _m_to_mm(value: float) -> float:
    return value * MM_PER_M


def _mm_to_m(value: float) -> float:
    return value / MM_PER_M


def _convention_fields() -> list[tuple[str, str]]:
    """(Conventions field, file key) of every convention but ``preset``."""
    human = _human_keys()
    return [
        (f.name, human[f.name][0] if f.name in human else f.name)
        for f in fields(Conventions)
        if f.name != "preset"
    ]


# The file's schema, as written (degrees, mm); checked by identify.schema.convert.


class _RobotName(str):
    """A bundled robot's name."""


class _FilePath(str):
    """A path relative to the session's folder, resolved inside it (absolute once checked)."""


class _FileName(str):
    """A bare file name, shown to people and never opened."""


class _LongText(str):
    """Multi-line text (points, URDF, description): no control characters but layout."""


class _Points:
    """``points_m``: ``x y z`` lines (metres), parsed to an (N, 3) array."""

    def __init__(self, array: np.ndarray):
        self.array = array


class _Name(str):
    """A one-line name, at most :data:`MAX_NAME_CHARS` characters."""


class _Description(str):
    """Multi-line text of at most :data:`MAX_DESCRIPTION_CHARS` characters."""


_HumanLength = Annotated[float, Meta(ge=-MAX_ABS_LENGTH * MM_PER_M, le=MAX_ABS_LENGTH * MM_PER_M)]
"""A length in mm, or (``home_deg_mm``) an angle in degrees: within 1 km / 2800 turns."""


class _Simulation(msgspec.Struct, forbid_unknown_fields=True):
    samples: Annotated[int, Meta(ge=MIN_SIMULATION_SAMPLES, le=MAX_SIMULATION_SAMPLES)] = (
        DEFAULT_SIMULATION_SAMPLES
    )
    noise_mm: Annotated[float, Meta(ge=0.0, le=MAX_SIMULATION_NOISE * MM_PER_M)] = (
        DEFAULT_SIMULATION_NOISE * MM_PER_M
    )
    seed: Annotated[int, Meta(ge=0, le=MAX_SEED)] = 0
    ranges: SweepRanges = "protocol"


class _Embedded(msgspec.Struct, forbid_unknown_fields=True):
    file_name: _FileName
    samples: Annotated[int, Meta(ge=1, le=MAX_SESSION_BYTES)]
    points_m: _Points
    joint_name: _Name = _Name("")


_Files = Annotated[list[_FilePath], Meta(min_length=1, max_length=MAX_JOINTS)]


class _Source(msgspec.Struct, forbid_unknown_fields=True):
    robot: _RobotName | None = None
    urdf: _FilePath | None = None
    urdf_text: _LongText | None = None
    urdf_name: _FileName | None = None
    recording_files: _Files | None = None
    embedded_recordings: (
        Annotated[list[_Embedded], Meta(min_length=1, max_length=MAX_JOINTS)] | None
    ) = None


def _conventions_schema() -> type[msgspec.Struct]:
    """The ``conventions`` block: ``preset`` and any Conventions field (file key, unit)."""
    human = _human_keys()
    items: list[tuple[str, Any, Any]] = [("preset", Preset, "recommended")]
    for f in fields(Conventions):
        if f.name == "preset":
            continue
        options = choices(f.name)
        tp = Literal[options] if options else bool if f.type in (bool, "bool") else positive()
        items.append((human[f.name][0] if f.name in human else f.name, tp, msgspec.UNSET))
    return msgspec.defstruct("_Conventions", items, forbid_unknown_fields=True)


if TYPE_CHECKING:
    _Conventions = Any  # built from Conventions' fields at import: no static shape
else:
    _Conventions = _conventions_schema()


class _SessionFile(msgspec.Struct, forbid_unknown_fields=True):
    dhscope_session: int
    source: Annotated[_Source, Meta(extra={"help": "a robot, a URDF or recordings"})]
    name: _Name | None = None
    description: _Description = _Description("")
    joint_types: JointTypes | None = None
    home_deg_mm: Annotated[list[_HumanLength], Meta(max_length=MAX_JOINTS)] | None = None
    tracked_offsets_mm: (
        dict[
            Annotated[int, Meta(ge=1, le=MAX_JOINTS)],
            tuple[_HumanLength, _HumanLength, _HumanLength],
        ]
        | None
    ) = None
    units: UnitsOption = "auto"
    nominal: _RobotName | None = None
    nominal_file: _FilePath | None = None
    conventions: _Conventions = msgspec.field(default_factory=_Conventions)
    simulation: _Simulation = msgspec.field(default_factory=_Simulation)
    # Added after format 1 was first written: absent in older files, which open as
    # standard (the only convention there was); the format version stays 1.
    dh_convention: DHConvention = "standard"


def _hooks(folder: Path | None) -> dict[type, Callable[[Any], Any]]:
    """The checks of the custom types, for a session in ``folder`` (None: an upload)."""

    def text(value: object, max_chars: int) -> str:
        if not isinstance(value, str):
            raise TypeError(f"must be text, not {kind(value)}")
        if len(value) > max_chars:
            raise ValueError(f"has {len(value)} characters: at most {max_chars}")
        return value

    def long_text(value: object, max_chars: int = MAX_SESSION_BYTES) -> _LongText:
        if _CONTROL_RE.search(text(value, max_chars)) is not None:
            raise ValueError("must not hold control characters")
        return _LongText(value)

    def file_name(value: object) -> _FileName:
        name = check_one_line(text(value, MAX_NAME_CHARS))
        if not name.strip() or "/" in name or "\\" in name or name in (".", ".."):
            raise ValueError(f"must be a bare file name, not {kind(value)}")
        return _FileName(name)

    def robot_name(value: object) -> _RobotName:
        name = text(value, MAX_NAME_CHARS)
        if not _ROBOT_NAME_RE.fullmatch(name):
            raise ValueError(f"is not a robot name: {kind(value)}")
        names = bundled_robot_names()
        if name not in names:
            raise ValueError(f"has no bundled robot {kind(name)} (bundled: {', '.join(names)})")
        return _RobotName(name)

    def file_path(value: object) -> _FilePath:
        posix = text(value, MAX_PATH_CHARS).replace("\\", "/")
        if folder is None:
            raise ValueError(
                "cannot refer to files in a session that is not a file (an upload): embed them"
            )
        if not posix.strip() or "\x00" in posix:
            raise ValueError("must be a path, not empty")
        if posix.startswith(("/", "~")) or _DRIVE_RE.match(posix):
            raise ValueError(
                f"{kind(value)}: paths must be relative to the session's folder, not absolute"
            )
        resolved = (folder / PurePosixPath(posix)).resolve()
        if not resolved.is_relative_to(folder):
            raise ValueError(f"{kind(value)} leaves the session's folder: not allowed")
        if not resolved.exists():
            raise ValueError(f"{kind(value)} does not exist (next to the session file)")
        return _FilePath(resolved)

    return {
        _LongText: long_text,
        _Description: lambda value: _Description(long_text(value, MAX_DESCRIPTION_CHARS)),
        _Name: lambda value: _Name(check_one_line(text(value, MAX_NAME_CHARS))),
        _FileName: file_name,
        _RobotName: robot_name,
        _FilePath: file_path,
        _Points: lambda value: _Points(_points(long_text(value))),
    }


_CONTROL_RE = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
"""Control characters refused in multi-line text (tab, LF and CR are layout), and the
bidi overrides that make text read differently from what it is."""

_DRIVE_RE = re.compile(r"[A-Za-z]:")


def _points(text: str) -> np.ndarray:
    """``x y z`` lines (metres) to an (N, 3) array of finite numbers; ValueError if not."""
    rows: list[list[str]] = []
    for line_no, line in enumerate(text.split("\n"), start=1):
        parts = line.split()
        if parts and len(parts) != 3:
            raise ValueError(f": line {line_no}: {len(parts)} values, expected x y z")
        if parts:
            rows.append(parts)
    try:
        points = np.array(rows, dtype=float).reshape(-1, 3)
    except ValueError:
        bad = next((p, k) for k, row in enumerate(rows, 1) for p in row if not _is_number(p))
        raise ValueError(f": point {bad[1]}: {kind(bad[0])} is not a number") from None
    if not np.isfinite(points).all():
        bad_row = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0]) + 1
        raise ValueError(f": point {bad_row}: coordinates must be finite")
    if len(points) < MIN_DISTINCT_POINTS:
        raise ValueError(f"has {len(points)} points: a joint needs {MIN_DISTINCT_POINTS}")
    return points


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _from_document(
    doc: object,
    label: str,
    folder: Path | None,
    *,
    default_name: str,
    root: yaml.Node | None = None,
) -> Session:
    """A checked :class:`Session` from a loaded YAML document (``folder``: None for an upload)."""
    # What is not a session is refused before anything of it is quoted.
    if doc is None:
        raise InputError("empty file: not a session", label)
    if not isinstance(doc, dict) or "dhscope_session" not in doc:
        raise InputError("not a dhscope session (no 'dhscope_session: 1' line)", label)
    version = doc["dhscope_session"]
    if isinstance(version, bool) or version != SESSION_FORMAT:
        raise InputError(
            f"dhscope_session: format {kind(version)}: this dhscope reads format {SESSION_FORMAT}",
            label,
            line_of(root, ("dhscope_session",)),
        )
    spec = convert(doc, _SessionFile, label, root=root, subject="a session", hooks=_hooks(folder))

    def fail(key: str, problem: str) -> InputError:
        return InputError(f"{key}: {problem}", label, line_of(root, tuple(key.split("."))))

    src = spec.source
    joint_types = None if spec.joint_types is None else str(spec.joint_types)
    n = len(joint_types) if joint_types else None
    home = None
    if spec.home_deg_mm is not None:
        if joint_types is None:
            raise fail("home_deg_mm", "needs joint_types (degrees for R, mm for P)")
        if len(spec.home_deg_mm) != n:
            raise fail(
                "home_deg_mm", f"{len(spec.home_deg_mm)} values for joint types {joint_types}"
            )
        home = tuple(
            math.radians(v) if t == "R" else _mm_to_m(v)
            for v, t in zip(spec.home_deg_mm, joint_types, strict=True)
        )
    tracked = None
    if spec.tracked_offsets_mm is not None:
        for joint in spec.tracked_offsets_mm:
            if n is not None and joint > n:
                raise fail("tracked_offsets_mm", f"{joint} is not a joint 1..{n}")
        tracked = tuple(
            (j, (_mm_to_m(x), _mm_to_m(y), _mm_to_m(z)))
            for j, (x, y, z) in spec.tracked_offsets_mm.items()
        )
    recordings = tuple(
        EmbeddedRecording(str(r.file_name), r.points_m.array, str(r.joint_name))
        for r in src.embedded_recordings or ()
    )
    for k, (r, raw) in enumerate(zip(recordings, src.embedded_recordings or (), strict=True)):
        if len(r.points) != raw.samples:
            raise fail(
                f"source.embedded_recordings[{k}].points_m",
                f"{len(r.points)} points, but samples says {raw.samples} (truncated?)",
            )
    sim = spec.simulation
    session = Session(
        robot=None if src.robot is None else str(src.robot),
        urdf_path=None if src.urdf is None else Path(src.urdf),
        urdf_text=None if src.urdf_text is None else str(src.urdf_text),
        urdf_name="" if src.urdf_name is None else str(src.urdf_name),
        recording_paths=tuple(Path(p) for p in src.recording_files or ()),
        recordings=recordings,
        joint_types=joint_types,
        home=home,
        tracked_offsets=tracked,
        units=spec.units,
        nominal=None if spec.nominal is None else str(spec.nominal),
        nominal_file=None if spec.nominal_file is None else Path(spec.nominal_file),
        simulation=SimulationSettings(sim.samples, _mm_to_m(sim.noise_mm), sim.seed, sim.ranges),
        name=default_name if spec.name is None else str(spec.name),
        description=str(spec.description),
        dh_convention=spec.dh_convention,
    )
    # Overrides: the conventions given that differ from the preset's (SI inside).
    conv = spec.conventions
    base = resolve_conventions(conv.preset, has_nominal=session.has_nominal)
    human = _human_keys()
    overrides = []
    for name, key in _convention_fields():
        value = getattr(conv, key)
        if value is msgspec.UNSET:
            continue
        value = human[name][2](value) if name in human else value
        if value != getattr(base, name):
            overrides.append((name, value))
    try:
        resolve_conventions(conv.preset, has_nominal=session.has_nominal, **dict(overrides))
    except ValueError as exc:
        raise fail("conventions", str(exc)) from None
    session = replace(session, preset=conv.preset, overrides=tuple(overrides))
    _check_consistency(session, fail)
    return session


def _check_consistency(session: Session, fail: Callable[[str, str], InputError]) -> None:
    """Rules between fields (each field is already checked on its own)."""
    if session.urdf_path is not None and session.urdf_text is not None:
        raise fail("source", "a URDF file or an embedded URDF, not both")
    if session.robot and session.has_urdf:
        raise fail("source", "a bundled robot or a URDF, not both")
    if session.urdf_name and session.urdf_text is None:
        raise fail("source.urdf_name", "only goes with urdf_text")
    if session.recording_paths and session.recordings:
        raise fail("source", "recording files or embedded recordings, not both")
    if not (session.robot or session.has_urdf or session.has_recordings):
        raise fail("source", "empty: give a robot, a URDF or recordings")
    n = len(session.joint_types) if session.joint_types else None
    if session.recordings:
        if n is None:
            raise fail("joint_types", "needed with embedded recordings")
        if len(session.recordings) != n:
            raise fail(
                "source.embedded_recordings",
                f"{len(session.recordings)} recordings for joint types {session.joint_types}",
            )
    if n is not None and len(session.recording_paths) > 1 and len(session.recording_paths) != n:
        raise fail(
            "source.recording_files",
            f"{len(session.recording_paths)} files for joint types {session.joint_types}",
        )


# --------------------------------------------------------------------------- writing


def _destination(name_or_path: str | Path, sessions_dir: Path) -> Path:
    """Where to write: a checked bare name in ``sessions_dir``, or the caller's path."""
    if isinstance(name_or_path, Path):
        dest = name_or_path
        if not dest.parent.is_dir():
            raise InputError("the folder to save the session in does not exist", str(dest))
        if dest.is_dir():
            raise InputError("is a folder, not a session file", str(dest))
        return dest
    name = _checked_name(name_or_path)
    sessions_dir.mkdir(parents=True, exist_ok=True)
    dest = sessions_dir / f"{name}.yaml"
    if dest.resolve().parent != sessions_dir.resolve():  # defence in depth
        raise InputError(f"session name {kind(name)} leaves {sessions_dir}", "session name")
    return dest


def _checked_name(raw: str) -> str:
    """A bare, portable session name, or InputError saying why not (never altered)."""
    label = "session name"
    if not isinstance(raw, str):
        raise InputError(f"expected text, got {kind(raw)}", label)
    name = raw
    for suffix in _YAML_SUFFIXES:
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    rule = "letters, digits, spaces and . _ - only, not starting with . - or a space"
    if not name:
        raise InputError("empty: give the session a name", label)
    if len(name) > MAX_NAME_CHARS:
        raise InputError(f"{len(name)} characters: at most {MAX_NAME_CHARS}", label)
    if any(sep in name for sep in ("/", "\\", "\x00")) or ".." in name:
        raise InputError(f"{kind(raw)}: a name, not a path ({rule})", label)
    if not all(ch.isalnum() or ch in _NAME_PUNCTUATION for ch in name):
        raise InputError(f"{kind(raw)}: {rule}", label)
    if name[0] in ".- " or name[-1] in ". ":
        raise InputError(f"{kind(raw)}: {rule}, not ending with . or a space", label)
    if name.split(".")[0].strip().lower() in _WINDOWS_RESERVED:
        raise InputError(f"{kind(raw)}: a reserved device name on Windows", label)
    return name


def _human_value(
    si: float, to_human: Callable[[float], float], to_si: Callable[[float], float]
) -> float:
    """The shortest decimal human value that converts back to exactly ``si``.

    ``-90`` rather than ``-90.00000000000001`` in the file, and loading gives back
    the very same float, so that a saved session reloads equal. Values made from
    what people type (degrees, mm) always convert back exactly; for an arbitrary
    float there may be no such value (x * pi/180 skips some floats), and the file
    then holds the nearest one, 1 ulp off.
    """
    value = to_human(si)
    for digits in range(16):
        candidate = round(value, digits)
        if to_si(candidate) == si:
            return candidate + 0.0
    # No short decimal converts back exactly: the nearest float that does, if any.
    for steps in range(1, HUMAN_VALUE_ULPS + 1):
        for direction in (math.inf, -math.inf):
            candidate = value
            for _ in range(steps):
                candidate = math.nextafter(candidate, direction)
            if to_si(candidate) == si:
                return candidate
    return value


def _deg(si: float) -> float:
    return _human_value(si, math.degrees, math.radians)


def _mm(si: float) -> float:
    return _human_value(si, _m_to_mm, _mm_to_m)


def _relative(path: Path, folder: Path, key: str, label: str) -> str:
    """``path`` relative to the session's folder (POSIX form), or InputError if outside."""
    resolved = Path(path).resolve()
    try:
        return resolved.relative_to(folder).as_posix()
    except ValueError:
        raise InputError(
            f"{key}: {resolved} is outside the session's folder {folder}: save the session "
            "in a folder that contains it, or embed the recordings",
            label,
        ) from None


def _points_text(points: np.ndarray) -> str:
    """``x y z`` lines at ``repr`` precision (so points reload bit for bit)."""
    arr = np.asarray(points, dtype=float).reshape(-1, 3)
    return "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in arr.tolist())


def _to_document(session: Session, folder: Path, label: str) -> dict[str, Any]:
    """The session as plain YAML data, in the file's units."""
    doc: dict[str, Any] = {"dhscope_session": SESSION_FORMAT}
    if session.name:
        doc["name"] = session.name
    if session.description:
        doc["description"] = session.description

    src: dict[str, Any] = {}
    if session.robot:
        src["robot"] = session.robot
    if session.urdf_path is not None:
        src["urdf"] = _relative(session.urdf_path, folder, "source.urdf", label)
    if session.urdf_text is not None:
        src["urdf_text"] = session.urdf_text
        if session.urdf_name:
            src["urdf_name"] = session.urdf_name
    if session.recording_paths:
        src["recording_files"] = [
            _relative(p, folder, f"source.recording_files[{k}]", label)
            for k, p in enumerate(session.recording_paths)
        ]
    if session.recordings:
        src["embedded_recordings"] = [
            {
                "file_name": r.file_name,
                **({"joint_name": r.joint_name} if r.joint_name else {}),
                "samples": len(r.points),
                "points_m": _points_text(r.points),
            }
            for r in session.recordings
        ]
    doc["source"] = src

    if session.joint_types is not None:
        doc["joint_types"] = session.joint_types
    if session.home is not None:
        types_ = session.joint_types or ""
        if len(types_) != len(session.home):
            raise InputError(
                f"home_deg_mm: {len(session.home)} values for joint types {types_!r}", label
            )
        doc["home_deg_mm"] = [
            _deg(v) if t == "R" else _mm(v) for v, t in zip(session.home, types_, strict=True)
        ]
    if session.tracked_offsets is not None:
        doc["tracked_offsets_mm"] = {j: [_mm(v) for v in off] for j, off in session.tracked_offsets}
    doc["units"] = session.units
    if session.nominal:
        doc["nominal"] = session.nominal
    if session.nominal_file is not None:
        doc["nominal_file"] = _relative(session.nominal_file, folder, "nominal_file", label)

    conv = session_conventions(session)
    human = _human_keys()
    block: dict[str, Any] = {"preset": session.preset}
    for name, key in _convention_fields():
        value = getattr(conv, name)
        if name in human:
            value = _human_value(value, human[name][1], human[name][2])
        block[key] = value
    doc["conventions"] = block
    if session.dh_convention != "standard":
        # Only when not the default: a standard session stays the file older dhscope
        # versions read (and the shipped examples stay in canonical form).
        doc["dh_convention"] = session.dh_convention

    sim = session.simulation
    doc["simulation"] = {
        "samples": sim.samples,
        "noise_mm": _mm(sim.noise),
        "seed": sim.seed,
        "ranges": sim.ranges,
    }
    return doc


class _SessionDumper(yaml.SafeDumper):
    """Safe YAML, no aliases, multi-line text (points, URDF) as literal blocks."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def _represent_str(dumper: yaml.SafeDumper, data: str) -> yaml.ScalarNode:
    style = "|" if "\n" in data else None
    return dumper.represent_scalar("tag:yaml.org,2002:str", data, style=style)


def _represent_list(dumper: yaml.SafeDumper, data: list) -> yaml.SequenceNode:
    """Lists of numbers on one line (``[0, -90, 0]``), lists of mappings as blocks."""
    flat = all(not isinstance(v, dict | list) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flat)


_SessionDumper.add_representer(str, _represent_str)
_SessionDumper.add_representer(list, _represent_list)


def _write_atomic(dest: Path, doc: dict[str, Any]) -> None:
    """Write ``doc`` to a temporary file beside ``dest``, then rename it over ``dest``.

    A failure at any point (YAML, disk full, a crash) leaves any old ``dest`` intact
    and removes the temporary file; readers never see a half-written session.
    """
    mode = stat.S_IMODE(dest.stat().st_mode) if dest.is_file() else 0o644
    fd, tmp_name = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.stem}.", suffix=".tmp")
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(HEADER)
            yaml.dump(
                doc,
                f,
                Dumper=_SessionDumper,
                sort_keys=False,
                allow_unicode=True,
                default_flow_style=False,
                width=100,
            )
            f.flush()
            os.fsync(f.fileno())
            size = os.fstat(f.fileno()).st_size
        if size > MAX_SESSION_BYTES:
            raise InputError(
                f"{_too_big(size)}: save the recordings as files beside the session instead "
                "of embedding them",
                str(dest),
            )
        os.chmod(tmp, mode)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    _fsync_folder(dest.parent)


def _fsync_folder(folder: Path) -> None:
    """Make the rename durable (POSIX); best effort where folders cannot be opened."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _clean_line(text: str) -> str:
    """Printable one-line text: control and format characters dropped, spaces collapsed."""
    kept = "".join(
        " " if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") else ch for ch in str(text)
    )
    return " ".join(kept.split())


__all__ = [
    "DEFAULT_SIMULATION_NOISE",
    "DEFAULT_SIMULATION_SAMPLES",
    "MAX_DESCRIPTION_CHARS",
    "MAX_NAME_CHARS",
    "MAX_SEED",
    "MAX_SESSION_BYTES",
    "MAX_SIMULATION_NOISE",
    "MAX_SIMULATION_SAMPLES",
    "MAX_YAML_DEPTH",
    "MAX_YAML_NODES",
    "MIN_SIMULATION_SAMPLES",
    "SESSIONS_DIR_DEFAULT",
    "SESSION_FORMAT",
    "EmbeddedRecording",
    "Session",
    "SimulationSettings",
    "SweepRanges",
    "embed_recording",
    "load_session",
    "save_session",
    "session_conventions",
    "session_recording",
]
