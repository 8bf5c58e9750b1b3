"""Each step's transform A_i: its four elementary factors and their product, as text.

RoboAnalyzer shows a DH row as the matrices it multiplies; so does the Step tab and
the lecture file. Standard DH: A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i);
Craig's modified DH: A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i). The
values are the row played at the recording pose (theta or d includes the joint's
value there), so that frame i-1 times A_i is frame i as drawn. Translations in mm,
rotation entries to four decimals, by :mod:`identify.numbers`. No viser.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from dhscope.app.viewer.modified_step_model import frame_name, modified_motion_values
from dhscope.app.viewer.step_model import recording_row
from dhscope.identify.numbers import fmt_angle, fmt_length, fmt_plain
from dhscope.identify.pipeline import Identification

Elementary = Literal["Rz", "Tz", "Tx", "Rx"]
"""An elementary motion: rotation about or translation along z or x."""

ROTATION_DECIMALS = 4
"""Decimals of a matrix's rotation entries (0.0001: 0.006 deg)."""

TRANSLATION_DECIMALS = 2
"""Decimals of a matrix's translation entries, in mm (0.01 mm, as the table)."""


@dataclass(frozen=True)
class Factor:
    """One elementary factor of A_i."""

    kind: Elementary
    """Which motion."""
    symbol: str
    """The parameter as written: ``θ2``, ``d2``, ``a1``, ``α1``."""
    value: float
    """Its value (rad for R, m for T)."""

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) the factor's homogeneous matrix (m)."""
        out = np.eye(4)
        c, s = math.cos(self.value), math.sin(self.value)
        if self.kind == "Rz":
            out[:2, :2] = [[c, -s], [s, c]]
        elif self.kind == "Rx":
            out[1:3, 1:3] = [[c, -s], [s, c]]
        elif self.kind == "Tz":
            out[2, 3] = self.value
        else:
            out[0, 3] = self.value
        return out

    @property
    def label(self) -> str:
        """``Rz(θ2 = 12.30 deg)``."""
        amount = fmt_angle(self.value) if self.kind[0] == "R" else fmt_length(self.value)
        return f"{self.kind}({self.symbol} = {amount})"


def standard_factors(ident: Identification, step: int) -> tuple[Factor, ...]:
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) of standard row ``step`` (1..n) at the recording pose."""
    row = recording_row(ident, step)
    i = step
    return (
        Factor("Rz", f"θ{i}", row.theta),
        Factor("Tz", f"d{i}", row.d),
        Factor("Tx", f"a{i}", row.a),
        Factor("Rx", f"α{i}", row.alpha),
    )


def modified_factors(ident: Identification, step: int) -> tuple[Factor, ...]:
    """Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i) of modified step ``step`` (1..n+1)."""
    alpha, a, theta, d = modified_motion_values(ident, step)
    p, i = step - 1, frame_name(ident, step)
    return (
        Factor("Rx", f"α{p}", alpha),
        Factor("Tx", f"a{p}", a),
        Factor("Rz", f"θ{i}", theta),
        Factor("Tz", f"d{i}", d),
    )


def product(factors: Sequence[Factor]) -> np.ndarray:
    """(4, 4) the factors multiplied in order: A_i (m)."""
    out = np.eye(4)
    for f in factors:
        out = out @ f.matrix
    return out


def matrix_rows(matrix: np.ndarray) -> list[list[str]]:
    """A 4x4 homogeneous matrix's entries as text: rotation to four decimals, the
    translation in mm (the unit is said once, by the caller)."""
    rows = []
    for r in range(3):
        cells = [fmt_plain(float(matrix[r, c]), ROTATION_DECIMALS) for c in range(3)]
        cells.append(fmt_plain(float(matrix[r, 3]) * 1e3, TRANSLATION_DECIMALS))
        rows.append(cells)
    # The homogeneous row: 0 0 0 1, not a length.
    rows.append([fmt_plain(float(matrix[3, c]), 0) for c in range(4)])
    return rows


def _matrix_markdown(title: str, matrix: np.ndarray) -> list[str]:
    lines = [f"| {title} | | | | t (mm) |", "|---|---|---|---|---|"]
    for cells in matrix_rows(matrix):
        lines.append("| | " + " | ".join(cells) + " |")
    return lines


def transform_markdown(step: int, factors: Sequence[Factor]) -> str:
    """Markdown: A_i as its factors, each factor's matrix, and their product."""
    if not factors:
        return ""
    head = f"A{step} = " + " · ".join(f.label for f in factors)
    lines = [head, ""]
    for f in factors:
        lines += [*_matrix_markdown(f.label, f.matrix), ""]
    lines += _matrix_markdown(f"**A{step}** (product)", product(factors))
    return "\n".join(lines)


def transform_lines(step: int, factors: Sequence[Factor]) -> list[str]:
    """Plain text lines (a 3D label): A_i's factors and the product matrix."""
    if not factors:
        return []
    rows = matrix_rows(product(factors))
    width = max(len(c) for row in rows for c in row)
    out = [f"A{step} = " + " ".join(f.label for f in factors)]
    for k, row in enumerate(rows):
        cells = "  ".join(c.rjust(width) for c in row)
        out.append(f"[ {cells} ]" + ("  (t in mm)" if k == 0 else ""))
    return out


__all__ = [
    "Elementary",
    "Factor",
    "matrix_rows",
    "modified_factors",
    "product",
    "standard_factors",
    "transform_lines",
    "transform_markdown",
]
