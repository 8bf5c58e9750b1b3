"""How lengths and angles are written for people: one format, used by scene and tables.

Lengths: millimetres below :data:`MM_BELOW` (10 m), then metres, then kilometres
from :data:`KM_FROM` on, always two decimals ("112.37 mm", "914.55 m", "1.19 km"):
the strict common normal of a nearly parallel pair can land kilometres away, and
"1.290e+06 mm" or "914667.12 mm" reads as noise. Angles: degrees, four decimals
under 1 degree (near-parallel pairs are a few thousandths apart), else two.
Pure Python; SI (m, rad) in, text out.
"""

from __future__ import annotations

import math

MM_BELOW = 10.0
"""Lengths under this (m) are written in mm: every link of an arm, to 0.01 mm."""

KM_FROM = 1000.0
"""Lengths from this (m) on are written in km."""

DECIMALS = 2
"""Decimals of every length (0.01 mm resolution for link lengths)."""

FINE_DECIMALS = 3
"""Decimals of forward-kinematics differences (µm resolution in mm): a moved normal
on axes 0.004 deg apart changes the robot by a few µm, which two decimals round away."""

PLUS_MINUS = "±"
"""How "plus or minus" is written (never "+-")."""

SMALL_ANGLE_DEG = 1.0
"""Angles under this (deg) get four decimals instead of two."""


def _no_minus_zero(value: float, decimals: int) -> float:
    # round(..) + 0.0: a value that rounds to zero prints as 0.00, not -0.00.
    return round(value, decimals) + 0.0


def fmt_length(metres: float, decimals: int = DECIMALS) -> str:
    """A length for text: mm below 10 m, m below 1 km, km above, two decimals.

    Args:
        metres: The length (m).
        decimals: Decimals (default :data:`DECIMALS`); :data:`FINE_DECIMALS` for
            forward-kinematics differences of a few µm.

    >>> fmt_length(0.11237), fmt_length(914.55), fmt_length(1190.0), fmt_length(7e-6, 3)
    ('112.37 mm', '914.55 m', '1.19 km', '0.007 mm')
    """
    if not math.isfinite(metres):
        return f"{metres} m"
    size = abs(metres)
    if size < MM_BELOW:
        return f"{_no_minus_zero(metres * 1e3, decimals):.{decimals}f} mm"
    if size < KM_FROM:
        return f"{_no_minus_zero(metres, decimals):.{decimals}f} m"
    return f"{_no_minus_zero(metres / 1e3, decimals):,.{decimals}f} km"


def fmt_plain(value: float, decimals: int) -> str:
    """A plain number (a matrix entry), ``decimals`` decimals, no signed zero.

    >>> fmt_plain(-0.00001, 4), fmt_plain(0.70710678, 4)
    ('0.0000', '0.7071')
    """
    if not math.isfinite(value):
        return str(value)
    return f"{_no_minus_zero(value, decimals):.{decimals}f}"


def fmt_count(value: float) -> str:
    """A large dimensionless figure (a condition number), to the unit with thousands
    separators: ``117,449``.

    >>> fmt_count(117449.3), fmt_count(12.6)
    ('117,449', '13')
    """
    if not math.isfinite(value):
        return str(value)
    return f"{round(value) + 0:,d}"


def fmt_angle(radians: float) -> str:
    """An angle in degrees for text: four decimals under 1 deg, else two."""
    deg = math.degrees(radians)
    if abs(deg) < SMALL_ANGLE_DEG:
        return f"{_no_minus_zero(deg, 4):.4f} deg"
    return f"{_no_minus_zero(deg, 2):.2f} deg"


__all__ = [
    "DECIMALS",
    "FINE_DECIMALS",
    "KM_FROM",
    "MM_BELOW",
    "PLUS_MINUS",
    "fmt_angle",
    "fmt_count",
    "fmt_length",
    "fmt_plain",
]
