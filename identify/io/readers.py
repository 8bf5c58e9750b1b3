"""Reading recordings: point files, joint folders, ``recording.yaml`` and uploads.

This module owns everything between bytes on disk (or in an upload) and a
:class:`~identify.recording.Recording`: the accepted row formats, the per-joint file
naming families of a folder, ``recording.yaml`` (its schema is
:mod:`identify.recording_yaml`), the length-unit decision, and every refusal of a bad
input, each raised as a one-line
:class:`~identify.errors.RecordingError` that names the file and, where it applies,
the line.

Accepted point files (UTF-8, optional BOM, LF / CRLF / CR line ends, blank lines
anywhere, an optional single header row):

* rows of 3 columns ``x,y,z``, 4 columns ``t,x,y,z`` or 8 columns
  ``t,x,y,z,qx,qy,qz,qw`` (only x, y, z are kept), separated by ``,`` ``;`` tabs or
  runs of spaces (spaces around ``,`` and ``;`` are fine);
* or all samples on one line as a flat list of x, y, z triples.

Parsing has two paths. The fast path hands the whole text to ``np.loadtxt`` (numpy's C
reader; it checks that every row has the same column count) and then checks that all
values are finite. Any failure there goes to the careful path, which reads the lines in
chunks (``np.loadtxt`` again) and walks only a failing chunk line by line, in Python, to
name the first offending line. The careful path also accepts the few valid inputs that
the fast path does not (whitespace-only lines in a ``,`` or ``;`` file). Neither path uses
a regular expression that can backtrack, so every input is answered in time roughly
linear in its size. ``np.loadtxt`` holds the GIL (measured: two threads take as long as
one), so the files of a recording are read one after the other.

Long because it is the one entry for every kind of input (point files, folders by
content, recording.yaml, uploads, zips, bags): the dispatch and each kind's checks are
one rule; the formats themselves are in io/formats/. A candidate for a split into
folder, upload and file readers.
"""

from __future__ import annotations

import io
import itertools
import math
import os
import re
import stat
from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path, PurePosixPath
from typing import TYPE_CHECKING, Literal

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats import (
    is_tracker_file,
    read_tracker_recording,
    recording_from_tracker_uploads,
    tracker_uploads,
    with_pose_orientations,
)
from dhscope.identify.io.formats.rosbag import (
    bag_suffix,
    bag_uploads,
    is_bag,
    read_bag,
    read_bag_uploads,
)
from dhscope.identify.io.formats.sniff import SNIFF_BYTES, TRACKER_EXTENSIONS, sniff_bytes
from dhscope.identify.io.parallel_read import read_side_by_side
from dhscope.identify.io.paths import confined
from dhscope.identify.io.recording import (
    MAX_ABS_COORDINATE,
    MAX_FILE_BYTES,
    JointRecording,
    LengthUnit,
    Recording,
    UnitsOption,
    seconds_from_stamps,
)

if TYPE_CHECKING:  # imported where a recording.yaml is read: yaml, msgspec and the
    # schema cost ~30 ms of every plain run's start-up
    from dhscope.identify.io.recording_yaml import YamlSpec

MAX_YAML_BYTES: int = 2**20
"""Largest ``recording.yaml`` read (bytes): a real one is a few hundred bytes."""

MAX_JOINTS: int = 64
"""Most joints in one recording; serial arms have fewer than 10, this only bounds work."""

AUTO_MM_ABOVE: float = 20.0
"""``auto`` chooses mm when the largest absolute coordinate exceeds this. Robot
workspaces are under ~5 m, while coordinates in mm of a real arm are mostly > 20."""

WORKSPACE_MAX_M: float = 5.0
"""Largest plausible coordinate in metres; between this and :data:`AUTO_MM_ABOVE` the
``auto`` decision (m) is flagged as uncertain in its note."""

MM_PER_M: float = 1000.0
"""Millimetres in a metre (points in mm are divided by this)."""

MIN_DISTINCT_POINTS: int = 3
"""A circle (revolute joint) or a line (prismatic joint) needs 3 distinct points."""

MIN_FLAT_VALUES: int = 3 * MIN_DISTINCT_POINTS
"""A one-line flat list of x,y,z triples must hold at least this many values (3 points)."""

COLUMNS_TO_XYZ: dict[int, slice] = {3: slice(0, 3), 4: slice(1, 4), 8: slice(1, 4)}
"""Accepted column counts and where x, y, z are: ``x,y,z``; ``t,x,y,z``; ``t,x,y,z,q...``."""

TIMED_COLUMNS: tuple[int, ...] = (4, 8)
"""Column counts whose first column is the sample time (``t,x,y,z``, ``t,x,y,z,q...``)."""

TIME_HEADERS: frozenset[str] = frozenset(
    ("t", "time", "times", "timestamp", "stamp", "time_s", "t_s", "seconds", "%time", "sec")
)
"""Header names (lowercase) that make the first column the time; any other name there
(``frame``, ``index``) is not taken for one."""

HEADER_MAX_CHARS: int = 4096
"""A first line longer than this is never taken as a header (a header names a few
columns); it bounds the work spent on deciding, e.g. on a one-line flat file."""

CAREFUL_CHUNK_LINES: int = 65536
"""Lines per ``np.loadtxt`` call in the careful path: large enough for C speed, small
enough that the one failing chunk walked in Python takes well under a second."""

SEARCH_BLOCK_ROWS: int = 256
"""First block of rows scanned for the first differing sample (blocks grow 4x): the
answer is usually within the first rows, so large arrays are rarely scanned whole."""

NOTE_REPEATS_FROM: int = 2
"""Leading identical samples are noted from this many on (the robot had not moved yet)."""

HEAD_BYTES: int = 65536
"""Bytes decoded to find a header and the separator before Arrow parses the rest (the
first data line must end within them, else the text path decides)."""

SHOWN_TOKEN_CHARS: int = 40
"""Longest offending value quoted in full in an error message."""

FAMILIES: tuple[tuple[str, int], ...] = (("j", 1), ("joint", 0), ("dh_j", 0))
"""Per-joint file name families, in order of preference: prefix and the number of the
first joint (``j1`` is joint 1; ``joint0`` and ``DH_J0`` are joint 1)."""

EXTENSIONS: tuple[str, ...] = ("csv", "txt", "log", "dat")
"""Extensions of per-joint point files (case-insensitive)."""

FOLDER_EXTENSIONS: tuple[str, ...] = (
    *EXTENSIONS,
    *(suffix.lstrip(".") for suffix in TRACKER_EXTENSIONS),
)
"""Extensions of per-joint files in a folder: the point files' and every tracker
format's (``.tsv .trc .c3d .parquet .feather .npy`` ...); the content decides how each
is read."""

JOINT_LOG_COLUMNS: tuple[str, ...] = ("actual_q_", "position")
"""Header words of a joint log's columns (UR RTDE, ROS ``joint_states`` CSV): a file of
a folder whose header has one is the take's joint log, not a recording."""

YAML_NAMES: tuple[str, ...] = ("recording.yaml", "recording.yml")
"""Names of the recording description inside a folder or an upload."""

_FAMILY_RE = re.compile(
    r"(?P<prefix>dh_j|joint|j)(?P<number>[0-9]+)\.(?P<ext>" + "|".join(FOLDER_EXTENSIONS) + r")",
    re.IGNORECASE,
)
_UTF8_BOM = b"\xef\xbb\xbf"
_HAS_MEMFD = hasattr(os, "memfd_create") and os.path.isdir("/proc/self/fd")
_LEADING_BLANK_RE = re.compile(r"\s*")  # str.isspace(), as numpy and str.split
_HEADER_SPLIT_RE = re.compile(r"[,;\s]+")
_YAML_SUFFIXES = (".yaml", ".yml")


