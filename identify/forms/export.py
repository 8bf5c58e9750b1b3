"""Formats of a DH table, for people and for other tools.

This module owns every text form a :class:`~identify.dh.DHTable` is written in:

* for people, lengths in millimetres and angles in degrees, every column labelled:
  a GitHub-flavoured Markdown table (the viewer's table, with the nominal
  differences, a highlighted row and per-row warning markers), a LaTeX
  ``booktabs`` tabular, and a CSV whose column names carry the units
  (``a_mm,alpha_deg,d_mm,theta_deg``);
* for tools, in SI (m, rad) at full ``repr`` precision: a robot YAML readable back
  by :mod:`identify.robots` (so ``dhscope identify ... --nominal exported.yaml``
  works), and a Robotics Toolbox for Python snippet.

Every format takes a standard :class:`~identify.dh.DHTable` or Craig's modified
:class:`~identify.modified.ModifiedTable` (columns a_{i-1}, alpha_{i-1}, d_i,
theta_i, and a last row ``F``, the fixed flange row), and says which it is.

Pure functions of the table: no viser, no files. Text a user supplied (names,
captions) is escaped for the format it goes into; :func:`escape_markdown` is also
what the viewer uses for file and URDF names, because viser does not sanitise
raw HTML in Markdown.
"""

from __future__ import annotations

import csv
import io
import math
import unicodedata
from collections.abc import Mapping, Sequence

import numpy as np
import yaml

from dhscope.identify.forms.all_forms import ModifiedComparison
from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.forms.modified import ModifiedRow, ModifiedTable, modified_matrices
from dhscope.identify.identification import NominalComparison

AnyTable = DHTable | ModifiedTable
"""A DH table in either convention."""

FLANGE_LABEL = "F"
"""Row label (and type) of a modified table's fixed flange row."""

MM_PER_M = 1000.0
"""Millimetres in a metre (tables for people are in mm)."""

HUMAN_DECIMALS = 4
"""Decimals of mm and degrees in the Markdown and LaTeX tables: the paper's Table II
precision (0.1 µm, 0.0001 deg), below any tracker's noise, so nothing measurable is
rounded away and the rows compare digit for digit with the paper."""

WARNING_MARKER = "⚠"
"""Marks a row that has a warning in the Markdown table (the note follows the table)."""

YAML_UNITS = {"length": "m", "angle": "rad"}
"""The units block of an exported robot YAML: SI, as :mod:`identify.robots` reads it."""

_MARKDOWN_ESCAPED_PUNCTUATION = frozenset("\\`*_{}[]()#+-.!|~:$=^")
"""ASCII punctuation that Markdown (CommonMark, GFM tables, autolinks, viser's math)
may read as syntax: backslash-escaped. ``<>&"'`` become HTML entities instead."""

_HTML_ENTITIES = {"<": "&lt;", ">": "&gt;", "&": "&amp;", '"': "&quot;", "'": "&#39;"}
"""Characters that could open or close raw HTML, written as entities."""

_LATEX_ESCAPES = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
    "<": r"\textless{}",
    ">": r"\textgreater{}",
}
"""LaTeX's special characters in text mode, and what prints them literally."""


# --------------------------------------------------------------------------- helpers


