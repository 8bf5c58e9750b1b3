"""Vicon Nexus CSV: the ``Trajectories`` block.

Layout (after any ``Devices`` block): ``Trajectories``, the rate (Hz), the names row
(``Subject:Marker`` every three columns, from the third), ``Frame,Sub Frame,X,Y,Z,...``,
the units row (``,,mm,mm,mm,...``), then data until a blank line or the end; gaps are
blank cells. Vicon's world frame is Z up.
"""

from __future__ import annotations

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats._text import header_lines, numeric_columns, offset_of_line
from dhscope.identify.io.formats.take import Take, times_from_rate, unit_from_word

SECTION = "Trajectories"
"""The block holding marker positions."""

SCAN_LINES = 100_000
"""Lines searched for the Trajectories block (a Devices block comes first and can
be long: 1000 Hz force plates for a minute of take)."""


def is_vicon(lines: list[str]) -> bool:
    """A Trajectories line followed by a rate and a Frame,Sub Frame row."""
    for i, line in enumerate(lines[:-3]):
        if line.strip().strip(",") == SECTION:
            return lines[i + 3].replace(" ", "").lower().startswith("frame,subframe")
    return False


def read_vicon(data: bytes, source: str) -> Take:
    """Parse the Trajectories block of a Nexus CSV export."""
    lines = header_lines(data, SCAN_LINES)
    start = next((i for i, ln in enumerate(lines) if ln.strip().strip(",") == SECTION), None)
    if start is None or start + 5 > len(lines):
        raise RecordingError("Vicon CSV without a Trajectories block", source)
    try:
        rate = float(lines[start + 1].strip().strip(","))
    except ValueError:
        raise RecordingError(
            f"Trajectories rate is not a number: {lines[start + 1].strip()!r}",
            source,
            start + 2,
        ) from None
    names = [c.strip() for c in lines[start + 2].split(",")]
    units = [c.strip() for c in lines[start + 4].split(",")]
    markers_at = [(c, n) for c, n in enumerate(names) if n and c >= 2]
    if not markers_at:
        raise RecordingError("Vicon Trajectories block names no markers", source, start + 3)
    end_line = next((i for i in range(start + 5, len(lines)) if not lines[i].strip(", \t")), None)
    end = None if end_line is None else offset_of_line(data, end_line)
    wanted = [c + k for c, _ in markers_at for k in range(3)]
    table = numeric_columns(data, start + 5, wanted, ",", source, end=end)
    markers = {n: table[:, 3 * i : 3 * i + 3] for i, (_, n) in enumerate(markers_at)}
    unit_word = next((u for u in units[2:] if u), None)
    return Take(
        source=source,
        format="Vicon Nexus",
        markers=markers,
        times=times_from_rate(len(table), rate),
        unit=unit_from_word(unit_word, source, "the units row") if unit_word else None,
        unit_where="the Trajectories units row",
        up_axis="Z",
        up_where="Vicon's default",
        rate=rate,
    )


__all__ = ["is_vicon", "read_vicon"]
