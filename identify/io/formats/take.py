"""What a tracker file holds once read: times, markers and rigid bodies, declared units.

Every format reader (:mod:`identify.formats`) returns a :class:`Take`; this module
owns what happens next, the same for every format: choosing the tracked marker or
rigid body (``--marker``; static markers on the base ignored with a note; several
moving ones refused with their names), dropping gap samples (blank or NaN cells)
and counting them, and the length unit (the file's own header, ``--units``
overriding it, the magnitudes when the file declares none).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from dhscope.identify.errors import RecordingError
from dhscope.identify.io.recording import MAX_ABS_COORDINATE, LengthUnit, UnitsOption

UpAxis = Literal["X", "Y", "Z"]
"""The vertical axis of a tracker's world frame (the identification needs none: the
base frame comes from axis 1; it is reported so the numbers can be read)."""

METRES_PER_UNIT: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
"""Length units tracker files declare, in metres."""

_UNIT_WORDS: dict[str, str] = {
    "m": "m",
    "meter": "m",
    "meters": "m",
    "metre": "m",
    "metres": "m",
    "cm": "cm",
    "centimeter": "cm",
    "centimeters": "cm",
    "centimetre": "cm",
    "centimetres": "cm",
    "mm": "mm",
    "millimeter": "mm",
    "millimeters": "mm",
    "millimetre": "mm",
    "millimetres": "mm",
}

UnitDecision = Callable[[Sequence[np.ndarray], UnitsOption], tuple[LengthUnit, str]]
"""How a unit is decided from the magnitudes (``readers.decide_units``)."""

STATIC_SPAN = 5e-3
"""A marker whose positions span less than this (m, largest axis) did not move with
the arm: it is on the base or the floor, and ignored (with a note)."""

MIN_VALID_SAMPLES = 3
"""A marker needs this many samples without gaps to trace anything."""


def unit_from_word(word: str, source: str, where: str) -> str:
    """The unit (m, cm, mm) a header names, e.g. ``Millimeters``; refused if unknown."""
    key = word.strip().strip('"').lower()
    if key not in _UNIT_WORDS:
        raise RecordingError(f"unknown length unit {word.strip()!r} in {where}", source)
    return _UNIT_WORDS[key]


@dataclass(frozen=True)
class Take:
    """A tracker file's content in the file's own unit, gaps as NaN."""

    source: str
    """File path (for messages)."""
    format: str
    """Which format it was read as (``motive``, ``vicon``, ``qtm``, ``trc``, ``c3d``,
    ``parquet``, ``feather``, ``npy``)."""
    markers: dict[str, np.ndarray]
    """Name -> (N, 3) positions, file unit, NaN where the marker was not seen."""
    times: np.ndarray | None = None
    """(N,) sample times (s), from the file or its rate; None when it has neither."""
    rotations: dict[str, np.ndarray] = field(default_factory=dict)
    """Rigid-body name -> (N, 4) orientation quaternions (x, y, z, w)."""
    rigid_bodies: tuple[str, ...] = ()
    """Names in ``markers`` that are rigid bodies (their pose's position)."""
    unit: str | None = None
    """The declared length unit (m, cm, mm), None when the file declares none."""
    unit_where: str = ""
    """Where the unit was declared, for the report (e.g. ``Length Units``)."""
    up_axis: UpAxis | None = None
    """The world frame's vertical axis, when known."""
    up_where: str = ""
    """How it is known (``header``, ``the format's default``)."""
    rate: float | None = None
    """Sample rate (Hz), when declared."""


@dataclass(frozen=True)
class Selected:
    """The tracked marker or rigid body of a take, in metres, gaps dropped."""

    name: str
    """The marker or rigid body."""
    points: np.ndarray
    """(N, 3) positions (m)."""
    times: np.ndarray | None
    """(N,) times (s) of those samples."""
    orientations: np.ndarray | None
    """(N, 4) quaternions (x, y, z, w) of a rigid body, else None."""
    unit: str
    """The file's unit (m, cm, mm)."""
    notes: tuple[str, ...]
    """What was decided: unit, up axis, marker, static markers, gaps."""


def _columns(points: np.ndarray) -> np.ndarray:
    """(3, N) contiguous copy: numpy reduces long contiguous rows ~10x faster than
    (N, 3) rows (a million-sample take would spend a second here otherwise)."""
    return np.ascontiguousarray(np.asarray(points, dtype=float).T)


def _plain_span(cols: np.ndarray) -> float:
    """Largest per-axis extent of (3, N) columns by plain min/max (one SIMD pass each,
    no temporaries). A NaN or infinity propagates, so a finite answer also proves
    every sample finite: no gap to look for."""
    return float((cols.max(axis=1) - cols.min(axis=1)).max()) if cols.size else 0.0


def _span(cols: np.ndarray, plain: float | None = None) -> float:
    """Largest per-axis extent of (3, N) columns, gaps ignored (``plain``: the
    :func:`_plain_span` already computed)."""
    span = _plain_span(cols) if plain is None else plain
    if math.isfinite(span):
        return span  # only takes with gaps pay the NaN-aware pass below
    if not np.isfinite(cols).any():
        return 0.0
    with np.errstate(invalid="ignore"):
        return float((np.nanmax(cols, axis=1) - np.nanmin(cols, axis=1)).max())


def _finite_rows(cols: np.ndarray) -> np.ndarray:
    """Samples of (k, N) columns without a gap in any of them."""
    out = np.isfinite(cols[0])
    for k in range(1, cols.shape[0]):
        out &= np.isfinite(cols[k])
    return out


def select(
    take: Take,
    *,
    marker: str | None = None,
    units: UnitsOption = "auto",
    decide: UnitDecision | None = None,
) -> Selected:
    """Choose the tracked marker, convert it to metres and drop its gaps.

    Args:
        take: What the file holds.
        marker: ``--marker``: the marker or rigid body to use (exact name, or the
            part after ``Subject:``); None chooses the one that moves.
        units: ``auto`` (the file's declared unit, else the magnitudes), ``m`` or
            ``mm`` (override the file).
        decide: ``readers.decide_units``-like callable for files without a unit.

    Raises:
        RecordingError: unknown marker, several moving markers, nothing moving,
            too few samples without gaps.
    """
    names = list(take.markers)
    if not names:
        raise RecordingError(f"no markers or rigid bodies in this {take.format} file", take.source)
    scale_guess = METRES_PER_UNIT.get(take.unit or "m", 1.0)
    notes: list[str] = []
    plain: dict[str, float] = {}
    if marker is not None:
        chosen = _match(marker, names, take)
    else:
        moving = []
        for n in names:
            cols = _columns(take.markers[n])
            plain[n] = _plain_span(cols)
            if _span(cols, plain[n]) * scale_guess >= STATIC_SPAN:
                moving.append(n)
        static = [n for n in names if n not in moving]
        bodies = [n for n in moving if n in take.rigid_bodies]
        if len(bodies) == 1:
            chosen = bodies[0]
            others = [n for n in moving if n != chosen]
            if others:
                notes.append(
                    f"rigid body {chosen} used; its and other moving markers ignored: "
                    + ", ".join(others)
                )
        elif len(moving) == 1:
            chosen = moving[0]
        elif not moving:
            raise RecordingError(
                f"no marker moved by {STATIC_SPAN * 1e3:g} mm or more: " + ", ".join(names),
                take.source,
            )
        else:
            raise RecordingError(
                f"{len(moving)} moving markers ({', '.join(moving)}): choose one with --marker",
                take.source,
            )
        if static:
            notes.append(
                f"static markers ignored (moved < {STATIC_SPAN * 1e3:g} mm): " + ", ".join(static)
            )
    points = np.asarray(take.markers[chosen], dtype=float)
    quats = take.rotations.get(chosen)
    if math.isfinite(plain.get(chosen, math.nan)):
        valid = np.ones(len(points), dtype=bool)  # its span proved it has no gap
    else:
        valid = _finite_rows(_columns(points))
    if quats is not None:
        qcols = _columns(quats)
        valid &= _finite_rows(qcols) & (np.abs(qcols).sum(axis=0) > 0)
    gaps = len(valid) - int(np.count_nonzero(valid))
    if len(valid) - gaps < MIN_VALID_SAMPLES:
        raise RecordingError(
            f"marker {chosen}: only {len(valid) - gaps} of {len(points)} samples without gaps",
            take.source,
        )
    kept = points[valid] if gaps else points
    _check_magnitudes(kept, None if quats is None else quats[valid], chosen, take.source)
    unit, unit_note = _unit(take, units, kept, decide)
    # Always a fresh C-contiguous (N, 3) array the recording owns: a reader's arrays may
    # be views of a file's pages or (3, N) columns seen transposed, and nothing
    # downstream may depend on that (a layout-dependent in-place edit once moved
    # every axis of a binary recording by its first sample).
    metres = np.multiply(kept, METRES_PER_UNIT[unit], order="C")
    times = None if take.times is None else np.array(take.times, dtype=float)
    if times is not None and gaps:
        times = times[valid]
    notes.insert(0, unit_note)
    kind = "rigid body" if chosen in take.rigid_bodies else "marker"
    notes.insert(1, f"{take.format} file, {kind} {chosen}")
    if take.up_axis:
        notes.append(f"up axis {take.up_axis} ({take.up_where}); the base frame comes from axis 1")
    if gaps:
        notes.append(f"{gaps} of {len(points)} samples with gaps (not seen) dropped")
    if quats is not None:
        notes.append("orientation present: revolute axis directions from it")
    return Selected(
        name=chosen,
        points=metres,
        times=times,
        orientations=None if quats is None else np.array(quats, dtype=float, order="C")[valid],
        unit=unit,
        notes=tuple(f"{_short(take.source)}: {n}" for n in notes),
    )


MAX_ABS_QUATERNION = 1e5
"""Largest quaternion component accepted: exporters write unit quaternions (some
unnormalised, none by orders of magnitude); beyond this a square overflows."""


def _check_magnitudes(points: np.ndarray, quats: np.ndarray | None, name: str, source: str) -> None:
    """Refuse coordinates beyond the plain files' bound (1e5 in the file's unit) and
    absurd quaternions, before any arithmetic (a 1e308 made eigen-solvers fail)."""
    largest = float(np.abs(points).max()) if points.size else 0.0
    if largest > MAX_ABS_COORDINATE:
        raise RecordingError(
            f"marker {name}: coordinate {largest:.6g} is beyond {MAX_ABS_COORDINATE:g} (in "
            "the file's unit): not a robot recording",
            source,
        )
    if quats is not None and quats.size and float(np.abs(quats).max()) > MAX_ABS_QUATERNION:
        raise RecordingError(
            f"rigid body {name}: quaternion component {float(np.abs(quats).max()):.6g} is "
            f"beyond {MAX_ABS_QUATERNION:g}: not an orientation",
            source,
        )


def _short(source: str) -> str:
    return source.replace("\\", "/").rsplit("/", 1)[-1]


def _match(marker: str, names: list[str], take: Take) -> str:
    if marker in names:
        return marker
    tails = [n for n in names if n.rsplit(":", 1)[-1] == marker]
    if len(tails) == 1:
        return tails[0]
    raise RecordingError(
        f"no marker or rigid body {marker!r}; the file has: " + ", ".join(names), take.source
    )


def _unit(
    take: Take, units: UnitsOption, points: np.ndarray, decide: UnitDecision | None
) -> tuple[str, str]:
    if units not in ("auto", "m", "mm"):
        raise RecordingError(f"units must be auto, m or mm, not {units!r}", "--units")
    if units != "auto":
        note = f"units: {units} (given)"
        if take.unit and take.unit != units:
            note += f"; overrides {take.unit} declared in {take.unit_where}"
        return units, note
    if take.unit:
        return take.unit, f"units: {take.unit} (from {take.unit_where})"
    if decide is None:
        return "m", "units: m (the file declares none)"
    unit, note = decide([points], "auto")
    return unit, note + " (the file declares none)"


def times_from_rate(count: int, rate: float | None) -> np.ndarray | None:
    """Sample times from a declared rate, when positive and finite."""
    if rate is None or not math.isfinite(rate) or rate <= 0:
        return None
    return np.arange(count, dtype=float) / rate


__all__ = [
    "MAX_ABS_QUATERNION",
    "METRES_PER_UNIT",
    "STATIC_SPAN",
    "Selected",
    "Take",
    "UnitDecision",
    "UpAxis",
    "select",
    "times_from_rate",
    "unit_from_word",
]
