"""Qualisys Track Manager TSV export (3D data).

Layout: key/value header lines, tab-separated (``NO_OF_FRAMES``, ``NO_OF_CAMERAS``,
``NO_OF_MARKERS``, ``FREQUENCY``, ..., ``MARKER_NAMES`` followed by one name per
marker, optionally ``TRAJECTORY_TYPES`` and ``EVENT`` lines), an optional column row
(``Frame	Time	Name X	Name Y	Name Z...``), then rows of x, y, z per marker (after
frame and time when the column row says so). QTM writes millimetres, Z up by
default; a marker not seen is written as blank cells or 0, 0, 0 (taken as a gap).
"""

from __future__ import annotations

import numpy as np

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats._text import header_lines, numeric_columns
from dhscope.identify.io.formats.take import Take, times_from_rate

MAGIC = "NO_OF_FRAMES"
"""How a QTM TSV starts."""


def read_qtm(data: bytes, source: str) -> Take:
    """Parse a QTM 3D TSV export."""
    lines = header_lines(data)
    meta: dict[str, list[str]] = {}
    first_data = None
    has_columns_row = False
    for i, line in enumerate(lines):
        cells = line.split("\t")
        key = cells[0].strip()
        if key.lower() == "frame":
            has_columns_row, first_data = True, i + 1
            break
        if key and (key[0].isdigit() or key[0] in "-+."):
            first_data = i
            break
        if key:
            meta[key] = [c.strip() for c in cells[1:]]
    names = [n for n in meta.get("MARKER_NAMES", []) if n]
    if first_data is None or not names:
        raise RecordingError("QTM TSV without MARKER_NAMES or data rows", source)
    offset = 2 if has_columns_row else 0
    if not has_columns_row:
        # Old exports without the column row: frame and time only if the row is longer.
        width = len(lines[first_data].split("\t"))
        offset = 2 if width >= 3 * len(names) + 2 else 0
    wanted = ([1] if offset else []) + [offset + k for k in range(3 * len(names))]
    table = numeric_columns(data, first_data, wanted, "\t", source)
    xyz = table[:, 1:] if offset else table
    markers = {}
    for i, n in enumerate(names):
        block = xyz[:, 3 * i : 3 * i + 3].copy()
        block[(block == 0).all(axis=1)] = np.nan  # QTM's 0,0,0: not seen
        markers[n] = block
    rate = _rate(meta)
    times = table[:, 0] if offset else times_from_rate(len(table), rate)
    return Take(
        source=source,
        format="Qualisys QTM",
        markers=markers,
        times=times,
        unit="mm",
        unit_where="QTM TSV exports, always millimetres",
        up_axis="Z",
        up_where="QTM's default",
        rate=rate,
    )


def _rate(meta: dict[str, list[str]]) -> float | None:
    try:
        return float(meta["FREQUENCY"][0])
    except (KeyError, IndexError, ValueError):
        return None


__all__ = ["MAGIC", "read_qtm"]
