"""OpenSim / Cortex TRC (``PathFileType 4 (X/Y/Z)``).

Layout, tab-separated: ``PathFileType	4	(X/Y/Z)	name``; a keys line
(``DataRate CameraRate NumFrames NumMarkers Units OrigDataRate ...``) and its values
line; ``Frame#	Time	M1			M2...`` (a name every three columns); ``		X1	Y1	Z1...``;
an optional blank line; then rows ``frame, time, x, y, z, ...``, gaps blank.
OpenSim's world frame is Y up.
"""

from __future__ import annotations

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats._text import header_lines, numeric_columns
from dhscope.identify.io.formats.take import Take, unit_from_word

MAGIC = "PathFileType"
"""How a TRC file starts."""


def read_trc(data: bytes, source: str) -> Take:
    """Parse a TRC file."""
    lines = header_lines(data, 8)
    if len(lines) < 5:
        raise RecordingError("TRC file shorter than its 5 header lines", source)
    keys = [c.strip() for c in lines[1].split("\t")]
    values = [c.strip() for c in lines[2].split("\t")]
    meta = dict(zip(keys, values, strict=False))
    names_row = lines[3].split("\t")
    if not names_row or not names_row[0].strip().lower().startswith("frame"):
        raise RecordingError("TRC line 4 must be Frame#, Time, marker names", source, 4)
    names = [(c, n.strip()) for c, n in enumerate(names_row) if c >= 2 and n.strip()]
    if not names:
        raise RecordingError("TRC file names no markers", source, 4)
    wanted = [1] + [c + k for c, _ in names for k in range(3)]
    table = numeric_columns(data, 5, wanted, "\t", source)
    markers = {n: table[:, 1 + 3 * i : 4 + 3 * i] for i, (_, n) in enumerate(names)}
    unit = meta.get("Units")
    try:
        rate = float(meta.get("DataRate", ""))
    except ValueError:
        rate = None
    return Take(
        source=source,
        format="TRC",
        markers=markers,
        times=table[:, 0],
        unit=unit_from_word(unit, source, "Units") if unit else None,
        unit_where="the header's Units",
        up_axis="Y",
        up_where="OpenSim's convention",
        rate=rate,
    )


__all__ = ["MAGIC", "read_trc"]