# --------------------------------------------------------------------------- points


def parse_points(data: bytes | str, source: str, *, max_bytes: int = MAX_FILE_BYTES) -> np.ndarray:
    """Parse one recording's text into (N, 3) float64 x, y, z in the file's unit.

    No scaling is done; leading repeated samples are kept.

    Args:
        data: The file content, as bytes (UTF-8) or already decoded text.
        source: File path or upload name, used in error messages.
        max_bytes: Largest accepted size: ``len(data)`` in bytes, or characters for str.

    Returns:
        Contiguous (N, 3) float64 array of x, y, z, in recording order.

    Raises:
        RecordingError: For any input that is not a usable recording (see module doc).
    """
    return parse_points_with_times(data, source, max_bytes=max_bytes)[0]


def parse_points_with_times(
    data: bytes | str, source: str, *, max_bytes: int = MAX_FILE_BYTES
) -> tuple[np.ndarray, np.ndarray | None]:
    """Parse one recording's text into its points and, when it has them, its times.

    A plain take keeps its time column so that a joint log can be aligned to it: the
    first of 4 (``t,x,y,z``) or 8 columns is the time when a header names it as one
    (:data:`TIME_HEADERS`) or when there is no header; it must increase, and stamps in
    nanoseconds (ROS) are converted to seconds (:func:`seconds_from_stamps`).

    Args:
        data: As :func:`parse_points`.
        source: As :func:`parse_points`.
        max_bytes: As :func:`parse_points`.

    Returns:
        (N, 3) points as :func:`parse_points`, and (N,) times (s) or None.

    Raises:
        RecordingError: As :func:`parse_points`.
    """
    _check_size(len(data), max_bytes, source)
    if not isinstance(data, str):
        fast = _arrow_points(data, source)
        if fast is not None:
            return fast
    raw: memoryview | None = None
    if isinstance(data, str):
        text = data
        if "\x00" in text:
            raise RecordingError("binary data (NUL characters), not a text recording", source)
    else:
        data = bytes(data)
        text = _decode(data, source)
        raw = memoryview(data)[len(_UTF8_BOM) if data.startswith(_UTF8_BOM) else 0 :]
    return _parse_text(text.removeprefix("\ufeff"), source, raw)


def read_points_file(path: str | Path, *, max_bytes: int = MAX_FILE_BYTES) -> np.ndarray:
    """Read one point file into (N, 3) float64 x, y, z in the file's unit.

    The size is checked with ``stat`` before anything is read, and only regular files
    are opened (a FIFO or device would block or never end).

    Args:
        path: The file; its string form names it in error messages.
        max_bytes: Largest accepted file size in bytes.

    Returns:
        Contiguous (N, 3) float64 array, as :func:`parse_points`.

    Raises:
        RecordingError: Missing, unreadable, too large or invalid file.
    """
    return read_points_file_with_times(path, max_bytes=max_bytes)[0]


def read_points_file_with_times(
    path: str | Path, *, max_bytes: int = MAX_FILE_BYTES
) -> tuple[np.ndarray, np.ndarray | None]:
    """Read one point file into its points and times (:func:`parse_points_with_times`).

    Raises:
        RecordingError: As :func:`read_points_file`.
    """
    source = str(path)
    path = Path(path)
    info = _stat(path, source)
    if stat.S_ISDIR(info.st_mode):
        raise RecordingError("is a folder, not a point file", source)
    if not stat.S_ISREG(info.st_mode):
        raise RecordingError("not a regular file", source)
    _check_size(info.st_size, max_bytes, source)
    try:
        with path.open("rb") as handle:
            data = handle.read(max_bytes + 1)  # +1: notice a file that grew since stat
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", source) from None
    return parse_points_with_times(data, source, max_bytes=max_bytes)


def leading_repeats(points: np.ndarray) -> int:
    """Count the samples at the start that repeat the first point exactly.

    Args:
        points: (N, 3) points.

    Returns:
        The number of leading samples equal to ``points[0]`` (itself included):
        1 when the second sample already differs, 0 for an empty array.
    """
    if len(points) == 0:
        return 0
    first = points[0]
    index = _first_index(points, lambda block: (block != first).any(axis=1))
    return len(points) if index is None else index


def _arrow_points(data: bytes, source: str) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The common case at the speed of the parse alone: Arrow on the raw bytes, with only
    the file's head decoded (to find a header and the separator). None when anything
    is unusual; :func:`_parse_text` then reads the whole text and names any problem.

    Equivalent to the text path whenever Arrow reads every field as a finite number:
    such content is ASCII, without NUL, and its line ends are ones Arrow and the text
    path count alike. Decoding 50 MB and scanning it for CR costs ~25 % of the parse.
    """
    view = memoryview(data)[len(_UTF8_BOM) if data.startswith(_UTF8_BOM) else 0 :]
    head_bytes = bytes(view[:HEAD_BYTES])
    cut = max(head_bytes.rfind(b"\n"), head_bytes.rfind(b"\r"))
    if cut < 0 and len(view) > HEAD_BYTES:
        return None  # no line end in the head: a huge first line (a flat list, garbage)
    try:
        head = head_bytes[: cut + 1 if len(view) > HEAD_BYTES else None].decode("utf-8")
    except UnicodeDecodeError:
        return None
    has_cr = "\r" in head
    first = _next_content_line(head, 0, 1, has_cr)
    if first is None:
        return None
    start, end, line_no = first
    header = None
    if _is_header(head[start:end]):
        header = head[start:end]
        first = _next_content_line(head, end, line_no, has_cr)
        if first is None:
            return None
        start, end, line_no = first
    separator = _separator(head[start:end])
    n_columns = len(_fields(head[start:end], separator))
    if separator is None or n_columns not in COLUMNS_TO_XYZ:
        return None
    table = _arrow_table(view, line_no - 1, separator, n_columns)
    if table is None:
        return None
    return _points_from_table(table, source, line_no), _time_column(table, header)


def _decode(data: bytes, source: str) -> str:
    if b"\x00" in data:
        raise RecordingError("binary data (NUL bytes), not a text recording", source)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise RecordingError(
            f"not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})", source, line
        ) from None


def _parse_text(
    text: str, source: str, raw: memoryview | None = None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Parse decoded text (BOM removed) into checked (N, 3) points.

    Line ends may be LF, CRLF or CR: lines are found here without normalising the whole
    text (a ``str.replace`` on 40 MB costs ~0.15 s), only the careful path normalises.

    Args:
        text: The text.
        source: For messages.
        raw: The same content as UTF-8 bytes (BOM removed), when the caller has them:
            the fast path then reads them at C speed (see :func:`_fast_table`).
    """
    has_cr = "\r" in text
    first = _next_content_line(text, 0, 1, has_cr)
    if first is None:
        raise RecordingError("empty file: no samples", source)
    start, end, line_no = first
    header = None
    if _is_header(text[start:end]):
        header = text[start:end]
        header_line = line_no
        first = _next_content_line(text, end, line_no, has_cr)
        if first is None:
            raise RecordingError("no samples after the header", source, header_line)
        start, end, line_no = first
    separator = _separator(text[start:end])
    n_columns = len(_fields(text[start:end], separator))
    table = _fast_table(text, start, line_no, separator, raw, n_columns)
    if table is None:
        if has_cr:
            text = text.replace("\r\n", "\n").replace("\r", "\n")
        lines = text.split("\n")[line_no - 1 :]
        table = _careful_table(lines, separator, line_no, source)
    return _points_from_table(table, source, line_no), _time_column(table, header)


