"""Formats of a Hayati chain (near-parallel pairs as Hayati rows), for people and tools.

A :class:`~identify.hayati.HayatiChain` mixes rows: standard DH rows
(a, alpha, d, theta) and Hayati rows (theta, a, alpha, beta; no d). Every format
here labels each row with its ``kind`` (``dh`` or ``hayati``) and leaves the column a
row does not have empty (a Hayati row has no d, a DH row no beta):

* for people, millimetres and degrees: a GitHub-flavoured Markdown table and a LaTeX
  ``booktabs`` tabular, each saying which model it is (the refined or the geometric
  one) and giving the tracked point;
* CSV, units in the column names, full ``repr`` precision;
* a YAML in SI with a ``units`` block, as the DH exports (``identify.export``), that
  :func:`hayati_from_yaml` reads back bit for bit.

:func:`hayati_for_export` picks the chain an identification exports: the refined one
when the refinement fitted Hayati rows (``refinement.hayati``), else the geometric one
(``identify.forms``). Pure functions: no viser, no files.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHRow
from dhscope.identify.forms.export import (
    MM_PER_M,
    YAML_UNITS,
    dump_yaml,
    escape_latex,
    escape_markdown,
)
from dhscope.identify.forms.export import _fixed as fixed
from dhscope.identify.forms.hayati import HayatiChain, HayatiRow
from dhscope.identify.identification import Identification
from dhscope.identify.io.yaml_safe import load_yaml_nodes

HayatiSource = Literal["refined", "geometric"]
"""Which Hayati chain: ``refined``, fitted with Hayati rows by maximum likelihood on
every sample (``refinement.hayati``); ``geometric``, written from the DH table's frames
(``identify.forms``: the same robot as the table, refined or not, its parallel pairs'
beta 0 where the table took them as parallel)."""

HAYATI_MODEL = "hayati"
"""The ``model`` key of an exported Hayati YAML (a DH robot YAML has none)."""

HAYATI_CSV_COLUMNS = ("i", "type", "kind", "a_mm", "alpha_deg", "d_mm", "theta_deg", "beta_deg")
"""CSV header: the DH columns in the DH exports' order, then beta; ``kind`` says which
of d (``dh``) or beta (``hayati``) the row has; the other cell is empty."""

NOT_APPLICABLE = "—"
"""Markdown cell of a parameter the row does not have."""

MAX_HAYATI_ROWS = 64
"""Most rows read from a Hayati YAML (far above any arm; bounds a hostile file)."""

_DESCRIBE: dict[HayatiSource, str] = {
    "refined": "refined by maximum likelihood on every sample",
    "geometric": "written from the DH table's frames (an exact rewrite, not fitted)",
}

TRANSFORMS = (
    "hayati rows: A_i = Rz(theta_i + q_i) Tx(a_i) Rx(alpha_i) Ry(beta_i); "
    "dh rows: A_i = Rz(theta_i + q_i) Tz(d_i) Tx(a_i) Rx(alpha_i); "
    "prismatic joints add q_i to d (dh) or apply Tz(q_i) first (hayati)"
)
"""One line: how each kind of row moves (identify.hayati's definition)."""


@dataclass(frozen=True)
class HayatiExport:
    """The Hayati chain an identification exports, with its tracked point."""

    chain: HayatiChain
    """The mixed chain (SI)."""
    tracked_point: np.ndarray | None
    """(3,) in frame n (m); None when the identification has none."""
    source: HayatiSource
    """Refined or geometric."""

    def describe(self) -> str:
        """One line: which model this is."""
        return f"Hayati model {_DESCRIBE[self.source]}"


def hayati_for_export(ident: Identification) -> HayatiExport:
    """The refined Hayati chain when the refinement fitted one, else the geometric one."""
    from dhscope.identify.forms.all_forms import kinematic_forms
    from dhscope.identify.report import tracked_point

    ref = ident.refinement
    if ref is not None and ref.hayati is not None:
        hay = ref.hayati
        return HayatiExport(hay.chain, np.asarray(hay.tracked_point, dtype=float), "refined")
    point = tracked_point(ident)
    return HayatiExport(
        kinematic_forms(ident).hayati,
        None if point is None else np.asarray(point, dtype=float),
        "geometric",
    )


def _cells(row: HayatiRow | DHRow) -> tuple[str, tuple[float | None, ...]]:
    """kind, and (a mm, alpha deg, d mm or None, theta deg, beta deg or None)."""
    if isinstance(row, HayatiRow):
        return "hayati", (
            row.a * MM_PER_M,
            math.degrees(row.alpha),
            None,
            math.degrees(row.theta),
            math.degrees(row.beta),
        )
    return "dh", (
        row.a * MM_PER_M,
        math.degrees(row.alpha),
        row.d * MM_PER_M,
        math.degrees(row.theta),
        None,
    )


def _point_mm(point: np.ndarray | None) -> str:
    if point is None:
        return "not known"
    return "(" + ", ".join(fixed(v * MM_PER_M) for v in point) + ") mm"


# --------------------------------------------------------------------------- Markdown


def hayati_markdown(export: HayatiExport) -> str:
    """The chain as a Markdown table (mm, degrees), headed by which model it is.

    Columns ``i``, ``type``, ``kind``, ``a (mm)``, ``alpha (deg)``, ``d (mm)``,
    ``theta (deg)``, ``beta (deg)``; :data:`NOT_APPLICABLE` where a row has no such
    parameter. The tracked point (frame n) and the transforms follow the table.
    """
    chain = export.chain
    pairs = ", ".join(f"{i}-{i + 1}" for i in chain.hayati_rows) or "none"
    lines = [
        f"**{escape_markdown(export.describe())}** (Hayati rows for pairs {pairs})",
        "",
        "| i | type | kind | a (mm) | alpha (deg) | d (mm) | theta (deg) | beta (deg) |",
        "| ---: | :---: | :---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for i, (row, jt) in enumerate(zip(chain.rows, chain.joint_types, strict=True), 1):
        kind, values = _cells(row)
        cells = [str(i), jt, kind, *(NOT_APPLICABLE if v is None else fixed(v) for v in values)]
        lines.append("| " + " | ".join(cells) + " |")
    lines += [
        "",
        f"Tracked point in frame {chain.n}: {_point_mm(export.tracked_point)}.",
        "",
        # Our own constant, no backticks in it: a code span shows it as written.
        f"`{TRANSFORMS}`",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- CSV


def hayati_csv(export: HayatiExport) -> str:
    """The chain as CSV (:data:`HAYATI_CSV_COLUMNS`), mm and degrees, ``repr`` precision.

    The base and the tracked point are not rows: :func:`hayati_yaml` carries them.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(HAYATI_CSV_COLUMNS)
    for i, (row, jt) in enumerate(zip(export.chain.rows, export.chain.joint_types, strict=True), 1):
        kind, values = _cells(row)
        writer.writerow([i, jt, kind, *("" if v is None else repr(float(v)) for v in values)])
    return buffer.getvalue()


# --------------------------------------------------------------------------- LaTeX


def hayati_latex(export: HayatiExport, *, caption: str = "") -> str:
    r"""The chain as a LaTeX ``table`` with a ``booktabs`` tabular (mm, degrees).

    Needs ``\usepackage{booktabs}``. The caption (escaped) defaults to which model
    it is; a row's missing parameter is ``--``.
    """
    chain = export.chain
    text = caption.strip() or export.describe()
    lines = [
        "% Hayati model exported by dhscope: " + TRANSFORMS + ".",
        "% Needs \\usepackage{booktabs}.",
        "\\begin{table}[htbp]",
        "  \\centering",
        f"  \\caption{{{escape_latex(text)}}}",
        "  \\begin{tabular}{rccrrrrr}",
        "    \\toprule",
        "    $i$ & type & kind & $a_i$ (mm) & $\\alpha_i$ (deg) & $d_i$ (mm) & "
        "$\\theta_i$ (deg) & $\\beta_i$ (deg) \\\\",
        "    \\midrule",
    ]
    for i, (row, jt) in enumerate(zip(chain.rows, chain.joint_types, strict=True), 1):
        kind, values = _cells(row)
        cells = [str(i), jt, kind, *("--" if v is None else f"${fixed(v)}$" for v in values)]
        lines.append("    " + " & ".join(cells) + " \\\\")
    lines += [
        "    \\bottomrule",
        "  \\end{tabular}",
        "\\end{table}",
        f"% Tracked point in frame {chain.n}: {_point_mm(export.tracked_point)}.",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- YAML


def _row_document(row: HayatiRow | DHRow) -> dict[str, Any]:
    if isinstance(row, HayatiRow):
        return {
            "kind": "hayati",
            "theta": float(row.theta),
            "a": float(row.a),
            "alpha": float(row.alpha),
            "beta": float(row.beta),
        }
    return {
        "kind": "dh",
        "a": float(row.a),
        "alpha": float(row.alpha),
        "d": float(row.d),
        "theta": float(row.theta),
    }


def hayati_yaml(
    export: HayatiExport,
    *,
    name: str = "identified",
    description: str = "Identified by dhscope.",
) -> str:
    """The chain as YAML in SI (m, rad), read back by :func:`hayati_from_yaml`.

    Keys: ``name``, ``description``, ``units`` (as the DH exports), ``model: hayati``,
    ``source`` (``refined`` or ``geometric``), ``joint_types``, ``rows`` (each with its
    ``kind`` and that kind's parameters), ``base`` (4x4, world pose of frame 0) and
    ``tracked_point`` (frame n; omitted when unknown). Full ``repr`` precision.
    """
    chain = export.chain
    doc: dict[str, Any] = {
        "name": str(name),
        "description": str(description),
        "units": dict(YAML_UNITS),
        "model": HAYATI_MODEL,
        "source": export.source,
        "joint_types": chain.joint_types,
        "rows": [_row_document(r) for r in chain.rows],
        "base": [[float(v) for v in r] for r in np.asarray(chain.base, dtype=float)],
    }
    if export.tracked_point is not None:
        doc["tracked_point"] = [float(v) for v in export.tracked_point]
    body = dump_yaml(doc)
    header = (
        f"# {export.describe()}, exported by dhscope (SI: m, rad).\n"
        f"# {TRANSFORMS}.\n# base: world pose of frame 0; tracked_point: in frame n.\n"
    )
    return header + body


def _number(value: object, what: str, source: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{what} must be a finite number, not {value!r}", source)
    return float(value)


def _numbers(value: object, count: int, what: str, source: str) -> list[float]:
    if not isinstance(value, list) or len(value) != count:
        raise InputError(f"{what} must be a list of {count} numbers", source)
    return [_number(v, what, source) for v in value]


def hayati_from_yaml(
    text: str, source: str = "Hayati YAML"
) -> tuple[HayatiChain, np.ndarray | None]:
    """Read a :func:`hayati_yaml` file back: the chain and its tracked point.

    Raises:
        InputError: Not a Hayati YAML, units other than m/rad, or a malformed row,
            base or tracked point (one line naming ``source``).
    """
    doc, _ = load_yaml_nodes(text.removeprefix("\ufeff"), source, max_nodes=10_000)
    if not isinstance(doc, dict) or doc.get("model") != HAYATI_MODEL:
        raise InputError(f"not a Hayati model (needs model: {HAYATI_MODEL})", source)
    if doc.get("units", YAML_UNITS) != YAML_UNITS:
        raise InputError(f"units must be {YAML_UNITS}", source)
    joint_types = doc.get("joint_types")
    if not isinstance(joint_types, str) or not joint_types or set(joint_types) - {"R", "P"}:
        raise InputError("joint_types must be a string of R and P", source)
    rows_doc = doc.get("rows")
    if not isinstance(rows_doc, list) or not 1 <= len(rows_doc) <= MAX_HAYATI_ROWS:
        raise InputError(f"rows must be a list of 1..{MAX_HAYATI_ROWS} rows", source)
    if len(rows_doc) != len(joint_types):
        raise InputError(f"{len(rows_doc)} rows for joint types {joint_types}", source)
    rows: list[HayatiRow | DHRow] = []
    for i, r in enumerate(rows_doc, 1):
        kind = r.get("kind") if isinstance(r, dict) else None
        keys = {"hayati": ("theta", "a", "alpha", "beta"), "dh": ("a", "alpha", "d", "theta")}
        if kind not in keys:
            raise InputError(f"row {i}: kind must be hayati or dh", source)
        values = [_number(r.get(k), f"row {i} {k}", source) for k in keys[kind]]
        rows.append(HayatiRow(*values) if kind == "hayati" else DHRow(*values))
    base_doc = doc.get("base")
    if base_doc is None:
        base = np.eye(4)
    else:
        if not isinstance(base_doc, list) or len(base_doc) != 4:
            raise InputError("base must be a 4x4 matrix", source)
        base = np.array([_numbers(r, 4, "base row", source) for r in base_doc])
    point_doc = doc.get("tracked_point")
    point = None if point_doc is None else np.array(_numbers(point_doc, 3, "tracked_point", source))
    return HayatiChain(tuple(rows), joint_types, base), point


__all__ = [
    "HAYATI_CSV_COLUMNS",
    "HAYATI_MODEL",
    "MAX_HAYATI_ROWS",
    "NOT_APPLICABLE",
    "TRANSFORMS",
    "HayatiExport",
    "HayatiSource",
    "hayati_csv",
    "hayati_for_export",
    "hayati_from_yaml",
    "hayati_latex",
    "hayati_markdown",
    "hayati_yaml",
]