def _clean_text(text: str) -> str:
    """One line of printable text: control, format and bidi characters become spaces.

    Newlines would end a table row; bidi overrides (Unicode category Cf) can make a
    file name read differently from what it is.
    """
    out = [" " if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") else ch for ch in text]
    return " ".join("".join(out).split())


def escape_markdown(text: str) -> str:
    """``text`` as literal Markdown: no HTML, no formatting, no links, one line.

    For anything a user supplied (file names, URDF robot and joint names, warnings
    quoting them) that goes into viser Markdown, whose raw HTML is *not* sanitised.
    HTML-significant characters become entities, other Markdown punctuation is
    backslash-escaped (valid CommonMark: it renders as the character itself), and
    control and bidi characters become spaces.

    Args:
        text: Any string.

    Returns:
        Markdown that renders as ``text`` (whitespace collapsed).
    """
    out: list[str] = []
    for ch in _clean_text(str(text)):
        if ch in _HTML_ENTITIES:
            out.append(_HTML_ENTITIES[ch])
        elif ch in _MARKDOWN_ESCAPED_PUNCTUATION:
            out.append("\\" + ch)
        else:
            out.append(ch)
    return "".join(out)


def escape_latex(text: str) -> str:
    """``text`` as literal LaTeX text (special characters escaped, one line)."""
    return "".join(_LATEX_ESCAPES.get(ch, ch) for ch in _clean_text(str(text)))


def _fixed(value: float, decimals: int = HUMAN_DECIMALS, *, signed: bool = False) -> str:
    """Fixed-point text without a negative zero (``-0.00001`` -> ``0.0000``)."""
    rounded = round(float(value), decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    return f"{rounded:+.{decimals}f}" if signed and rounded != 0 else f"{rounded:.{decimals}f}"


def _human_row(a: float, alpha: float, d: float, theta: float) -> tuple[float, ...]:
    """A row (m, rad) in mm and degrees, in the tables' column order a, alpha, d, theta."""
    a, alpha, d, theta = (float(v) for v in (a, alpha, d, theta))
    return (a * MM_PER_M, math.degrees(alpha), d * MM_PER_M, math.degrees(theta))


def _si(value: float) -> float:
    """A plain Python float (numpy scalars do not dump as YAML and repr differently)."""
    return float(value)


def _matrix(m: np.ndarray) -> list[list[float]]:
    return [[_si(v) for v in row] for row in np.asarray(m, dtype=float)]


def _labelled_rows(table: AnyTable) -> list[tuple[str, str, np.ndarray]]:
    """(label, type, a/alpha/d/theta) per row; a modified table's flange row comes last."""
    table_rows: Sequence[DHRow | ModifiedRow] = table.rows
    rows = [
        (str(i), jt, r.as_array())
        for i, (r, jt) in enumerate(zip(table_rows, table.joint_types, strict=True), 1)
    ]
    if isinstance(table, ModifiedTable):
        rows.append((FLANGE_LABEL, FLANGE_LABEL, table.flange.as_array()))
    return rows


def convention_of(table: AnyTable) -> str:
    """``standard`` or ``modified``."""
    return "modified" if isinstance(table, ModifiedTable) else "standard"


# --------------------------------------------------------------------------- Markdown


def table_markdown(
    table: AnyTable,
    *,
    comparison: NominalComparison | ModifiedComparison | None = None,
    highlight: int | None = None,
    warnings_by_row: Mapping[int, str] | None = None,
    std: Sequence[Mapping[str, float]] | None = None,
) -> str:
    """The table as a GitHub-flavoured Markdown table (mm, degrees), one row per joint.

    Columns: ``i``, ``type``, ``a (mm)``, ``alpha (deg)``, ``d (mm)``, ``theta (deg)``
    (modified: ``a_{i-1} (mm)``, ``alpha_{i-1} (deg)``, ``d_i``, ``theta_i``, and the
    flange row ``F`` last, its differences with it);
    with a comparison, the signed differences from the nominal (``Δa (mm)``...) follow,
    and a line after the table gives the forward-kinematics deviation. With warnings,
    a last column marks the rows that have one (:data:`WARNING_MARKER`) and the
    warnings are listed, escaped, after the table.

    Args:
        table: The DH table.
        comparison: The identified table against its nominal, if there is one.
        highlight: 1-based row to bold (the viewer's selected joint).
        warnings_by_row: 1-based row -> warning text (e.g. parallel-axis warnings).
        std: Per row, the standard deviations ``{a, alpha, d, theta}`` (m, rad) of a
            refined table: each cell then reads ``value ± std`` (mm, deg; a held
            parameter's 0 is shown as ``± 0``, the conventions fix it).

    Returns:
        Markdown text, ending with a newline.

    Raises:
        ValueError: a highlight or warning row outside 1..n, or a comparison of a
            table with another joint count.
    """
    n = table.n
    labelled = _labelled_rows(table)
    warned = dict(warnings_by_row or {})
    for row in (*warned, *([highlight] if highlight is not None else [])):
        if not 1 <= row <= n:
            raise ValueError(f"row {row} is outside 1..{n}")
    if comparison is not None and comparison.difference.shape != (len(labelled), 4):
        raise ValueError(
            f"comparison has {len(comparison.difference)} rows, the table {len(labelled)}"
        )
    if std is not None and len(std) != len(labelled):
        raise ValueError(f"std has {len(std)} rows, the table {len(labelled)}")

    header = ["i", "type", "a (mm)", "alpha (deg)", "d (mm)", "theta (deg)"]
    if isinstance(table, ModifiedTable):
        header[2:] = ["a_{i-1} (mm)", "alpha_{i-1} (deg)", "d_i (mm)", "theta_i (deg)"]
    align = ["---:", ":---:", "---:", "---:", "---:", "---:"]
    if comparison is not None:
        header += ["Δa (mm)", "Δalpha (deg)", "Δd (mm)", "Δtheta (deg)"]
        align += ["---:"] * 4
    if warned:
        header.append(WARNING_MARKER)
        align.append(":---:")

    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join(align) + " |"]
    for i, (label, joint_type, values) in enumerate(labelled, 1):
        cells = [label, joint_type, *(_fixed(v) for v in _human_row(*values))]
        if std is not None:
            s_row = std[i - 1]
            sd = _human_row(s_row["a"], s_row["alpha"], s_row["d"], s_row["theta"])
            cells[2:6] = [f"{c} ± {_fixed(e)}" for c, e in zip(cells[2:6], sd, strict=True)]
        if comparison is not None:
            diff = _human_row(*comparison.difference[i - 1])
            cells += [_fixed(v, signed=True) for v in diff]
        if warned:
            cells.append(WARNING_MARKER if i in warned else "")
        if i == highlight:
            cells = [f"**{c}**" if c else c for c in cells]
        lines.append("| " + " | ".join(cells) + " |")

    after: list[str] = []
    if comparison is not None:
        after.append(
            f"Forward kinematics against the nominal: RMS "
            f"{_fixed(comparison.fk_rms * MM_PER_M)} mm, max "
            f"{_fixed(comparison.fk_max * MM_PER_M)} mm over {comparison.samples} "
            f"random configurations."
        )
    for row in sorted(warned):
        after.append(f"- {WARNING_MARKER} row {row}: {escape_markdown(warned[row])}")
    text = "\n".join(lines) + "\n"
    if after:
        text += "\n" + "\n".join(after) + "\n"
    return text


# --------------------------------------------------------------------------- CSV


CSV_COLUMNS = ("i", "type", "a_mm", "alpha_deg", "d_mm", "theta_deg")
"""CSV header: the units are in the column names."""

MODIFIED_CSV_COLUMNS = ("i", "type", "a_prev_mm", "alpha_prev_deg", "d_mm", "theta_deg")
"""CSV header of a modified table: a_{i-1} and alpha_{i-1} say which row they come from."""


def table_csv(table: AnyTable) -> str:
    """The table as CSV, one row per joint, lengths in mm and angles in degrees.

    Values are written at full ``repr`` precision of the converted numbers (tools
    read this, so nothing is rounded). The base transform is not a row: use
    :func:`table_yaml` to carry it. A modified table has :data:`MODIFIED_CSV_COLUMNS`
    and its flange row last (``i`` and ``type`` both ``F``).
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(MODIFIED_CSV_COLUMNS if isinstance(table, ModifiedTable) else CSV_COLUMNS)
    for label, joint_type, values in _labelled_rows(table):
        writer.writerow([label, joint_type, *(repr(v) for v in _human_row(*values))])
    return buffer.getvalue()


# --------------------------------------------------------------------------- LaTeX


def _latex_number(value: float) -> str:
    """A table cell in math mode, so that a minus sign is a minus, not a hyphen."""
    return f"${_fixed(value)}$"


def table_latex(table: AnyTable, *, caption: str = "") -> str:
    r"""The table as a LaTeX ``table`` with a ``booktabs`` tabular (mm, degrees).

    Needs ``\usepackage{booktabs}`` in the document's preamble.

    Args:
        table: The DH table.
        caption: Caption text (escaped; omitted when empty).

    Returns:
        LaTeX source, ending with a newline.
    """
    modified = isinstance(table, ModifiedTable)
    what = "Modified (Craig) DH" if modified else "Standard DH"
    lines = [
        f"% {what} parameters, exported by dhscope. Needs \\usepackage{{booktabs}}.",
        "\\begin{table}[htbp]",
        "  \\centering",
    ]
    if caption.strip():
        lines.append(f"  \\caption{{{escape_latex(caption)}}}")
    lines += [
        "  \\begin{tabular}{rcrrrr}",
        "    \\toprule",
        "    $i$ & type & $a_i$ (mm) & $\\alpha_i$ (deg) & $d_i$ (mm) & $\\theta_i$ (deg) \\\\"
        if not modified
        else "    $i$ & type & $a_{i-1}$ (mm) & $\\alpha_{i-1}$ (deg) & $d_i$ (mm) & "
        "$\\theta_i$ (deg) \\\\",
        "    \\midrule",
    ]
    for label, joint_type, values in _labelled_rows(table):
        cells = [label, joint_type, *(_latex_number(v) for v in _human_row(*values))]
        lines.append("    " + " & ".join(cells) + " \\\\")
    lines += ["    \\bottomrule", "  \\end{tabular}", "\\end{table}"]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- YAML


class _NoAliasDumper(yaml.SafeDumper):
    """A safe dumper that never writes anchors and aliases (readers may refuse them)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def dump_yaml(doc: Mapping[str, object]) -> str:
    """The exports' YAML: keys in the given order, rows of numbers on one line each,
    no anchors or aliases (dhscope's own reader refuses them), no line folding."""
    return yaml.dump(
        dict(doc),
        Dumper=_NoAliasDumper,
        sort_keys=False,
        default_flow_style=None,
        allow_unicode=True,
        width=1000,
    )


def table_yaml(
    table: AnyTable, *, name: str = "identified", description: str = "Identified by dhscope."
) -> str:
    """The table as a robot YAML in SI, readable back as a nominal (``--nominal FILE``).

    The schema is that of :mod:`identify.robots`: ``name``, ``description``,
    ``units: {length: m, angle: rad}``, ``joint_types``, ``dh`` (rows
    ``[a, alpha, d, theta]``) and ``base`` (4x4, world pose of frame 0). Numbers are
    written at full ``repr`` precision, so reading the file back gives the table
    bit for bit. A modified table is written with ``convention: modified`` and its
    flange row as row n+1, as :mod:`identify.robots` reads it.

    Args:
        table: The DH table.
        name: Robot name (any text: YAML quotes it as needed).
        description: One line describing where the table comes from.
    """
    modified = isinstance(table, ModifiedTable)
    doc: dict[str, object] = {
        "name": str(name),
        "description": str(description),
        "units": dict(YAML_UNITS),
        "joint_types": table.joint_types,
    }
    if modified:
        doc["convention"] = "modified"
    doc["dh"] = [[_si(v) for v in values] for _, _, values in _labelled_rows(table)]
    doc["base"] = _matrix(table.base)
    body = dump_yaml(doc)
    header = (
        (
            "# Modified (Craig) DH table exported by dhscope (SI: m, rad).\n"
            "# dh rows: [a_{i-1}, alpha_{i-1}, d_i, theta_i], the last one the fixed flange;"
            " base: world pose of frame 0.\n"
        )
        if modified
        else (
            "# Standard DH table exported by dhscope (SI: m, rad).\n"
            "# dh rows: [a, alpha, d, theta]; base: world pose of frame 0.\n"
        )
    )
    return header + body


# --------------------------------------------------------------------------- RTB


def _rtb_limits(qlim: Sequence[tuple[float, float]] | None, i: int) -> str:
    if qlim is None:
        return ""
    lo, hi = _si(qlim[i][0]), _si(qlim[i][1])
    return f", qlim=[{lo!r}, {hi!r}]" if math.isfinite(lo) and math.isfinite(hi) else ""


def _rtb_se3(matrix: np.ndarray, keyword: str) -> list[str]:
    rows = ",\n".join(
        "            [" + ", ".join(repr(v) for v in r) + "]" for r in _matrix(matrix)
    )
    return [f"    {keyword}=SE3(", "        np.array([", rows + ",", "        ]),"]


def rtb_snippet(
    table: AnyTable,
    *,
    name: str = "identified",
    qlim: Sequence[tuple[float, float]] | None = None,
) -> str:
    """Python source building the table as a Robotics Toolbox for Python ``DHRobot``.

    Standard tables: ``rtb.RevoluteDH(d, a, alpha, offset)`` for revolute joints and
    ``rtb.PrismaticDH(theta, a, alpha, offset)`` for prismatic ones. Modified tables:
    ``rtb.RevoluteMDH`` / ``rtb.PrismaticMDH`` with the same keywords (RTB's MDH link
    is Rx(alpha) Tx(a) Rz(theta) Tz(d), Craig's), and the flange row as the robot's
    ``tool``. Both with ``base=SE3(...)``. RTB adds ``offset`` to the joint variable
    q (its theta for a revolute joint, its d for a prismatic one), which is exactly
    our table's theta (R) or d (P): the same q gives the same pose as
    :func:`identify.kinematics.end_pose` (and ``identify.modified.modified_end_pose``).
    SI units, ``repr`` precision; the name is written as a Python string literal, so
    no name can inject code.

    Args:
        table: The DH table, standard or modified.
        name: ``DHRobot`` name.
        qlim: Per joint (min, max) limits (rad for R, m for P), when known (the
            identification does not measure them). A joint whose limits are not
            finite (a continuous joint) gets none, RTB's default.

    Raises:
        ValueError: ``qlim`` of the wrong length.
    """
    if qlim is not None and len(qlim) != table.n:
        raise ValueError(f"{len(qlim)} joint limits for {table.n} joints")
    modified = isinstance(table, ModifiedTable)
    suffix = "MDH" if modified else "DH"

    links = []
    table_rows: Sequence[DHRow | ModifiedRow] = table.rows
    for i, (row, joint_type) in enumerate(zip(table_rows, table.joint_types, strict=True)):
        limits = _rtb_limits(qlim, i)
        if joint_type == "R":
            args = f"d={_si(row.d)!r}, a={_si(row.a)!r}, alpha={_si(row.alpha)!r}"
            links.append(
                f"        rtb.Revolute{suffix}({args}, offset={_si(row.theta)!r}{limits}),"
            )
        else:
            args = f"theta={_si(row.theta)!r}, a={_si(row.a)!r}, alpha={_si(row.alpha)!r}"
            links.append(f"        rtb.Prismatic{suffix}({args}, offset={_si(row.d)!r}{limits}),")
    check = ["        check=False,", "    ),"]
    tool: list[str] = []
    if isinstance(table, ModifiedTable):
        tool = _rtb_se3(modified_matrices(*table.flange.as_array()), "tool") + check
    header = (
        [
            "# Modified (Craig) DH model exported by dhscope, for the Robotics Toolbox for",
            "# Python: links Rx(alpha) Tx(a) Rz(theta) Tz(d); the flange row is the tool.",
        ]
        if modified
        else ["# Standard DH model exported by dhscope, for the Robotics Toolbox for Python."]
    )
    lines = [
        *header,
        "# SI units (m, rad). offset is added to the joint variable q: theta for",
        f"# Revolute{suffix}, d for Prismatic{suffix}; q = 0 is the robot's own zero. The base is",
        "# orthonormal to rounding: check=False keeps SE3 from refusing a 1e-16 error.",
        "import numpy as np",
        "import roboticstoolbox as rtb",
        "from spatialmath import SE3",
        "",
        "robot = rtb.DHRobot(",
        "    [",
        *links,
        "    ],",
        f"    name={str(name)!r},",
        *_rtb_se3(table.base, "base"),
        *check,
        *tool,
        ")",
    ]
    return "\n".join(lines) + "\n"


__all__ = [
    "CSV_COLUMNS",
    "FLANGE_LABEL",
    "HUMAN_DECIMALS",
    "MM_PER_M",
    "MODIFIED_CSV_COLUMNS",
    "WARNING_MARKER",
    "YAML_UNITS",
    "AnyTable",
    "convention_of",
    "escape_latex",
    "escape_markdown",
    "rtb_snippet",
    "table_csv",
    "table_latex",
    "table_markdown",
    "table_yaml",
]