def _time_column(table: np.ndarray, header: str | None) -> np.ndarray | None:
    """The sample times of a parsed table (see :func:`parse_points_with_times`), or None."""
    n_rows, n_columns = table.shape
    if n_rows < 2 or n_columns not in TIMED_COLUMNS:
        return None  # x,y,z rows, or one line (a flat list of triples)
    if header is not None:
        names = [f.strip().strip('"').lower() for f in _HEADER_SPLIT_RE.split(header) if f]
        if not names or names[0] not in TIME_HEADERS:
            return None  # the first column is named, and not as a time (a frame number...)
    times = seconds_from_stamps(table[:, 0])
    if not (np.diff(times) > 0).all():
        return None  # not a clock: the points alone are used, as before
    # A copy, never a view: a view of the parsed table would keep all its columns alive.
    return np.array(times, dtype=np.float64, copy=True)


def _next_content_line(
    text: str, pos: int, line_no: int, has_cr: bool
) -> tuple[int, int, int] | None:
    """Find the first non-blank line at or after ``pos``, where line ``line_no`` starts.

    ``pos`` may also be the line end of line ``line_no`` (its ``\n``, ``\r\n`` or ``\r``).

    Returns:
        (start, end, line number) of that line, end at its line end; None if none.
    """
    found = _LEADING_BLANK_RE.match(text, pos)
    content = found.end() if found else pos
    if content >= len(text):
        return None
    line_no += text.count("\n", pos, content)
    start = text.rfind("\n", pos, content) + 1
    end = text.find("\n", content)
    end = len(text) if end < 0 else end
    if has_cr:  # a CR alone ends a line too; CRLF is one line end
        line_no += text.count("\r", pos, content) - text.count("\r\n", pos, content)
        start = max(start, text.rfind("\r", pos, content) + 1)
        cr = text.find("\r", content, end)
        end = end if cr < 0 else cr
    return max(start, pos), end, line_no


def _is_header(line: str) -> bool:
    """A header is a short first line none of whose fields is a number."""
    if len(line) > HEADER_MAX_CHARS:
        return False
    fields = [f for f in _HEADER_SPLIT_RE.split(line) if f]
    return bool(fields) and all(_number(f) is None for f in fields)


def _separator(line: str) -> str | None:
    """Separator of a data line: ``;`` (so decimal commas are caught), ``,``, or whitespace."""
    if ";" in line:
        return ";"
    if "," in line:
        return ","
    return None


def _number(token: str) -> float | None:
    """The value of a numeric field, or None. ASCII only, no ``_`` (``float`` accepts both)."""
    if not token.isascii() or "_" in token:
        return None
    try:
        return float(token)
    except ValueError:
        return None


def _fast_table(
    text: str,
    start: int,
    line_no: int,
    separator: str | None,
    raw: memoryview | None,
    n_columns: int,
) -> np.ndarray | None:
    """Whole-file ``np.loadtxt`` of the data lines (from ``text[start:]``, line ``line_no``).

    numpy's reader runs its chunked C loop only for a file given by path; any Python
    object (``StringIO``, a list of lines) is iterated line by line, ~20 % slower on 1M
    rows. So when the raw bytes are at hand and the platform has anonymous memory files,
    the bytes are written to one and read back by path, skipping the lines before the
    data (text-mode reading gives the same CRLF / CR line ends as ``text``). latin-1 is
    the fastest decoding and cannot fail; the bytes are already known to be UTF-8, and a
    non-ASCII character in a field fails its conversion either way.

    Returns:
        The table, or None when anything is off (the careful path then decides).
    """
    if raw is not None and separator is not None and n_columns in COLUMNS_TO_XYZ:
        table = _arrow_table(raw, line_no - 1, separator, n_columns)
        if table is not None:
            return table
    try:
        if raw is not None and _HAS_MEMFD:
            table = _loadtxt_memfd(raw, line_no - 1, separator)
        else:  # newline=None: universal newlines, as the text-mode file above
            table = np.loadtxt(
                io.StringIO(text[start:], newline=None),
                dtype=np.float64,
                delimiter=separator,
                comments=None,
                ndmin=2,
            )
    except ValueError:
        return None
    if table.size == 0 or not np.isfinite(table).all():
        return None
    return table


def _arrow_table(
    raw: memoryview, skip_lines: int, separator: str, n_columns: int
) -> np.ndarray | None:
    """Parse with Apache Arrow's CSV reader: C++, ~4x numpy's loadtxt, without the GIL.

    Used for single-character separators (Arrow has no "runs of spaces" mode).
    Anything unusual (a text column, an empty field, a ragged row) returns None,
    and the numpy and careful paths decide, so both give the same answers.

    Arrow's own threads are not used (``use_threads=False``): its CPU thread pool torn
    down at interpreter exit aborted 1-3 % of ``dhscope identify`` runs when three ran
    at once ("terminate called without an active exception", exit 134; 2 of 150 runs,
    then 0 of 600 without it). The files of a recording are parsed side by side on
    :func:`_read_all`'s own pool instead, which keeps both cores busy.
    """
    try:
        table = pacsv.read_csv(
            pa.py_buffer(raw),
            read_options=pacsv.ReadOptions(
                skip_rows=skip_lines, autogenerate_column_names=True, use_threads=False
            ),
            parse_options=pacsv.ParseOptions(delimiter=separator, quote_char=False),
            # Every column as a double: Arrow's own inference would take 0x10 as an integer.
            convert_options=pacsv.ConvertOptions(
                column_types={f"f{i}": pa.float64() for i in range(n_columns)}
            ),
        )
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
        return None
    columns = table.columns
    if len(columns) != n_columns or any(c.null_count or c.type != pa.float64() for c in columns):
        return None
    # Column by column, chunk by chunk, into the rows of a (columns, N) array: one
    # contiguous copy of each chunk (ChunkedArray.to_numpy would concatenate the chunks
    # first, and interleaving them into (N, columns) rows is a slow strided copy). Its
    # transpose is the (N, columns) table; the points are then one copy of 3 columns.
    out = np.empty((n_columns, table.num_rows))
    for row, column in zip(out, columns, strict=True):
        at = 0
        for chunk in column.chunks:
            row[at : at + len(chunk)] = chunk.to_numpy(zero_copy_only=False)
            at += len(chunk)
    if out.size == 0 or not np.isfinite(out).all():
        return None
    return out.T


def _loadtxt_memfd(raw: memoryview, skip_lines: int, separator: str | None) -> np.ndarray:
    fd = os.memfd_create("dhscope-points", os.MFD_CLOEXEC)
    try:
        written = 0
        while written < len(raw):
            written += os.write(fd, raw[written:])
        return np.loadtxt(
            f"/proc/self/fd/{fd}",
            dtype=np.float64,
            delimiter=separator,
            comments=None,
            skiprows=skip_lines,
            ndmin=2,
            encoding="latin-1",
        )
    finally:
        os.close(fd)


