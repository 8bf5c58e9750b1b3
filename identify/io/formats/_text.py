"""Shared by the text formats: header lines, and numeric columns read by Apache Arrow.

Headers are a few lines and are split in Python; the data block is handed to
Arrow's CSV reader (C++, multithreaded), blank cells read as NaN (gaps).
"""

from __future__ import annotations

import io

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from dhscope.identify.errors import RecordingError

HEADER_SCAN_LINES = 64
"""Lines searched for a format's header rows; real headers are 2-12 lines."""


def header_lines(data: bytes, count: int = HEADER_SCAN_LINES) -> list[str]:
    """The first ``count`` lines, decoded (BOM and line ends removed)."""
    head = data[: 1 << 20].split(b"\n", count)[:count]
    lines = []
    for raw in head:
        text = raw.decode("utf-8", errors="replace").rstrip("\r")
        lines.append(text.removeprefix("\ufeff"))
    return lines


def offset_of_line(data: bytes, index: int) -> int:
    """Byte offset where line ``index`` (0-based) starts."""
    pos = 0
    for _ in range(index):
        nxt = data.find(b"\n", pos)
        if nxt < 0:
            return len(data)
        pos = nxt + 1
    return pos


def numeric_columns(
    data: bytes,
    start_line: int,
    columns: list[int],
    delimiter: str,
    source: str,
    *,
    end: int | None = None,
) -> np.ndarray:
    """Columns ``columns`` (0-based) of the rows from ``start_line`` on, as float64.

    Blank cells and ``NaN`` are NaN (a gap). Rows must all have the same number of
    fields (Arrow checks); a non-numeric cell in a wanted column is refused.

    Returns:
        (N, len(columns)) float64.
    """
    block = data[offset_of_line(data, start_line) : end]
    if not block.strip():
        raise RecordingError("no data rows after the header", source)
    try:
        table = pacsv.read_csv(
            io.BytesIO(block),
            # Not Arrow's own threads: its pool torn down at exit aborted some runs
            # (see identify.readers); files are read side by side by the caller instead.
            read_options=pacsv.ReadOptions(autogenerate_column_names=True, use_threads=False),
            parse_options=pacsv.ParseOptions(delimiter=delimiter, ignore_empty_lines=True),
            convert_options=pacsv.ConvertOptions(
                include_columns=[f"f{c}" for c in columns],
                column_types={f"f{c}": pa.float64() for c in columns},
                null_values=["", "NaN", "nan", "NAN", "-nan", "null"],
                strings_can_be_null=True,
            ),
        )
    except (pa.ArrowInvalid, pa.ArrowKeyError) as exc:
        first = str(exc).splitlines()[0]
        raise RecordingError(f"unreadable data rows ({first})", source) from None
    out = np.empty((table.num_rows, len(columns)))
    for k, c in enumerate(columns):
        out[:, k] = table.column(f"f{c}").to_numpy(zero_copy_only=False)
    return out


__all__ = ["header_lines", "numeric_columns", "offset_of_line"]
