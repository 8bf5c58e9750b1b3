"""OptiTrack Motive CSV (Format Version 1.2x): markers and rigid bodies.

Layout: a key/value first line (``Format Version,1.23,...,Rotation Type,Quaternion,
Length Units,Millimeters,...``), a blank line, rows ``Type`` / ``Name`` / ``ID`` (and
``Parent`` from 1.22) naming each column's object, a row of what the column holds
(``Position``, ``Rotation``, ``Mean Marker Error``...), the axis row
``Frame,Time (Seconds),X,Y,Z,...``, then the data; cells of occluded objects are
blank. Motive's world frame is Y up unless the export says otherwise.
"""

from __future__ import annotations

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.formats._text import header_lines, numeric_columns
from dhscope.identify.io.formats.take import Take, unit_from_word

MAGIC = "Format Version,"
"""How a Motive CSV starts."""

_POSITION_TYPES = ("marker", "rigid body", "rigid body marker", "bone", "bone marker")


def read_motive(data: bytes, source: str) -> Take:
    """Parse a Motive CSV export."""
    lines = header_lines(data)
    meta_cells = [c.strip() for c in lines[0].split(",")]
    meta = dict(zip(meta_cells[0::2], meta_cells[1::2], strict=False))
    rows: dict[str, list[str]] = {}
    axis_row = kind_row = None
    for i, line in enumerate(lines[1:], start=1):
        cells = [c.strip().strip('"') for c in line.split(",")]
        label = next((c for c in cells[:2] if c), "")
        if cells[0].lower() == "frame":
            axis_row = i
            break
        if label in ("Type", "Name", "ID", "Parent"):
            rows[label] = cells
        elif any(c in ("Position", "Rotation") for c in cells):
            kind_row = cells
    if axis_row is None or "Name" not in rows or kind_row is None:
        raise RecordingError(
            "Motive CSV without its Type/Name/Position rows and Frame,Time header", source
        )
    axes = [c.strip() for c in lines[axis_row].split(",")]
    types, names = rows.get("Type", []), rows["Name"]
    # Names are written under every column of an object (1.23+) or only its first.
    columns: dict[tuple[str, str, str], int] = {}
    bodies: list[str] = []
    name = obj_type = ""
    for c in range(2, len(axes)):
        cell_name = names[c] if c < len(names) else ""
        cell_type = types[c] if c < len(types) else ""
        if cell_name:
            name, obj_type = cell_name, cell_type.lower() or obj_type
        kind = kind_row[c] if c < len(kind_row) else ""
        if not name or kind not in ("Position", "Rotation") or obj_type not in _POSITION_TYPES:
            continue
        columns[(name, kind, axes[c].upper())] = c
        if obj_type == "rigid body" and name not in bodies:
            bodies.append(name)
    marker_names = [n for n in dict.fromkeys(k[0] for k in columns) if _has_xyz(columns, n)]
    if not marker_names:
        raise RecordingError("Motive CSV with no Position X,Y,Z columns", source)
    rotation_names = [
        n for n in bodies if all((n, "Rotation", a) in columns for a in ("X", "Y", "Z", "W"))
    ]
    wanted = [1]
    for n in marker_names:
        wanted += [columns[(n, "Position", a)] for a in "XYZ"]
    for n in rotation_names:
        wanted += [columns[(n, "Rotation", a)] for a in "XYZW"]
    table = numeric_columns(data, axis_row + 1, wanted, ",", source)
    markers, rotations = {}, {}
    k = 1
    for n in marker_names:
        markers[n] = table[:, k : k + 3]
        k += 3
    for n in rotation_names:
        rotations[n] = table[:, k : k + 4]
        k += 4
    if meta.get("Rotation Type", "Quaternion") != "Quaternion":
        rotations = {}  # Euler exports: orientation not used
    unit = meta.get("Length Units")
    rate = _float(meta.get("Export Frame Rate") or meta.get("Capture Frame Rate"))
    return Take(
        source=source,
        format=f"Motive {meta.get('Format Version', '')}".strip(),
        markers=markers,
        times=table[:, 0],
        rotations=rotations,
        rigid_bodies=tuple(n for n in bodies if n in markers),
        unit=unit_from_word(unit, source, "Length Units") if unit else None,
        unit_where="the header's Length Units",
        up_axis="Y",
        up_where="Motive's default",
        rate=rate,
    )


def _has_xyz(columns: dict[tuple[str, str, str], int], name: str) -> bool:
    return all((name, "Position", a) in columns for a in "XYZ")


def _float(text: str | None) -> float | None:
    try:
        return float(text) if text else None
    except ValueError:
        return None


__all__ = ["MAGIC", "read_motive"]
