"""Values people type and read in the panels: degrees and millimetres to SI and back.

Every parser keeps what was typed (no rounding to a widget's step) and refuses with
the value as typed, in one line naming the field (:class:`InputError`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dhscope.app import options
from dhscope.identify.errors import InputError

MM_PER_M = 1e3
"""Lengths are typed and shown in millimetres."""


def format_home(home: Sequence[float] | np.ndarray, joint_types: str) -> str:
    """Joint values as typed: degrees for R, millimetres for P."""
    parts = [
        f"{math.degrees(v):g}" if t == "R" else f"{v * MM_PER_M:g}"
        for v, t in zip(home, joint_types, strict=False)
    ]
    return ", ".join(parts)


def parse_home(text: str, joint_types: str) -> tuple[float, ...]:
    """Typed initial positions (deg for R, mm for P) to SI."""
    home = options.parse_home(text, joint_types, option="initial positions", length="mm")
    return tuple(float(v) for v in home)


def parse_joint_types(text: str) -> str:
    """Typed joint types (``RRPR``)."""
    return options.parse_joint_types(text, option="joint types")


def format_offsets(offsets: dict[int, np.ndarray]) -> str:
    """Tracked offsets as typed: ``3: 100, 0, 0`` (mm), ``;`` between joints."""
    return "; ".join(
        f"{j}: " + ", ".join(f"{v * MM_PER_M:g}" for v in off) for j, off in sorted(offsets.items())
    )


def parse_offsets(text: str) -> tuple[tuple[int, tuple[float, float, float]], ...]:
    """Typed tracked offsets (``3: 100, 0, 0; 4: 0 0 10``, mm) to SI."""
    items = [part for part in text.split(";") if part.strip()]
    offsets = options.parse_tracked_offsets(items, option="tracked offset", length="mm")
    return tuple((j, (float(v[0]), float(v[1]), float(v[2]))) for j, v in offsets.items())


def parse_order(text: str) -> tuple[str, ...]:
    """Typed joint order: file names separated by commas."""
    return tuple(name.strip() for name in text.split(",") if name.strip())


def parse_positive(text: str, field: str) -> float:
    """A typed positive number, exactly as typed (``0.003``, ``5e-4``).

    Raises:
        InputError: Not a finite positive number; the message quotes what was typed.
    """
    typed = text.strip()
    try:
        value = float(typed)
    except ValueError:
        raise InputError(f"expected a positive number, got {typed!r}", field) from None
    if not math.isfinite(value) or value <= 0:
        raise InputError(f"must be a positive number, got {typed!r}", field)
    return value


def parse_nonnegative(text: str, field: str) -> float:
    """A typed number >= 0, exactly as typed (a noise of ``0`` or ``0.0005``).

    Raises:
        InputError: Not a finite number >= 0; the message quotes what was typed.
    """
    typed = text.strip()
    try:
        value = float(typed)
    except ValueError:
        raise InputError(f"expected a number >= 0, got {typed!r}", field) from None
    if not math.isfinite(value) or value < 0:
        raise InputError(f"must be a number >= 0, got {typed!r}", field)
    return value


def format_number(value: float) -> str:
    """A number as a person would type it back: up to 9 significant digits, no trailing
    zeros (``0.003``, not ``0.0030000``)."""
    return f"{value:.9g}"


__all__ = [
    "MM_PER_M",
    "format_home",
    "format_number",
    "format_offsets",
    "parse_home",
    "parse_joint_types",
    "parse_nonnegative",
    "parse_offsets",
    "parse_order",
    "parse_positive",
]
