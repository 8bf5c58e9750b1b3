"""Viewer sessions as YAML files: what was identified, and how, to reopen it later.

This module owns the session file format (``sessions/README.md`` documents it for
people), saving a :class:`Session` atomically and loading one from a file or an
upload with every field checked. A session holds inputs, not results: the
identification is recomputed on load, so a session stays valid when dhscope's
numbers improve.

The file is for people as well as the program: angles are in degrees and lengths
in millimetres wherever a person reads or types them, and the unit is in the key's
name (``home_deg_mm``, ``angle_tolerance_deg``, ``noise_mm``); only embedded point
arrays stay in metres (``points_m``). Inside, a :class:`Session` is SI (m, rad).

Safety rules, because a session file may come from anyone (an e-mail, a repository,
a browser upload to a viewer that other people can reach):

* Only ``yaml.safe_load`` reads it: no Python tags. Files over
  :data:`MAX_SESSION_BYTES` are refused before being read, and YAML aliases are
  refused (they are how a small file expands into a huge structure).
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
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import stat
import tempfile
import unicodedata
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, fields
from pathlib import Path, PurePosixPath
from typing import Any, Literal, get_args

import numpy as np
import yaml

from dhscope.app.session_dirs import user_sessions_dir
from dhscope.identify.conventions import PRESETS, Conventions, Preset, choices, resolve_conventions
from dhscope.identify.errors import InputError
from dhscope.identify.readers import MAX_JOINTS, MIN_DISTINCT_POINTS, UnitsOption
from dhscope.identify.recording import JointRecording, Recording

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

MIN_SIMULATION_SAMPLES = MIN_DISTINCT_POINTS
"""Fewest simulated samples per joint: a circle or a line needs 3 distinct points."""

MAX_SIMULATION_SAMPLES = 1_000_000
"""Most simulated samples per joint: the fits are built to stay interactive at a
million points; more only costs memory and time."""

MAX_SIMULATION_NOISE = 0.01
"""Largest simulated tracker noise (m, 10 mm): beyond it no arc of a real arm can be
fitted, so a larger value is a mistake (often metres typed for millimetres)."""

MAX_SEED = 2**32 - 1
"""Largest random seed: 32 bits, what numpy's legacy seeding and GUI number inputs
take, and exactly representable everywhere YAML or JSON goes."""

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

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EmbeddedRecording):
            return NotImplemented
        return (
            self.file_name == other.file_name
            and self.joint_name == other.joint_name
            and np.array_equal(self.points, other.points)
        )

    __hash__ = None  # type: ignore[assignment]  # mutable array inside: not hashable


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
        from dhscope.identify.readers import read_recording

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
    _from_document(doc, _Context(str(dest), folder), default_name=dest.stem)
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
        folder, stem = path.resolve().parent, path.stem
    doc = _parse_yaml(data, label)
    default_name = _clean_line(stem)[:MAX_NAME_CHARS]
    return _from_document(doc, _Context(label, folder), default_name=default_name)


# --------------------------------------------------------------------------- reading


def _too_big(size: int) -> str:
    cap = MAX_SESSION_BYTES
    return f"{size} bytes: a session is at most {cap} bytes ({cap // 2**20} MiB)"


def _read_capped(path: Path, label: str) -> bytes:
    """The file's bytes, refusing non-regular files and files over the size cap."""
    try:
        info = os.stat(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", label) from None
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


def _parse_yaml(data: bytes, label: str) -> object:
    """Decode and ``yaml.safe_load``, every failure as one line; refuse aliases."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", label) from None
    depth = _bracket_depth(data)
    if depth > MAX_YAML_DEPTH:
        raise InputError(f"not a session: brackets nested {depth} deep", label)
    try:
        doc = yaml.safe_load(text)
    except yaml.constructor.ConstructorError as exc:
        line = exc.problem_mark.line + 1 if exc.problem_mark else None
        raise InputError(f"YAML tag not allowed in a session: {exc.problem}", label, line) from None
    except yaml.MarkedYAMLError as exc:
        line = exc.problem_mark.line + 1 if exc.problem_mark else None
        raise InputError(f"not valid YAML: {exc.problem or exc.context}", label, line) from None
    except yaml.YAMLError as exc:
        raise InputError(f"not valid YAML: {exc}", label) from None
    except RecursionError:
        raise InputError("not a session: YAML nested too deeply", label) from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        reason = str(exc).split(":")[0]
        raise InputError(f"not a session: a value cannot be read ({reason})", label) from None
    _check_structure(doc, label)
    return doc


def _bracket_depth(data: bytes) -> int:
    """Deepest nesting of ``[``/``{`` (ignoring quoting: an upper bound on flow depth)."""
    arr = np.frombuffer(data, dtype=np.uint8)
    step = np.zeros(len(arr), dtype=np.int32)
    step[(arr == ord("[")) | (arr == ord("{"))] = 1
    step[(arr == ord("]")) | (arr == ord("}"))] = -1
    return int(np.cumsum(step).max(initial=0))


def _check_structure(doc: object, label: str) -> None:
    """Refuse aliases (a shared container) and documents of too many values.

    ``yaml.safe_load`` builds an alias as a second reference to the same object, so
    a "billion laughs" file loads small but is exponential to walk: this walk counts
    each container once and stops at the first one met twice, before anything else
    walks the document.
    """
    seen: set[int] = set()
    stack = [doc]
    count = 0
    while stack:
        node = stack.pop()
        count += 1
        if count > MAX_YAML_NODES:
            raise InputError(f"not a session: more than {MAX_YAML_NODES} YAML values", label)
        if isinstance(node, dict | list):
            if id(node) in seen:
                raise InputError("YAML aliases (*name) are not allowed in a session", label)
            seen.add(id(node))
            stack.extend(node.values() if isinstance(node, dict) else node)
            if isinstance(node, dict):
                stack.extend(node.keys())


@dataclass(frozen=True)
class _Context:
    """Where a document comes from: the name in messages, and the folder paths are in."""

    label: str
    """The file or upload, as messages name it."""
    folder: Path | None
    """The session file's resolved folder; None for an upload (no paths allowed)."""

    def fail(self, key: str, problem: str) -> InputError:
        return InputError(f"{key}: {problem}", self.label)


def _shown(value: object) -> str:
    """A short description of a value for messages (never the repr of a container)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        text = _clean_line(value)
        return repr(text if len(text) <= 40 else text[:37] + "...")
    if isinstance(value, int | float):
        text = repr(value)
        return text if len(text) <= 40 else text[:37] + "..."
    return {dict: "a mapping", list: "a list"}.get(type(value), f"a {type(value).__name__}")


def _mapping(ctx: _Context, key: str, value: object, allowed: Iterable[str]) -> dict[str, Any]:
    """A mapping with text keys among ``allowed`` (unknown keys are refused: typos)."""
    if not isinstance(value, dict):
        raise ctx.fail(key, f"expected a mapping, got {_shown(value)}")
    allowed = tuple(allowed)
    for k in value:
        if not isinstance(k, str) or k not in allowed:
            raise ctx.fail(key, f"unknown key {_shown(k)} (allowed: {', '.join(allowed)})")
    return value


def _text(ctx: _Context, key: str, value: object, max_chars: int, *, one_line: bool = True) -> str:
    if not isinstance(value, str):
        raise ctx.fail(key, f"expected text, got {_shown(value)}")
    if len(value) > max_chars:
        raise ctx.fail(key, f"{len(value)} characters: at most {max_chars}")
    if one_line:
        bad = any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in value)
    else:  # long text (points, URDF): a C-speed scan for control characters
        bad = _CONTROL_RE.search(value) is not None
    if bad:
        raise ctx.fail(key, f"control characters are not allowed in {_shown(value)}")
    return value


_CONTROL_RE = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
"""Control characters refused in multi-line text (tab, LF and CR are layout), and the
bidi overrides that make text read differently from what it is."""


def _bare_file_name(ctx: _Context, key: str, value: object) -> str:
    text = _text(ctx, key, value, MAX_NAME_CHARS)
    if not text.strip() or "/" in text or "\\" in text or text in (".", ".."):
        raise ctx.fail(key, f"expected a bare file name, got {_shown(value)}")
    return text


def _number(ctx: _Context, key: str, value: object) -> float:
    """A finite number (YAML ints and floats; not booleans, not text)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ctx.fail(key, f"expected a number, got {_shown(value)}")
    try:
        number = float(value)
    except OverflowError:
        raise ctx.fail(key, f"number too large: {_shown(value)}") from None
    if not math.isfinite(number):
        raise ctx.fail(key, f"expected a finite number, got {_shown(value)}")
    return number


def _integer(ctx: _Context, key: str, value: object, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ctx.fail(key, f"expected an integer, got {_shown(value)}")
    if not lo <= value <= hi:
        raise ctx.fail(key, f"{_shown(value)} is outside {lo}..{hi}")
    return value


def _choice(ctx: _Context, key: str, value: object, allowed: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ctx.fail(key, f"expected one of {', '.join(allowed)}, got {_shown(value)}")
    return value


def _numbers(ctx: _Context, key: str, value: object, count: int | None = None) -> list[float]:
    if not isinstance(value, list):
        raise ctx.fail(key, f"expected a list of numbers, got {_shown(value)}")
    if count is not None and len(value) != count:
        raise ctx.fail(key, f"{len(value)} values, expected {count}")
    if len(value) > MAX_JOINTS:
        raise ctx.fail(key, f"{len(value)} values: at most {MAX_JOINTS}")
    return [_number(ctx, f"{key}[{k}]", v) for k, v in enumerate(value)]


def _robot_name(ctx: _Context, key: str, value: object) -> str:
    text = _text(ctx, key, value, MAX_NAME_CHARS)
    if not _ROBOT_NAME_RE.fullmatch(text):
        raise ctx.fail(key, f"not a robot name: {_shown(value)}")
    names = _bundled_robot_names()
    if names is not None and text not in names:
        raise ctx.fail(key, f"no bundled robot {_shown(text)} (bundled: {', '.join(names)})")
    return text


def _bundled_robot_names() -> tuple[str, ...] | None:
    """The bundled robots, or None while :mod:`identify.robots` is not installed."""
    try:
        from dhscope.identify.robots import bundled_robot_names
    except ImportError:
        return None
    return tuple(bundled_robot_names())


_DRIVE_RE = re.compile(r"[A-Za-z]:")


def _inside(ctx: _Context, key: str, value: object) -> Path:
    """A path of the file, resolved in the session's folder; refused if it leaves it."""
    text = _text(ctx, key, value, 4096)
    if ctx.folder is None:
        raise ctx.fail(
            key, "a session that is not a file (an upload) cannot refer to files: embed them"
        )
    posix = text.replace("\\", "/")
    if not posix.strip():
        raise ctx.fail(key, "empty path")
    if posix.startswith(("/", "~")) or _DRIVE_RE.match(posix):
        raise ctx.fail(
            key, f"{_shown(text)}: paths must be relative to the session's folder, not absolute"
        )
    resolved = (ctx.folder / PurePosixPath(posix)).resolve()
    if not resolved.is_relative_to(ctx.folder):
        raise ctx.fail(key, f"{_shown(text)} leaves the session's folder: not allowed")
    if not resolved.exists():
        raise ctx.fail(key, f"{_shown(text)} does not exist (next to the session file)")
    return resolved


def _points(ctx: _Context, key: str, value: object, samples: int) -> np.ndarray:
    """``x y z`` lines (metres) to an (N, 3) array, with N == ``samples``."""
    text = _text(ctx, key, value, MAX_SESSION_BYTES, one_line=False)
    rows: list[list[str]] = []
    for line_no, line in enumerate(text.split("\n"), start=1):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 3:
            raise ctx.fail(key, f"line {line_no}: {len(parts)} values, expected x y z")
        rows.append(parts)
    try:
        points = np.array(rows, dtype=float).reshape(-1, 3)
    except ValueError:
        for line_no, parts in enumerate(rows, start=1):
            for part in parts:
                try:
                    float(part)
                except ValueError:
                    raise ctx.fail(
                        key, f"point {line_no}: {_shown(part)} is not a number"
                    ) from None
        raise ctx.fail(key, "not a list of numbers") from None
    if not np.isfinite(points).all():
        bad = int(np.flatnonzero(~np.isfinite(points).all(axis=1))[0]) + 1
        raise ctx.fail(key, f"point {bad}: coordinates must be finite")
    if len(points) != samples:
        raise ctx.fail(key, f"{len(points)} points, but samples says {samples} (truncated?)")
    if len(points) < MIN_DISTINCT_POINTS:
        raise ctx.fail(key, f"{len(points)} points: a joint needs {MIN_DISTINCT_POINTS}")
    return points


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


def _read_conventions(
    ctx: _Context, value: object, has_nominal: bool
) -> tuple[Preset, tuple[tuple[str, object], ...]]:
    """Preset and overrides from the ``conventions`` block (any subset of fields)."""
    keys = _convention_fields()
    block = _mapping(ctx, "conventions", value, ["preset", *(k for _, k in keys)])
    presets = tuple(PRESETS)
    preset: Preset = _choice(ctx, "conventions.preset", block.get("preset", "recommended"), presets)  # type: ignore[assignment]
    base = resolve_conventions(preset, has_nominal=has_nominal)
    human = _human_keys()
    overrides: list[tuple[str, object]] = []
    for name, key in keys:
        if key not in block:
            continue
        raw = block[key]
        where = f"conventions.{key}"
        default = getattr(base, name)
        parsed: object
        if choices(name):
            parsed = _choice(ctx, where, raw, choices(name))
        elif isinstance(default, bool):
            if not isinstance(raw, bool):
                raise ctx.fail(where, f"expected true or false, got {_shown(raw)}")
            parsed = raw
        else:
            number = _number(ctx, where, raw)
            if number <= 0:
                raise ctx.fail(where, f"expected a positive number, got {_shown(raw)}")
            parsed = human[name][2](number) if name in human else number
        if parsed != default:
            overrides.append((name, parsed))
    try:
        resolve_conventions(preset, has_nominal=has_nominal, **dict(overrides))
    except ValueError as exc:
        raise ctx.fail("conventions", str(exc)) from None
    return preset, tuple(overrides)


_TOP_KEYS = (
    "dhscope_session",
    "name",
    "description",
    "source",
    "joint_types",
    "home_deg_mm",
    "tracked_offsets_mm",
    "units",
    "nominal",
    "nominal_file",
    "conventions",
    "simulation",
)
_SOURCE_KEYS = (
    "robot",
    "urdf",
    "urdf_text",
    "urdf_name",
    "recording_files",
    "embedded_recordings",
)
_EMBEDDED_KEYS = ("file_name", "joint_name", "samples", "points_m")
_SIMULATION_KEYS = ("samples", "noise_mm", "seed", "ranges")


def _from_document(doc: object, ctx: _Context, *, default_name: str) -> Session:
    """A checked :class:`Session` from a loaded YAML document."""
    if doc is None:
        raise InputError("empty file: not a session", ctx.label)
    top = _mapping(ctx, "session", doc, _TOP_KEYS)
    if "dhscope_session" not in top:
        raise InputError("not a dhscope session (no 'dhscope_session: 1' line)", ctx.label)
    version = top["dhscope_session"]
    if isinstance(version, bool) or version != SESSION_FORMAT:
        raise ctx.fail(
            "dhscope_session",
            f"format {_shown(version)}: this dhscope reads format {SESSION_FORMAT}",
        )

    name = _text(ctx, "name", top.get("name", default_name), MAX_NAME_CHARS)
    description = _text(
        ctx, "description", top.get("description", ""), MAX_DESCRIPTION_CHARS, one_line=False
    )

    # Sources.
    if "source" not in top:
        raise ctx.fail("source", "missing: a robot, a URDF or recordings")
    src = _mapping(ctx, "source", top["source"], _SOURCE_KEYS)
    robot = _robot_name(ctx, "source.robot", src["robot"]) if "robot" in src else None
    urdf_path = _inside(ctx, "source.urdf", src["urdf"]) if "urdf" in src else None
    urdf_text = None
    if "urdf_text" in src:
        urdf_text = _text(
            ctx, "source.urdf_text", src["urdf_text"], MAX_SESSION_BYTES, one_line=False
        )
    urdf_name = ""
    if "urdf_name" in src:
        urdf_name = _bare_file_name(ctx, "source.urdf_name", src["urdf_name"])
    recording_paths: tuple[Path, ...] = ()
    if "recording_files" in src:
        files = src["recording_files"]
        if not isinstance(files, list) or not files:
            raise ctx.fail("source.recording_files", "expected a list of paths")
        if len(files) > MAX_JOINTS:
            raise ctx.fail("source.recording_files", f"{len(files)} paths: at most {MAX_JOINTS}")
        recording_paths = tuple(
            _inside(ctx, f"source.recording_files[{k}]", p) for k, p in enumerate(files)
        )
    recordings: tuple[EmbeddedRecording, ...] = ()
    if "embedded_recordings" in src:
        recordings = _read_embedded(ctx, src["embedded_recordings"])

    # Joint data.
    joint_types = None
    if top.get("joint_types") is not None:
        jt = _text(ctx, "joint_types", top["joint_types"], MAX_JOINTS).strip().upper()
        if not jt or set(jt) - {"R", "P"}:
            raise ctx.fail("joint_types", f"letters R and P, e.g. RRPR; got {_shown(jt)}")
        joint_types = jt
    home = None
    if top.get("home_deg_mm") is not None:
        if joint_types is None:
            raise ctx.fail("home_deg_mm", "needs joint_types (degrees for R, mm for P)")
        values = _numbers(ctx, "home_deg_mm", top["home_deg_mm"], len(joint_types))
        home = tuple(
            math.radians(v) if t == "R" else _mm_to_m(v)
            for v, t in zip(values, joint_types, strict=True)
        )
    tracked = None
    if top.get("tracked_offsets_mm") is not None:
        tracked = _read_offsets(ctx, top["tracked_offsets_mm"], joint_types)
    units: UnitsOption = _choice(ctx, "units", top.get("units", "auto"), get_args(UnitsOption))  # type: ignore[assignment]
    nominal = _robot_name(ctx, "nominal", top["nominal"]) if top.get("nominal") else None
    nominal_file = (
        _inside(ctx, "nominal_file", top["nominal_file"]) if top.get("nominal_file") else None
    )

    simulation = _read_simulation(ctx, top.get("simulation", {}))
    session = Session(
        robot=robot,
        urdf_path=urdf_path,
        urdf_text=urdf_text,
        urdf_name=urdf_name,
        recording_paths=recording_paths,
        recordings=recordings,
        joint_types=joint_types,
        home=home,
        tracked_offsets=tracked,
        units=units,
        nominal=nominal,
        nominal_file=nominal_file,
        simulation=simulation,
        name=name,
        description=description,
    )
    preset, overrides = _read_conventions(ctx, top.get("conventions", {}), session.has_nominal)
    session = Session(**{**_session_fields(session), "preset": preset, "overrides": overrides})
    _check_consistency(session, ctx)
    return session


def _session_fields(session: Session) -> dict[str, Any]:
    return {f.name: getattr(session, f.name) for f in fields(Session)}


def _read_embedded(ctx: _Context, value: object) -> tuple[EmbeddedRecording, ...]:
    key = "source.embedded_recordings"
    if not isinstance(value, list) or not value:
        raise ctx.fail(key, "expected a list of recordings")
    if len(value) > MAX_JOINTS:
        raise ctx.fail(key, f"{len(value)} recordings: at most {MAX_JOINTS}")
    out = []
    for k, item in enumerate(value):
        where = f"{key}[{k}]"
        entry = _mapping(ctx, where, item, _EMBEDDED_KEYS)
        for required in ("file_name", "samples", "points_m"):
            if required not in entry:
                raise ctx.fail(where, f"missing {required}")
        samples = _integer(ctx, f"{where}.samples", entry["samples"], 1, MAX_SESSION_BYTES)
        out.append(
            EmbeddedRecording(
                file_name=_bare_file_name(ctx, f"{where}.file_name", entry["file_name"]),
                points=_points(ctx, f"{where}.points_m", entry["points_m"], samples),
                joint_name=_text(
                    ctx, f"{where}.joint_name", entry.get("joint_name", ""), MAX_NAME_CHARS
                ),
            )
        )
    return tuple(out)


def _read_offsets(
    ctx: _Context, value: object, joint_types: str | None
) -> tuple[tuple[int, tuple[float, float, float]], ...]:
    key = "tracked_offsets_mm"
    if not isinstance(value, dict):
        raise ctx.fail(key, f"expected a mapping joint: [x, y, z], got {_shown(value)}")
    n = len(joint_types) if joint_types else MAX_JOINTS
    out = []
    for joint, vec in value.items():
        j = _integer(ctx, f"{key} joint", joint, 1, n)
        x, y, z = _numbers(ctx, f"{key}.{j}", vec, 3)
        out.append((j, (_mm_to_m(x), _mm_to_m(y), _mm_to_m(z))))
    return tuple(out)


def _read_simulation(ctx: _Context, value: object) -> SimulationSettings:
    block = _mapping(ctx, "simulation", value, _SIMULATION_KEYS)
    default = SimulationSettings()
    samples = _integer(
        ctx,
        "simulation.samples",
        block.get("samples", default.samples),
        MIN_SIMULATION_SAMPLES,
        MAX_SIMULATION_SAMPLES,
    )
    noise = default.noise
    if "noise_mm" in block:
        noise_mm = _number(ctx, "simulation.noise_mm", block["noise_mm"])
        if not 0 <= noise_mm <= MAX_SIMULATION_NOISE * MM_PER_M:
            raise ctx.fail(
                "simulation.noise_mm",
                f"{_shown(noise_mm)} is outside 0..{MAX_SIMULATION_NOISE * MM_PER_M:g} mm",
            )
        noise = _mm_to_m(noise_mm)
    seed = _integer(ctx, "simulation.seed", block.get("seed", default.seed), 0, MAX_SEED)
    ranges: SweepRanges = _choice(
        ctx, "simulation.ranges", block.get("ranges", default.ranges), get_args(SweepRanges)
    )  # type: ignore[assignment]
    return SimulationSettings(samples=samples, noise=noise, seed=seed, ranges=ranges)


def _check_consistency(session: Session, ctx: _Context) -> None:
    """Rules between fields (each field is already checked on its own)."""
    if session.urdf_path is not None and session.urdf_text is not None:
        raise ctx.fail("source", "a URDF file or an embedded URDF, not both")
    if session.robot and session.has_urdf:
        raise ctx.fail("source", "a bundled robot or a URDF, not both")
    if session.urdf_name and session.urdf_text is None:
        raise ctx.fail("source.urdf_name", "only goes with urdf_text")
    if session.recording_paths and session.recordings:
        raise ctx.fail("source", "recording files or embedded recordings, not both")
    if not (session.robot or session.has_urdf or session.has_recordings):
        raise ctx.fail("source", "empty: give a robot, a URDF or recordings")
    n = len(session.joint_types) if session.joint_types else None
    if session.recordings:
        if n is None:
            raise ctx.fail("joint_types", "needed with embedded recordings")
        if len(session.recordings) != n:
            raise ctx.fail(
                "source.embedded_recordings",
                f"{len(session.recordings)} recordings for joint types {session.joint_types}",
            )
    if n is not None and len(session.recording_paths) > 1 and len(session.recording_paths) != n:
        raise ctx.fail(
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
        raise InputError(f"session name {_shown(name)} leaves {sessions_dir}", "session name")
    return dest


def _checked_name(raw: str) -> str:
    """A bare, portable session name, or InputError saying why not (never altered)."""
    label = "session name"
    if not isinstance(raw, str):
        raise InputError(f"expected text, got {_shown(raw)}", label)
    name = raw.strip()
    for suffix in _YAML_SUFFIXES:
        if name.lower().endswith(suffix):
            name = name[: -len(suffix)]
    rule = "letters, digits, spaces and . _ - only, not starting with . or -"
    if not name:
        raise InputError("empty: give the session a name", label)
    if len(name) > MAX_NAME_CHARS:
        raise InputError(f"{len(name)} characters: at most {MAX_NAME_CHARS}", label)
    if any(sep in name for sep in ("/", "\\", "\x00")) or ".." in name:
        raise InputError(f"{_shown(raw)}: a name, not a path ({rule})", label)
    if not all(ch.isalnum() or ch in _NAME_PUNCTUATION for ch in name):
        raise InputError(f"{_shown(raw)}: {rule}", label)
    if name[0] in ".-" or name[-1] in ". ":
        raise InputError(f"{_shown(raw)}: {rule}, not ending with . or a space", label)
    if name.split(".")[0].strip().lower() in _WINDOWS_RESERVED:
        raise InputError(f"{_shown(raw)}: a reserved device name on Windows", label)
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