def _careful_table(
    lines: list[str], separator: str | None, line_no: int, source: str
) -> np.ndarray:
    """Parse ``lines`` (the first is data line ``line_no``), or name the first bad line."""
    first_fields = _fields(lines[0], separator)
    n_columns = len(first_fields)
    rest_blank = all(not line.strip() for line in lines[1:])
    if rest_blank:  # one data line: a flat list of triples, or a single row
        values = [_field_value(f, k, source, line_no) for k, f in enumerate(first_fields, 1)]
        return np.array(values, dtype=np.float64).reshape(1, -1)
    if n_columns not in COLUMNS_TO_XYZ:
        raise RecordingError(_columns_problem(n_columns), source, line_no)
    chunks = []
    for offset in range(0, len(lines), CAREFUL_CHUNK_LINES):
        chunk = lines[offset : offset + CAREFUL_CHUNK_LINES]
        table = _chunk_table(chunk, separator, n_columns)
        if table is None:
            table = _walk_lines(chunk, separator, n_columns, line_no + offset, source)
        chunks.append(table)
    return np.concatenate(chunks)


def _chunk_table(chunk: list[str], separator: str | None, n_columns: int) -> np.ndarray | None:
    if not any(map(str.strip, chunk)):
        return np.empty((0, n_columns))
    try:
        table = np.loadtxt(chunk, dtype=np.float64, delimiter=separator, comments=None, ndmin=2)
    except ValueError:
        return None
    if table.shape[1] != n_columns or not np.isfinite(table).all():
        return None
    return table


def _walk_lines(
    chunk: list[str], separator: str | None, n_columns: int, line_no: int, source: str
) -> np.ndarray:
    """Line-by-line parse of one chunk; raises at the first bad line."""
    rows: list[list[float]] = []
    for index, line in enumerate(chunk):
        if not line.strip():
            continue
        fields = _fields(line, separator)
        if len(fields) != n_columns:
            problem = (
                f"{_count(len(fields), 'value')} but the first row has {n_columns} (ragged rows)"
            )
            if separator is None and ("," in line or ";" in line):
                problem += "; the first row is separated by whitespace"
            raise RecordingError(problem, source, line_no + index)
        rows.append([_field_value(f, k, source, line_no + index) for k, f in enumerate(fields, 1)])
    return np.array(rows, dtype=np.float64).reshape(-1, n_columns)


def _fields(line: str, separator: str | None) -> list[str]:
    if separator is None:
        return line.split()
    return [f.strip() for f in line.split(separator)]


def _field_value(token: str, column: int, source: str, line: int) -> float:
    value = _number(token)
    if value is None:
        if not token:
            problem = f"empty value in column {column}"
        else:
            problem = f"non-numeric value {_shown(token)} in column {column}"
            if "," in token:
                problem += " (decimal comma? use '.' for decimals)"
        raise RecordingError(problem, source, line)
    if not math.isfinite(value):
        raise RecordingError(
            f"value {_shown(token)} in column {column} is not finite", source, line
        )
    return value


def _shown(token: str) -> str:
    if len(token) > SHOWN_TOKEN_CHARS:
        token = token[:SHOWN_TOKEN_CHARS] + "..."
    return repr(token)


def _columns_problem(n_columns: int) -> str:
    return (
        f"{n_columns} columns per row: expected 3 (x,y,z), 4 (t,x,y,z) or 8 (t,x,y,z,qx,qy,qz,qw)"
    )


def _points_from_table(table: np.ndarray, source: str, line_no: int) -> np.ndarray:
    n_rows, n_columns = table.shape
    if n_rows == 1 and n_columns >= MIN_FLAT_VALUES:
        if n_columns % 3:
            raise RecordingError(
                f"one line of {n_columns} values: a flat list of x,y,z triples needs a "
                "multiple of 3",
                source,
                line_no,
            )
        points = table.reshape(-1, 3)
    elif n_columns in COLUMNS_TO_XYZ:
        xyz = COLUMNS_TO_XYZ[n_columns]
        # column_stack, not ascontiguousarray(table[:, xyz]): the same C-ordered copy,
        # 2-3x faster (numpy's strided copy with an inner length of 3 is slow).
        points = (
            table
            if (xyz.start, xyz.stop) == (0, n_columns)
            else np.column_stack([table[:, k] for k in range(xyz.start, xyz.stop)])
        )
    elif n_rows == 1:
        raise RecordingError(
            f"one line of {_count(n_columns, 'value')}: a row needs 3, 4 or 8 columns and a "
            f"flat list of x,y,z triples at least {MIN_FLAT_VALUES} values",
            source,
            line_no,
        )
    else:
        raise RecordingError(_columns_problem(n_columns), source, line_no)
    points = np.ascontiguousarray(points, dtype=np.float64)
    largest = float(np.abs(points).max())
    if largest > MAX_ABS_COORDINATE:
        row = int(np.abs(points).max(axis=1).argmax())
        raise RecordingError(
            f"coordinate {largest:.6g} is beyond {MAX_ABS_COORDINATE:g} (in the file's unit): "
            "not a robot recording",
            source,
            line_no + row if n_rows > 1 else line_no,
        )
    _check_distinct(points, source)
    return points


def _check_distinct(points: np.ndarray, source: str) -> None:
    n = len(points)
    first = points[0]
    second_at = _first_index(points, lambda block: (block != first).any(axis=1))
    if second_at is None:
        if n == 1:
            raise RecordingError(
                f"only 1 sample: need at least {MIN_DISTINCT_POINTS} distinct points", source
            )
        raise RecordingError(f"all {n} samples are the same point: the joint did not move", source)
    second = points[second_at]
    third_at = _first_index(
        points,
        lambda block: (block != first).any(axis=1) & (block != second).any(axis=1),
        start=second_at + 1,
    )
    if third_at is None:
        raise RecordingError(
            f"only 2 distinct points in {n} samples: need at least {MIN_DISTINCT_POINTS}", source
        )


def _first_index(
    points: np.ndarray, mask: Callable[[np.ndarray], np.ndarray], start: int = 0
) -> int | None:
    """Index of the first row (from ``start``) where ``mask`` is true, in growing blocks."""
    n = len(points)
    low, size = start, SEARCH_BLOCK_ROWS
    while low < n:
        high = min(n, low + size)
        hits = mask(points[low:high])
        if hits.any():
            return low + int(hits.argmax())
        low, size = high, size * 4
    return None


# --------------------------------------------------------------------------- folders


def joint_files_in_folder(folder: Path) -> list[Path]:
    """The per-joint files of a folder, in joint order (numeric, not string order).

    Families, in order of preference: ``j1..jN``, ``joint0..`` and ``DH_J0..`` (both
    zero-based), case-insensitive, extensions ``.csv .txt .log .dat``. When several
    families are present the preferred one is used (:func:`read_recording` notes which
    were ignored). Other files are ignored.

    Args:
        folder: The folder.

    Returns:
        Paths ``folder / name``, joint 1 first.

    Raises:
        RecordingError: Not a folder, no per-joint files, or a gap / duplicate in the
            numbering of the chosen family.
    """
    return _folder_files(Path(folder))[0]


def _folder_files(folder: Path) -> tuple[list[Path], str | None]:
    source = str(folder)
    info = _stat(folder, source)
    if not stat.S_ISDIR(info.st_mode):
        raise RecordingError("not a folder", source)
    try:
        with os.scandir(folder) as entries:
            names = sorted(entry.name for entry in entries if _is_file(entry))
    except OSError as exc:
        raise RecordingError(f"cannot list: {exc.strerror or exc}", source) from None
    order, note = _choose_family(names, source)
    files = [folder / names[i] for i in order]
    for file in files:  # a listed file may be a symlink: it must not lead out of the folder
        confined(file, folder, str(file))
    return files, note


