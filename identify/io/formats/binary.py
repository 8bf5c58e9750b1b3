"""Binary recordings for large takes: Apache Parquet, Feather (Arrow IPC) and NumPy .npy.

Columns (Parquet, Feather), case-insensitive: ``x, y, z`` with optional ``t`` / ``time``
and ``qx, qy, qz, qw``; or per marker ``NAME_x, NAME_y, NAME_z`` (also ``NAME.x``,
``NAME:X``, ``NAME X``) with optional ``NAME_qx..NAME_qw``. The schema metadata key
``units`` (``m``, ``mm``, ``cm``) declares the unit. ``.npy``: a 2-D float array of 3
(``x,y,z``), 4 (``t,x,y,z``) or 8 (``t,x,y,z,qx,qy,qz,qw``) columns, the same rows as
the text files; no unit (decided from the magnitudes, or ``--units``). Pickled
objects are refused (a hostile .npy could run code).
"""

from __future__ import annotations

import io
import re
import tokenize
from pathlib import Path

import numpy as np
import pyarrow as pa

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats.budget import check_decoded
from dhscope.identify.io.formats.ipc_rows import IPC_MAGIC, IpcFooterError, declared_rows
from dhscope.identify.io.formats.take import Take, unit_from_word

_COLUMN_RE = re.compile(r"^(?P<name>.*?)[ _.:]?(?P<axis>qx|qy|qz|qw|x|y|z)$", re.IGNORECASE)
_TIME_NAMES = ("t", "time", "time (seconds)", "timestamp", "time_s")


