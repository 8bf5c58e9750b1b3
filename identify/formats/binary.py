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
from pathlib import Path

import numpy as np
import pyarrow as pa

from dhscope.identify.errors import RecordingError
from dhscope.identify.formats.take import Take, unit_from_word

_COLUMN_RE = re.compile(r"^(?P<name>.*?)[ _.:]?(?P<axis>qx|qy|qz|qw|x|y|z)$", re.IGNORECASE)
_TIME_NAMES = ("t", "time", "time (seconds)", "timestamp", "time_s")


def read_npy(data: bytes | Path, source: str) -> Take:
    """Parse a .npy array (bytes, or the file itself), no pickles."""
    try:
        array = np.load(io.BytesIO(data) if isinstance(data, bytes) else data, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise RecordingError(f"not a readable .npy array ({exc})", source) from None
    if array.dtype.kind not in "fiu" or array.ndim != 2 or array.shape[1] not in (3, 4, 8):
        raise RecordingError(
            f".npy must be a 2-D numeric array of 3, 4 or 8 columns, not {array.dtype} "
            f"{array.shape}",
            source,
        )
    array = array.astype(float, copy=False)
    xyz = array[:, 0:3] if array.shape[1] == 3 else array[:, 1:4]
    times = None if array.shape[1] == 3 else array[:, 0]
    rotations = {"points": array[:, 4:8]} if array.shape[1] == 8 else {}
    return Take(
        source=source,
        format="npy",
        markers={"points": xyz},
        times=times,
        rotations=rotations,
        rigid_bodies=("points",) if rotations else (),
    )


def read_arrow_table(data: bytes | Path, source: str, kind: str) -> Take:
    """Parse a Parquet or Feather file (bytes, or the file itself: memory-mapped)."""
    import pyarrow.feather as feather  # imported here: most runs read no binary file
    import pyarrow.parquet as pq

    where = pa.BufferReader(data) if isinstance(data, bytes) else str(data)
    try:
        # use_threads=False: as the CSV readers, no Arrow thread pool (it aborted
        # some runs at exit); one file is decoded on one core.
        mapped = not isinstance(data, bytes)
        if kind == "parquet":
            table = pq.read_table(where, memory_map=mapped, use_threads=False)
        else:
            table = feather.read_table(where, memory_map=mapped, use_threads=False)
    except (pa.ArrowException, OSError) as exc:
        raise RecordingError(f"not a readable {kind} file ({exc})", source) from None
    groups: dict[str, dict[str, str]] = {}
    time_column = None
    for column in table.column_names:
        if column.strip().lower() in _TIME_NAMES:
            time_column = column
            continue
        match = _COLUMN_RE.match(column.strip())
        if match:
            groups.setdefault(match["name"], {})[match["axis"].lower()] = column
    markers, rotations = {}, {}
    for name, cols in groups.items():
        if not all(a in cols for a in "xyz"):
            continue
        label = name or "points"
        # (3, N) contiguous, viewed as (N, 3): every later pass runs on long rows.
        markers[label] = np.vstack([_floats(table, cols[a], source) for a in "xyz"]).T
        if all(q in cols for q in ("qx", "qy", "qz", "qw")):
            rotations[label] = np.column_stack(
                [_floats(table, cols[q], source) for q in ("qx", "qy", "qz", "qw")]
            )
    if not markers:
        raise RecordingError(
            f"{kind} file without x, y, z columns (has: {', '.join(table.column_names[:12])})",
            source,
        )
    meta = table.schema.metadata or {}
    unit = meta.get(b"units") or meta.get(b"length_unit")
    return Take(
        source=source,
        format=kind,
        markers=markers,
        times=None if time_column is None else _floats(table, time_column, source),
        rotations=rotations,
        rigid_bodies=tuple(rotations),
        unit=unit_from_word(unit.decode(), source, "metadata 'units'") if unit else None,
        unit_where="the schema metadata 'units'",
    )


def _floats(table: pa.Table, column: str, source: str) -> np.ndarray:
    values = table.column(column)
    if values.type != pa.float64():
        try:
            values = values.cast(pa.float64())
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            raise RecordingError(f"column {column!r} is not numeric", source) from None
    if values.num_chunks == 1 and values.null_count == 0:
        return values.chunk(0).to_numpy(zero_copy_only=True)  # no copy
    return values.to_numpy(zero_copy_only=False)  # nulls (gaps) become NaN


__all__ = ["read_arrow_table", "read_npy"]