def read_folder(
    folder: str | Path,
    *,
    units: UnitsOption = "auto",
    max_bytes: int = MAX_FILE_BYTES,
    marker: str | None = None,
    topic: str | None = None,
) -> Recording:
    """Read a folder by its content (a ``recording.yaml`` in it is read by
    :func:`read_recording`, which calls this otherwise).

    ``topic`` (a bag's pose topic) applies to a folder holding one ROS bag file only.

    * Per-joint files (``j1..jN``, ``joint0..``, ``DH_J0..`` by the number in the name,
      any extension of :data:`FOLDER_EXTENSIONS`) identify like the same files named one
      by one: tracker exports by their format (``marker`` applying to all), plain point
      files as such; one folder holds one kind.
    * Otherwise one take: a single tracker export or a single timed point file
      (``t,x,y,z``), and beside it at most one joint log (a header with ``actual_q_..`` or
      ``position`` columns, or a time column and joint columns that are no point file);
      the take is split by the log as by ``--joint-log``; or else a single ROS bag file.
      Files of other kinds (README, notes, images) are listed in a note.

    Raises:
        RecordingError: Not a folder, nothing of the above, or a family numbered wrongly.
    """
    path = Path(folder)
    source = str(path)
    names = _listed_files(path)
    bags = [n for n in names if is_bag(path / n)]
    if topic is not None:
        if len(bags) != 1:
            raise RecordingError("--topic applies to ROS bags", "--topic")
        return _folder_bag(path, names, bags[0], topic, marker, units)
    try:
        order, note = _choose_family(names, source)
    except RecordingError as no_family:
        if any(_FAMILY_RE.fullmatch(n) for n in names):
            raise  # a family numbered wrongly: its own message
        take = _folder_take(path, names, units, max_bytes, marker)
        if take is not None:
            return take
        if len(bags) == 1:  # a folder holding a ROS 1 bag (and its notes)
            return _folder_bag(path, names, bags[0], None, marker, units)
        raise no_family from None
    files = [path / names[i] for i in order]
    for file in files:  # a listed file may be a symlink: it must not lead out of the folder
        confined(file, path, str(file))
    notes = [note] if note else []
    trackers = [f for f in files if is_tracker_file(f)]
    if trackers and len(trackers) != len(files):
        plain = next(f for f in files if f not in trackers)
        raise RecordingError(
            f"{trackers[0].name} is a tracker export, {plain.name} a plain point file: "
            "one kind of file per folder",
            source,
        )
    if trackers:
        recording = read_tracker_recording(
            files, units=units, marker=marker, max_bytes=max_bytes, decide=decide_units
        )
        return replace(recording, notes=(*notes, *recording.notes))
    if marker is not None:
        raise RecordingError("--marker applies to tracker files (Motive, Vicon, ...)", "--marker")
    return _read_files([str(f) for f in files], units, max_bytes, notes)


def _folder_bag(
    folder: Path,
    names: list[str],
    bag: str,
    topic: str | None,
    marker: str | None,
    units: UnitsOption,
) -> Recording:
    """The one ROS bag file of a folder, the other files listed as skipped."""
    confined(folder / bag, folder, str(folder / bag))
    recording = read_bag(folder / bag, topic=topic, marker=marker, units=units)
    skipped = [n for n in names if n != bag]
    if not skipped:
        return recording
    note = f"{folder.name or folder}: not recordings, skipped: {', '.join(skipped)}"
    return replace(recording, notes=(*recording.notes, note))


def _listed_files(folder: Path) -> list[str]:
    source = str(folder)
    info = _stat(folder, source)
    if not stat.S_ISDIR(info.st_mode):
        raise RecordingError("not a folder", source)
    try:
        with os.scandir(folder) as entries:
            return sorted(e.name for e in entries if _is_file(e) and not e.name.startswith("."))
    except OSError as exc:
        raise RecordingError(f"cannot list: {exc.strerror or exc}", source) from None


def _folder_take(
    folder: Path, names: list[str], units: UnitsOption, max_bytes: int, marker: str | None
) -> Recording | None:
    """One take (and its joint log) in a folder without per-joint files, or None."""
    kinds: dict[str, FileKind] = {}
    for name in names:
        file = folder / name
        if name.rsplit(".", 1)[-1].lower() not in FOLDER_EXTENSIONS:
            kinds[name] = "other"
            continue
        confined(file, folder, str(file))
        if not file.is_file():  # a FIFO or device in the folder: never opened
            kinds[name] = "other"
            continue
        try:
            if is_tracker_file(file):
                kinds[name] = "take"
                continue
        except RecordingError:
            kinds[name] = "other"  # a tracker extension on other content
            continue
        try:
            with file.open("rb") as handle:
                kinds[name] = file_kind(name, handle.read(max_bytes + 1), max_bytes=max_bytes)
        except OSError:
            kinds[name] = "other"
    found = take_and_log(kinds, str(folder), alone=True)
    if found is None:
        return None
    take, log_name = found
    recording = read_recording([folder / take], units=units, max_bytes=max_bytes, marker=marker)
    log = None
    if log_name is not None:
        from dhscope.identify.io.segment import read_joint_log

        log = read_joint_log(folder / log_name, None)
    notes = _take_notes(folder.name or str(folder), kinds, take, log_name)
    return replace(recording, notes=(*notes, *recording.notes), joint_log=log)


def _take_notes(label: str, kinds: dict[str, FileKind], take: str, log: str | None) -> list[str]:
    notes = [f"{label}: one take, {take}" + (f", and its joint log {log}" if log else "")]
    skipped = [n for n in kinds if n not in (take, log)]
    if skipped:
        notes.append(f"{label}: not recordings, skipped: {', '.join(skipped)}")
    return notes


def take_and_log(
    kinds: dict[str, FileKind], where: str, *, alone: bool
) -> tuple[str, str | None] | None:
    """The take and its joint log among files classified by :func:`file_kind`, or None.

    One take and at most one joint log. A tracker export is a take by itself; a timed
    point file is one when a joint log is beside it, or with ``alone`` (a folder's only
    recording); by itself among uploads it stays one joint's recording, as before.

    Raises:
        RecordingError: Several takes beside a joint log, or several joint logs.
    """
    takes = [n for n, k in kinds.items() if k in ("take", "timed")]
    logs = [n for n, k in kinds.items() if k == "log"]
    if len(takes) > 1 and logs:
        raise RecordingError(
            f"{len(takes)} takes ({', '.join(takes)}) beside the joint log {logs[0]}: "
            "give one take",
            where,
        )
    if len(logs) > 1 and len(takes) == 1:
        raise RecordingError(f"{len(logs)} joint logs ({', '.join(logs)}): give one", where)
    if len(takes) != 1 or len(logs) > 1:
        return None
    take = takes[0]
    if kinds[take] == "take" or logs or alone:
        return take, logs[0] if logs else None
    return None


FileKind = Literal["take", "timed", "points", "log", "other"]
"""What a file is, by its content (:func:`file_kind`)."""