def read_npy(data: bytes | Path, source: str) -> Take:
    """Parse a .npy array (bytes, or the file itself), no pickles.

    The header is read and checked first (a 2-D numeric array of 3, 4 or 8 columns
    whose declared data the file really holds, within the decoding budget of
    :mod:`.budget`): a header claiming 1e12 rows or a negative shape is refused
    before anything is allocated.
    """
    _check_npy_header(data, source)
    try:
        if isinstance(data, bytes):
            array = np.load(io.BytesIO(data), allow_pickle=False)
        else:  # mapped: the one copy below reads the file's pages directly
            array = np.load(data, mmap_mode="r", allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise RecordingError(f"not a readable .npy array ({exc})", source) from None
    columns = _transposed(array)
    xyz = columns[0:3].T if array.shape[1] == 3 else columns[1:4].T
    times = None if array.shape[1] == 3 else columns[0]
    rotations = {"points": columns[4:8].T} if array.shape[1] == 8 else {}
    return Take(
        source=source,
        format="npy",
        markers={"points": xyz},
        times=times,
        rotations=rotations,
        rigid_bodies=("points",) if rotations else (),
    )


NPY_HEADER_ERRORS: tuple[type[BaseException], ...] = (
    ValueError,
    TypeError,
    KeyError,
    OverflowError,
    OSError,
    EOFError,
    SyntaxError,
    RecursionError,
    tokenize.TokenError,
)
"""What numpy's header parser raises on a damaged header (it tokenizes the header's
Python literal: an unterminated one is a ``TokenError``, a NUL a ``SyntaxError``)."""


def _check_npy_header(data: bytes | Path, source: str) -> None:
    """Refuse a .npy whose header is malformed, not a 3/4/8-column numeric table, or
    declares more data than the file holds or than its size may decode to."""
    try:
        with io.BytesIO(data) if isinstance(data, bytes) else open(data, "rb") as handle:
            version = np.lib.format.read_magic(handle)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
            else:
                shape, _, dtype = np.lib.format.read_array_header_2_0(handle)
            data_offset = handle.tell()
            file_bytes = handle.seek(0, io.SEEK_END)
    except NPY_HEADER_ERRORS as exc:
        raise RecordingError(f"not a readable .npy array ({_one_line(exc)})", source) from None
    if dtype.hasobject or dtype.kind not in "fiu" or len(shape) != 2 or shape[1] not in (3, 4, 8):
        raise RecordingError(
            f".npy must be a 2-D numeric array of 3, 4 or 8 columns, not {dtype} {shape}",
            source,
        )
    rows, cols = shape
    if rows < 0:
        raise RecordingError(f".npy header declares a negative shape {shape}", source)
    held = (file_bytes - data_offset) // max(dtype.itemsize * cols, 1)
    if rows > held:
        raise RecordingError(
            f".npy header declares {rows} rows, the file holds {held}: truncated or damaged",
            source,
        )
    check_decoded(rows * cols * 8, file_bytes, source, f"{rows} rows of {cols} columns")


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line, cut to a readable length."""
    text = " ".join(str(exc).split())
    return text if len(text) <= 120 else text[:117] + "..."


NPY_BLOCK_ROWS = 16384
"""Rows transposed at a time: a block's 4 columns (512 KiB) stay in cache while its
rows are written, ~1.6x faster than numpy's whole-array transposing copy."""


def _transposed(array: np.ndarray) -> np.ndarray:
    """(k, N) contiguous float64 rows of an (N, k) array, in one blocked copy.

    The file's (N, 4) layout would stride every later pass over 32 bytes a sample,
    and selecting the marker (span, gaps) would copy it twice more.
    """
    out = np.empty((array.shape[1], array.shape[0]))
    for start in range(0, array.shape[0], NPY_BLOCK_ROWS):
        out[:, start : start + NPY_BLOCK_ROWS] = array[start : start + NPY_BLOCK_ROWS].T
    return out


def read_arrow_table(data: bytes | Path, source: str, kind: str) -> Take:
    """Parse a Parquet or Feather file (bytes, or the file itself: memory-mapped).

    Only the columns used (time, positions, quaternions) are decoded: the schema is
    read first, so a wide export (many markers, residual and status columns) costs
    what its tracked marker costs. Arrow's own thread pools are not used (see
    :func:`_read_columns`); the files of a recording are read side by side on the
    readers' pool instead (:func:`identify.formats.read_tracker_recording`).
    """
    where = pa.BufferReader(data) if isinstance(data, bytes) else str(data)
    schema = _schema(where, source, kind, mapped=not isinstance(data, bytes))
    groups: dict[str, dict[str, str]] = {}
    time_column = None
    for column in schema.names:
        if column.strip().lower() in _TIME_NAMES:
            time_column = column
            continue
        match = _COLUMN_RE.match(column.strip())
        if match:
            groups.setdefault(match["name"], {})[match["axis"].lower()] = column
    wanted = {n: cols for n, cols in groups.items() if all(a in cols for a in "xyz")}
    if not wanted:
        raise RecordingError(
            f"{kind} file without x, y, z columns (has: {', '.join(schema.names[:12])})",
            source,
        )
    used = [time_column] if time_column is not None else []
    for cols in wanted.values():
        used += [cols[a] for a in ("x", "y", "z", "qx", "qy", "qz", "qw") if a in cols]
    for column in used:  # before decoding: a text column can decode to any size
        index = schema.get_field_index(column)
        if index < 0:
            raise RecordingError(f"column {column!r} appears more than once", source)
        field_type = schema.field(index).type
        if pa.types.is_dictionary(field_type):
            field_type = field_type.value_type
        numeric = pa.types.is_integer(field_type) or pa.types.is_floating(field_type)
        if not (numeric or pa.types.is_null(field_type)):  # null: a marker never seen
            raise RecordingError(f"column {column!r} is not numeric ({field_type})", source)
    _check_rows(data, source, kind, len(used))
    if isinstance(where, pa.BufferReader):
        where.seek(0)  # the schema read moved it
    table = _read_columns(where, source, kind, used, mapped=not isinstance(data, bytes))
    markers, rotations = {}, {}
    for name, cols in wanted.items():
        label = name or "points"
        # (3, N) contiguous, viewed as (N, 3): every later pass runs on long rows.
        markers[label] = _stacked(table, [cols[a] for a in "xyz"], source).T
        if all(q in cols for q in ("qx", "qy", "qz", "qw")):
            rotations[label] = _stacked(
                table, [cols[q] for q in ("qx", "qy", "qz", "qw")], source
            ).T
    meta = schema.metadata or {}
    unit = meta.get(b"units") or meta.get(b"length_unit")
    return Take(
        source=source,
        format=kind,
        markers=markers,
        times=None if time_column is None else _column(table, time_column, source),
        rotations=rotations,
        rigid_bodies=tuple(rotations),
        unit=unit_from_word(_text(unit, source), source, "metadata 'units'") if unit else None,
        unit_where="the schema metadata 'units'",
    )


def _text(value: bytes, source: str) -> str:
    """A metadata value as text; refused when it is not UTF-8."""
    try:
        return value.decode("utf-8")
    except UnicodeDecodeError:
        raise RecordingError("schema metadata 'units' is not UTF-8 text", source) from None


def _check_rows(data: bytes | Path, source: str, kind: str, columns: int) -> None:
    """Refuse a file whose declared rows would decode past its budget (:mod:`.budget`),
    read from the Parquet footer's row groups or the Feather footer's record batches
    before any column is decoded. Feather v1 stores its columns uncompressed: they
    cannot decode to more than the file holds."""
    import pyarrow.parquet as pq

    size = len(data) if isinstance(data, bytes) else data.stat().st_size
    try:
        if kind == "parquet":
            where = pa.BufferReader(data) if isinstance(data, bytes) else str(data)
            meta = pq.read_metadata(where)
            rows = sum(meta.row_group(i).num_rows for i in range(meta.num_row_groups))
        else:
            with io.BytesIO(data) if isinstance(data, bytes) else open(data, "rb") as handle:
                if handle.read(len(IPC_MAGIC)) != IPC_MAGIC:
                    return  # Feather v1
                rows = declared_rows(handle)
    except IpcFooterError as exc:
        raise RecordingError(f"not a readable {kind} file ({exc})", source) from None
    except (pa.ArrowException, OSError) as exc:
        raise RecordingError(f"not a readable {kind} file ({_one_line(exc)})", source) from None
    check_decoded(rows * columns * 8, size, source, f"{rows} rows of {columns} columns")


def _schema(where: pa.BufferReader | str, source: str, kind: str, *, mapped: bool) -> pa.Schema:
    """The file's schema (column names and metadata), without decoding any column."""
    import pyarrow.parquet as pq  # imported here: most runs read no binary file

    try:
        if kind == "parquet":
            return pq.read_schema(where, memory_map=mapped)
        try:  # Feather v2 is an Arrow IPC file: its footer holds the schema
            if isinstance(where, str):
                with pa.memory_map(where) as mapped_file:
                    return pa.ipc.open_file(mapped_file).schema
            return pa.ipc.open_file(where).schema
        except pa.ArrowInvalid:  # Feather v1 (no IPC footer): read it whole
            if isinstance(where, pa.BufferReader):
                where.seek(0)
            return _read_columns(where, source, kind, None, mapped=mapped).schema
    except (pa.ArrowException, OSError) as exc:
        raise RecordingError(f"not a readable {kind} file ({exc})", source) from None


def _read_columns(
    where: pa.BufferReader | str,
    source: str,
    kind: str,
    columns: list[str] | None,
    *,
    mapped: bool,
) -> pa.Table:
    """Decode the given columns on this thread.

    ``use_threads=False``: as the CSV readers, no Arrow CPU thread pool (torn down at
    interpreter exit it aborted some runs). ``pre_buffer=False``: pre-buffering
    issues its reads on Arrow's I/O thread pool; on a memory-mapped file it saves
    nothing (the pages are already addressable), and it was no faster on bytes.
    """
    import pyarrow.feather as feather
    import pyarrow.parquet as pq

    try:
        if kind == "parquet":
            return pq.read_table(
                where, columns=columns, memory_map=mapped, use_threads=False, pre_buffer=False
            )
        return feather.read_table(where, columns=columns, memory_map=mapped, use_threads=False)
    except (pa.ArrowException, OSError) as exc:
        raise RecordingError(f"not a readable {kind} file ({exc})", source) from None


def _column(table: pa.Table, column: str, source: str) -> np.ndarray:
    """One float64 column: a view of Arrow's buffer when it is one chunk without
    nulls (no copy, no fresh pages to fault in), else a NaN-filled copy."""
    values = table.column(column)
    if values.type == pa.float64() and values.num_chunks == 1 and values.null_count == 0:
        return values.chunk(0).to_numpy(zero_copy_only=True)
    return _stacked(table, [column], source)[0]


def _stacked(table: pa.Table, columns: list[str], source: str) -> np.ndarray:
    """(k, N) float64 rows of the given columns, one copy straight from Arrow's
    buffers (whatever the row groups or record batches); nulls (gaps) become NaN."""
    out = np.empty((len(columns), table.num_rows))
    for row, column in zip(out, columns, strict=True):
        values = table.column(column)
        if values.type != pa.float64():
            try:
                values = values.cast(pa.float64())
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                raise RecordingError(f"column {column!r} is not numeric", source) from None
        start = 0
        for chunk in values.chunks:
            # A view of Arrow's buffer when the chunk has no nulls, else NaN-filled.
            row[start : start + len(chunk)] = chunk.to_numpy(zero_copy_only=False)
            start += len(chunk)
    return out


__all__ = ["read_arrow_table", "read_npy"]