def file_kind(name: str, data: bytes, *, max_bytes: int = MAX_FILE_BYTES) -> FileKind:
    """What a file among others (a folder's, a zip's, the uploads') is, by its content.

    ``take``: a tracker export (Motive, Vicon, QTM, TRC, C3D, binary); ``timed``: a point
    file with a time column (``t,x,y,z``: a take when a joint log is beside it);
    ``points``: a point file without times; ``log``: a joint log (a header with
    :data:`JOINT_LOG_COLUMNS`, or a time column and joint columns that are no point file,
    as ``t,q1,q2,q3``); ``other``: anything else (README, notes, images).
    """
    if sniff_bytes(data[:SNIFF_BYTES], name) is not None:
        return "take"
    try:
        first = data[:HEADER_MAX_CHARS].decode("utf-8-sig").lstrip().split("\n", 1)[0]
    except UnicodeDecodeError:
        first = ""  # binary, or a character cut at the head's end: the parse decides
    first = first.strip()
    lower = first.lower()
    header = _is_header(first)
    if header and any(word in lower for word in JOINT_LOG_COLUMNS):
        return "log"
    fields = [f.strip('"') for f in _HEADER_SPLIT_RE.split(lower) if f]
    try:
        _, times = parse_points_with_times(data, name, max_bytes=max_bytes)
    except RecordingError:
        timed = header and bool(set(fields) & TIME_HEADERS) and len(fields) > 1
        return "log" if timed else "other"
    if times is None:
        return "points"
    if header and not _names_xyz(fields[1:4]):
        return "log"  # a time column and three joints (t,q1,q2,q3): no point file
    return "timed"


def _names_xyz(fields: Sequence[str]) -> bool:
    """Header fields naming x, y and z, in that order (``x``, ``pos_x``, ``X (mm)``)."""
    if len(fields) != 3:
        return False
    return all(
        re.search(rf"(^|[^a-z]){axis}([^a-z]|$)", field) is not None
        for axis, field in zip("xyz", fields, strict=True)
    )


def _is_file(entry: os.DirEntry[str]) -> bool:
    try:
        return entry.is_file()
    except OSError:
        return False


def _choose_family(names: Sequence[str], where: str) -> tuple[list[int], str | None]:
    """Pick the per-joint files among ``names``.

    Returns:
        Indexes into ``names`` in joint order, and a note when other families were ignored.
    """
    bases = dict(FAMILIES)
    members: dict[str, list[tuple[int, int]]] = {prefix: [] for prefix in bases}
    for index, name in enumerate(names):
        found = _FAMILY_RE.fullmatch(name)
        if found:
            prefix = found["prefix"].lower()
            members[prefix].append((int(found["number"]) - bases[prefix] + 1, index))
    present = [prefix for prefix, _ in FAMILIES if members[prefix]]
    if not present:
        raise RecordingError(
            "no joint recordings found: expected j1.csv.., joint0.log.., DH_J0.txt.. "
            "(any format dhscope reads: .csv .txt .tsv .trc .c3d .parquet .npy ...), "
            "a recording.yaml, one take (with its joint log) or a ROS bag",
            where,
        )
    prefix = present[0]
    chosen = sorted(members[prefix])
    if chosen[0][0] < 1:
        raise RecordingError(
            f"{names[chosen[0][1]]}: {prefix} files are numbered from {prefix}{bases[prefix]}",
            where,
        )
    for (joint_a, a), (joint_b, b) in itertools.pairwise(chosen):
        if joint_a == joint_b:
            raise RecordingError(f"{names[a]} and {names[b]} are both joint {joint_a}", where)
    if len(chosen) > MAX_JOINTS:
        raise RecordingError(f"{len(chosen)} joint files: at most {MAX_JOINTS} joints", where)
    for expected, (joint, index) in enumerate(chosen, 1):
        if joint != expected:
            wanted = f"{prefix}{expected - 1 + bases[prefix]}"
            raise RecordingError(
                f"no file for joint {expected} ({wanted}.*) before {names[index]}", where
            )
    order = [index for _, index in chosen]
    note = None
    if len(present) > 1:
        ignored = [_span(names, [i for _, i in sorted(members[p])]) for p in present[1:]]
        label = Path(where).name or where
        note = f"{label}: used {_span(names, order)}; ignored {', '.join(ignored)}"
    return order, note


def _span(names: Sequence[str], order: Sequence[int]) -> str:
    if len(order) == 1:
        return names[order[0]]
    return f"{names[order[0]]}..{names[order[-1]]} ({len(order)} files)"


# --------------------------------------------------------------------------- units


def decide_units(arrays: Sequence[np.ndarray], units: UnitsOption) -> tuple[LengthUnit, str]:
    """Decide the length unit of a recording's point files (one unit for all joints).

    Args:
        arrays: Points of every joint, in the files' unit.
        units: ``auto`` decides from the largest absolute coordinate (above
            :data:`AUTO_MM_ABOVE` means mm); ``m`` or ``mm`` force it.

    Returns:
        The unit and a one-line note saying what was decided and why.

    Raises:
        RecordingError: Unknown option, or no points to decide from.
    """
    _check_units_option(units)
    if not arrays or all(len(a) == 0 for a in arrays):
        raise RecordingError("no points to decide the unit from", "units")
    largest = max(float(max(a.max(), -a.min())) for a in arrays if len(a))
    if units != "auto":
        return units, f"units: {units} (given; largest coordinate {largest:.4g})"
    if largest > AUTO_MM_ABOVE:
        return "mm", f"units: auto chose mm (largest coordinate {largest:.4g})"
    note = f"units: auto chose m (largest coordinate {largest:.4g})"
    if largest > WORKSPACE_MAX_M:
        note += f"; uncertain above {WORKSPACE_MAX_M:g} m: pass units to be sure"
    return "m", note


def _check_units_option(units: str) -> None:
    if units not in ("auto", "m", "mm"):
        raise RecordingError(f"units must be auto, m or mm, not {units!r}", "units")


def _resolve_units(
    arrays: Sequence[np.ndarray], units: UnitsOption, declared: LengthUnit | None, where: str
) -> tuple[LengthUnit, str]:
    if declared is None:
        return decide_units(arrays, units)
    if units == "auto":
        return declared, f"units: {declared} (from {where})"
    unit, note = decide_units(arrays, units)
    if unit != declared:
        note += f"; overrides units: {declared} in {where}"
    return unit, note


# --------------------------------------------------------------------------- recordings


def read_recording(
    sources: Sequence[str | Path],
    *,
    units: UnitsOption = "auto",
    max_bytes: int = MAX_FILE_BYTES,
    marker: str | None = None,
    topic: str | None = None,
) -> Recording:
    """Read a recording given as the CLI's SOURCE... arguments.

    Args:
        sources: One folder (per-joint files in any format read, a ``recording.yaml``
            inside it, or one take with its joint log: :func:`read_folder`), one
            ``recording.yaml`` (any ``.yaml``/``.yml`` path), one ROS bag
            (:mod:`identify.formats.rosbag`), or point files in joint order.
        units: Unit of the point files (``auto`` decides; a ``units`` key in the yaml is
            used when this is ``auto``).
        max_bytes: Largest accepted point file, in bytes.
        marker: Tracker files (:mod:`identify.formats`): the marker or rigid body; a
            bag's ``/tf``: the child frame.
        topic: A ROS bag: its pose topic (None: its only pose-like topic).

    Returns:
        The recording, points in metres.

    Raises:
        RecordingError: Anything that makes the recording unusable.
    """
    _check_units_option(units)
    if isinstance(sources, str | Path):
        sources = [sources]
    if not sources:
        raise RecordingError("no recording given: pass a folder, a recording.yaml or files")
    notes: list[str] = []
    if len(sources) == 1:
        path = Path(sources[0])
        info = _stat(path, str(sources[0]))
        if is_bag(path):  # a ROS 1 .bag, a ROS 2 bag folder or its .db3 / .mcap
            return read_bag(path, topic=topic, marker=marker, units=units)
        if stat.S_ISDIR(info.st_mode):
            for name in YAML_NAMES:
                if (path / name).is_file() and topic is None:
                    confined(path / name, path, str(path / name))  # no link out of the folder
                    return _recording_from_yaml_file(path / name, units, max_bytes)
            return read_folder(path, units=units, max_bytes=max_bytes, marker=marker, topic=topic)
        if topic is not None:
            raise RecordingError("--topic applies to ROS bags", "--topic")
        if path.suffix.lower() in _YAML_SUFFIXES:
            return _recording_from_yaml_file(path, units, max_bytes)
    if topic is not None:
        raise RecordingError("--topic applies to a ROS bag, given alone", "--topic")
    for source in sources:
        path = Path(source)
        if is_bag(path):
            raise RecordingError("a ROS bag must be the only source given", str(source))
        if path.is_dir():
            raise RecordingError("a folder must be the only source given", str(source))
        if path.suffix.lower() in _YAML_SUFFIXES:
            raise RecordingError("a recording.yaml must be the only source given", str(source))
    if any(is_tracker_file(s) for s in sources):  # Motive, Vicon, QTM, TRC, C3D, binary
        return read_tracker_recording(
            sources, units=units, marker=marker, max_bytes=max_bytes, decide=decide_units
        )
    if marker is not None:
        raise RecordingError("--marker applies to tracker files (Motive, Vicon, ...)", "--marker")
    return _read_files([str(s) for s in sources], units, max_bytes, notes)


def recording_from_uploads(
    files: Sequence[tuple[str, bytes]],
    *,
    units: UnitsOption = "auto",
    max_bytes: int = MAX_FILE_BYTES,
    marker: str | None = None,
    topic: str | None = None,
) -> Recording:
    """Build a recording from uploaded ``(name, content)`` pairs.

    Joint order comes from the names, by the same families as folders (any folder part
    of a name is dropped). A ``recording.yaml`` (or a single ``.yaml``/``.yml``) among the
    uploads describes the recording; its ``file`` entries are matched by file name. A
    ROS bag (or the files of a ROS 2 bag folder) is read as :func:`read_recording` reads
    it; two files that are a take and its joint log (:func:`take_and_log`) are the take,
    split by the log once the joints are known.

    Args:
        files: Uploaded names and contents.
        units: As :func:`read_recording`.
        max_bytes: Largest accepted upload, in bytes.
        marker: As :func:`read_recording`.
        topic: As :func:`read_recording`.

    Returns:
        The recording, points in metres.

    Raises:
        RecordingError: Anything that makes the recording unusable.
    """
    _check_units_option(units)
    if not files:
        raise RecordingError("no files uploaded", "upload")
    names = [_upload_name(name) for name, _ in files]
    if bag_uploads(files):  # a ROS bag, or a ROS 2 bag folder's files (a zip of it)
        return read_bag_uploads(files, topic=topic, marker=marker, units=units, max_bytes=max_bytes)
    if len(files) == TAKE_WITH_LOG_FILES:
        take = _take_upload(files, names, units, max_bytes, marker)
        if take is not None:
            return take
    if tracker_uploads(files):  # Motive, Vicon, QTM, TRC, C3D, binary
        return recording_from_tracker_uploads(
            [(n, c) for n, (_, c) in zip(names, files, strict=True)],
            units=units,
            marker=marker,
            max_bytes=max_bytes,
            decide=decide_units,
        )
    if marker is not None or topic is not None:
        flag = "--marker" if marker is not None else "--topic"
        raise RecordingError(f"{flag} applies to tracker files and ROS bags", flag)
    contents: dict[str, bytes] = {}
    for name, (_, content) in zip(names, files, strict=True):
        if name in contents:
            raise RecordingError("uploaded twice", name)
        contents[name] = content
    yamls = [n for n in names if n.lower().endswith(_YAML_SUFFIXES)]
    if len(yamls) > 1:
        raise RecordingError("more than one yaml uploaded: " + ", ".join(yamls), "upload")
    if yamls:
        source = yamls[0]
        spec = _parse_yaml(contents[source], source)
        if spec.take is not None:
            raise RecordingError(
                "a continuous take with its recording.yaml is read from its folder; "
                "upload the take alone",
                source,
                spec.take.line,
            )
        arrays, paths = [], []
        lowered = {n.lower(): n for n in names}
        for entry in spec.files:
            name = PurePosixPath(entry.file.replace("\\", "/")).name
            match = name if name in contents else lowered.get(name.lower())
            if match is None:
                raise RecordingError(
                    f"joint {entry.joint}: file {entry.file} was not uploaded", source, entry.line
                )
            arrays.append(parse_points(contents[match], match, max_bytes=max_bytes))
            paths.append(match)
        return _assemble(arrays, paths, units, spec.notes, spec, source)
    order, note = _choose_family(names, "upload")
    parsed = [
        parse_points_with_times(contents[names[i]], names[i], max_bytes=max_bytes) for i in order
    ]
    return _assemble(
        [p for p, _ in parsed],
        [names[i] for i in order],
        units,
        [note] if note else [],
        times=[t for _, t in parsed],
    )


def is_take_upload(files: Sequence[tuple[str, bytes]]) -> bool:
    """Whether uploads are one continuous take, to split into the robot's joints: a ROS
    bag (or a ROS 2 bag folder's files), one tracker export, or a take and its joint log
    (:func:`take_and_log`). The viewer offers every robot for one, as the CLI splits it.
    """
    if not files:
        return False
    if bag_uploads(files):
        return True
    if len(files) == 1:
        return bool(tracker_uploads(files))
    if len(files) != TAKE_WITH_LOG_FILES:
        return False
    try:
        kinds = {_upload_name(n): file_kind(_upload_name(n), c) for n, c in files}
        found = take_and_log(kinds, "upload", alone=False)
    except RecordingError:
        return False  # read when identified, which names the problem
    return found is not None and found[1] is not None


def names_a_joint(name: str) -> bool:
    """Whether a file name numbers a joint (``j1.csv``, ``joint0.trc``, ``DH_J0.txt``): such
    a file is meant as a recording, and is refused rather than skipped when it is none."""
    return _FAMILY_RE.fullmatch(_upload_name(name)) is not None


def is_recording_content(name: str, data: bytes, *, max_bytes: int = MAX_FILE_BYTES) -> bool:
    """Whether a file among others (a zip's) is a recording or a part of one, by content:
    a point file, a tracker export, a joint log, a ROS bag, a yaml; or named as a joint
    (then its problems are said, not skipped). README, notes and images are not."""
    if names_a_joint(name) or name.lower().endswith(_YAML_SUFFIXES):
        return True
    if bag_suffix(data[:16]) is not None:
        return True
    try:
        return file_kind(_upload_name(name), data, max_bytes=max_bytes) != "other"
    except RecordingError:
        return True  # over the limit: the check that follows says so


TAKE_WITH_LOG_FILES = 2
"""Uploads that may be a take and its joint log: only then is each file's kind read
first (:func:`file_kind` parses it), so per-joint uploads are parsed once."""


def _take_upload(
    files: Sequence[tuple[str, bytes]],
    names: list[str],
    units: UnitsOption,
    max_bytes: int,
    marker: str | None,
) -> Recording | None:
    """Uploads that are a take and its joint log, as one take with its log; else None."""
    contents = dict(zip(names, (c for _, c in files), strict=True))
    kinds = {n: file_kind(n, contents[n], max_bytes=max_bytes) for n in names}
    found = take_and_log(kinds, "upload", alone=False)
    if found is None:
        return None
    take, log_name = found
    if log_name is None:
        return None  # a tracker take alone: read by the tracker path
    if kinds[take] == "take":
        recording = recording_from_tracker_uploads(
            [(take, contents[take])],
            units=units,
            marker=marker,
            max_bytes=max_bytes,
            decide=decide_units,
        )
    else:
        points, times = parse_points_with_times(contents[take], take, max_bytes=max_bytes)
        recording = _assemble([points], [take], units, [], times=[times])
    from dhscope.identify.io.segment import parse_joint_log

    log = parse_joint_log(
        _decode(contents[log_name], log_name).removeprefix("\ufeff"), log_name, None
    )
    notes = _take_notes("upload", kinds, take, log_name)
    return replace(recording, notes=(*notes, *recording.notes), joint_log=log)


def _upload_name(name: str) -> str:
    return name.replace("\\", "/").rsplit("/", 1)[-1]


def _read_files(
    sources: list[str], units: UnitsOption, max_bytes: int, notes: list[str]
) -> Recording:
    if len(sources) > MAX_JOINTS:
        raise RecordingError(f"{len(sources)} files: at most {MAX_JOINTS} joints", "sources")
    parsed = _read_all(sources, max_bytes)
    arrays, times = [p for p, _ in parsed], [t for _, t in parsed]
    # 8-column pose files also carry the end effector's rotation: keep it.
    return with_pose_orientations(_assemble(arrays, sources, units, notes, times=times))


def _read_all(
    sources: Sequence[str | Path], max_bytes: int
) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Read point files with their time columns, several at once when they are large
    (see :func:`_arrow_table`)."""
    return read_side_by_side(partial(read_points_file_with_times, max_bytes=max_bytes), sources)


def _assemble(
    arrays: list[np.ndarray],
    sources: list[str],
    units: UnitsOption,
    notes: list[str],
    spec: YamlSpec | None = None,
    yaml_source: str = "",
    *,
    times: Sequence[np.ndarray | None] | None = None,
) -> Recording:
    declared = spec.units if spec else None
    times = list(times) if times is not None else [None] * len(arrays)
    unit, unit_note = _resolve_units(arrays, units, declared, Path(yaml_source).name)
    names = [m.name for m in spec.meta] if spec else [f"j{i}" for i in range(1, len(arrays) + 1)]
    notes = list(notes)
    joints = []
    for points, source, name, stamps in zip(arrays, sources, names, times, strict=True):
        repeats = leading_repeats(points)
        if repeats >= NOTE_REPEATS_FROM:
            notes.append(f"{_upload_name(source)}: first {repeats} samples repeat the same point")
        metres = points / MM_PER_M if unit == "mm" else points
        joints.append(JointRecording(points=metres, source=source, name=name, times=stamps))
    return Recording(
        joints=tuple(joints),
        unit=unit,
        unit_note=unit_note,
        meta=tuple(spec.meta) if spec else None,
        tracked_point=spec.tracked_point if spec else None,
        tracked_offsets=dict(spec.tracked_offsets) if spec else {},
        end_link=spec.end_link if spec else None,
        robot=spec.robot if spec else None,
        notes=tuple(notes),
    )


# --------------------------------------------------------------------------- recording.yaml


def _recording_from_yaml_file(path: Path, units: UnitsOption, max_bytes: int) -> Recording:
    source = str(path)
    info = _stat(path, source)
    if not stat.S_ISREG(info.st_mode):
        raise RecordingError("not a regular file", source)
    limit = min(max_bytes, MAX_YAML_BYTES)
    _check_size(info.st_size, limit, source)
    try:
        with path.open("rb") as handle:
            data = handle.read(limit + 1)
    except OSError as exc:
        raise RecordingError(f"cannot read: {exc.strerror or exc}", source) from None
    spec = _parse_yaml(data, source, limit)
    folder = path.parent
    try:
        root = folder.resolve(strict=True)
    except OSError as exc:
        raise RecordingError(f"cannot resolve its folder: {exc.strerror or exc}", source) from None
    arrays, paths = [], []
    if spec.take is not None:  # one continuous take: read as any take, told by the yaml
        target = folder / spec.take.file.replace("\\", "/")
        if not target.resolve().is_relative_to(root) or not target.is_file():
            raise RecordingError(
                f"take: file {spec.take.file} is not a file in the yaml's folder",
                source,
                spec.take.line,
            )
        take = read_recording(
            [target], units=units if units != "auto" else spec.units or "auto", max_bytes=max_bytes
        )
        return replace(
            take,
            meta=tuple(spec.meta),
            tracked_point=spec.tracked_point,
            tracked_offsets=dict(spec.tracked_offsets),
            end_link=spec.end_link,
            robot=spec.robot,
            take_order=spec.take_order,
            notes=(*spec.notes, *take.notes),
        )
    for entry in spec.files:
        target = folder / entry.file.replace("\\", "/")
        try:
            inside = target.resolve().is_relative_to(root)
        except (OSError, RuntimeError):  # RuntimeError: symlink loop
            inside = False
        if not inside:
            raise RecordingError(
                f"joint {entry.joint}: file {entry.file} is outside the yaml's folder",
                source,
                entry.line,
            )
        if not target.exists():
            raise RecordingError(
                f"joint {entry.joint}: file {entry.file} does not exist", source, entry.line
            )
        arrays.append(read_points_file(target, max_bytes=max_bytes))
        paths.append(str(target))
    return _assemble(arrays, paths, units, spec.notes, spec, source)


def _parse_yaml(data: bytes, source: str, limit: int = MAX_YAML_BYTES) -> YamlSpec:
    """Check a ``recording.yaml`` (content) into a spec (:mod:`identify.recording_yaml`)."""
    from dhscope.identify.io.recording_yaml import parse_recording_yaml

    _check_size(len(data), limit, source)
    return parse_recording_yaml(_decode(data, source).removeprefix("\ufeff"), source)


# --------------------------------------------------------------------------- helpers


def _stat(path: Path, source: str) -> os.stat_result:
    try:
        return path.stat()
    except FileNotFoundError:
        raise RecordingError("does not exist", source) from None
    except (OSError, ValueError) as exc:  # ValueError: embedded NUL in the path
        raise RecordingError(
            f"cannot read: {getattr(exc, 'strerror', None) or exc}", source
        ) from None


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _check_size(n_bytes: int, limit: int, source: str) -> None:
    if n_bytes > limit:
        raise RecordingError(f"{n_bytes:,} bytes is over the limit of {limit:,} bytes", source)


__all__ = [
    "MAX_ABS_COORDINATE",
    "MAX_FILE_BYTES",
    "MAX_JOINTS",
    "MIN_DISTINCT_POINTS",
    "UnitsOption",
    "decide_units",
    "file_kind",
    "is_recording_content",
    "is_take_upload",
    "joint_files_in_folder",
    "leading_repeats",
    "names_a_joint",
    "parse_points",
    "parse_points_with_times",
    "read_folder",
    "read_points_file",
    "read_points_file_with_times",
    "read_recording",
    "recording_from_uploads",
    "seconds_from_stamps",
    "take_and_log",
]
