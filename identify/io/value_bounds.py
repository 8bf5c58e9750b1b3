"""The bounds of the values people type: joint values at the recording pose and
tracked-point offsets.

Every way in (``--home``, ``--tracked-offset``, a ``recording.yaml``, the viewer's
fields, the Python API) is checked by these functions, so the rule and its words are
the same everywhere: a value is said back in the unit it was typed in (degrees for a
revolute joint, metres or millimetres for lengths). The bounds are the schema's
(:data:`MAX_ABS_ANGLE`, :data:`MAX_ABS_LENGTH`, which the schema's checks use too): no
joint turns 100 times, no arm is a kilometre long, and a 1e308 never reaches the
arithmetic (where it became hangs, overflows and 600 m tables).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np

from dhscope.identify.errors import InputError

MAX_ABS_LENGTH: float = 1e3
"""Largest accepted length (m): no arm is a kilometre long; this keeps absurd or
hostile numbers (1e308) out of the arithmetic. (Defined here, not in
:mod:`identify.schema`, which imports it: a check of ``--home`` need not import msgspec
and yaml, ~50 ms of every identification.)"""

MAX_ABS_ANGLE: float = 200 * math.pi
"""Largest accepted angle (rad): 100 turns, beyond any multi-turn joint's limit."""

ShownLength = Literal["m", "mm"]
"""The unit a length was typed in, for the message."""

ShownAngle = Literal["deg", "rad"]
"""The unit an angle was typed in (options and fields: deg; ``recording.yaml``: rad)."""

_PER_METRE: dict[str, float] = {"m": 1.0, "mm": 1e3}


def _length(value: float, unit: ShownLength) -> str:
    return f"{value * _PER_METRE[unit]:g} {unit}"


def _angle(value: float, unit: ShownAngle) -> str:
    return f"{math.degrees(value):g} deg" if unit == "deg" else f"{value:g} rad"


def joint_value_problem(
    value: float, joint_type: str, length: ShownLength = "m", angle: ShownAngle = "deg"
) -> str | None:
    """What is wrong with a joint value (rad for R, m for P), or None.

    Args:
        value: The value in SI.
        joint_type: ``R`` or ``P``.
        length: The unit prismatic values were typed in (for the message).
        angle: The unit revolute values were typed in (for the message).
    """
    revolute = joint_type == "R"
    limit = MAX_ABS_ANGLE if revolute else MAX_ABS_LENGTH
    if math.isfinite(value) and abs(value) <= limit:
        return None
    shown = _angle(value, angle) if revolute else _length(value, length)
    bound = f"{_angle(limit, angle)} (100 turns)" if revolute else _length(limit, length)
    return f"{shown} is beyond +-{bound}"


def check_home(
    home: Sequence[float] | np.ndarray,
    joint_types: str,
    source: str,
    *,
    length: ShownLength = "m",
) -> None:
    """Refuse joint values at the recording pose beyond the bounds (or not finite).

    Args:
        home: Per joint, rad (R) or m (P).
        joint_types: ``R``/``P`` per joint (extra values are checked as lengths).
        source: The option, field or file, for the message.
        length: The unit prismatic values were typed in.

    Raises:
        InputError: ``source: joint i: <value> is beyond +-<bound>``.
    """
    for i, value in enumerate(np.asarray(home, dtype=float).reshape(-1), start=1):
        jt = joint_types[i - 1] if i <= len(joint_types) else "P"
        problem = joint_value_problem(float(value), jt, length)
        if problem:
            raise InputError(f"joint {i}: {problem}", source)


def tracked_offset_problem(
    offset: Sequence[float] | np.ndarray, length: ShownLength = "m"
) -> str | None:
    """What is wrong with a tracked-point offset (m, 3 values), or None."""
    values = np.asarray(offset, dtype=float).reshape(-1)
    if values.shape != (3,):
        return f"expected 3 values (x, y, z), got {values.size}"
    if np.isfinite(values).all() and float(np.abs(values).max()) <= MAX_ABS_LENGTH:
        return None
    worst = float(values[np.argmax(np.where(np.isfinite(values), np.abs(values), np.inf))])
    return f"{_length(worst, length)} is beyond +-{_length(MAX_ABS_LENGTH, length)}"


def check_tracked_offset(
    joint: int, offset: Sequence[float] | np.ndarray, source: str, *, length: ShownLength = "m"
) -> None:
    """Refuse a tracked offset beyond the length bound (or not finite).

    Raises:
        InputError: ``source: joint j: <value> is beyond +-<bound>``.
    """
    problem = tracked_offset_problem(offset, length)
    if problem:
        raise InputError(f"joint {joint}: {problem}", source)


PLAUSIBLE_SPAN_M: tuple[float, float] = (5e-3, 20.0)
"""The extent of a whole recording (m, all joints) an arm can make. Below 5 mm (a
tracker's static-marker threshold) or above 20 m (beyond the largest arms and
gantries), a unit is wrong: a header that says m over millimetres makes a 300 km arm."""


def recording_size_warning(points: Sequence[np.ndarray]) -> str | None:
    """A warning when the whole recording is implausibly small or large for an arm.

    Args:
        points: Per joint, (N, 3) points (m) as identified.
    """
    finite = [p for p in points if len(p)]
    if not finite:
        return None
    # Column by column: a reduction along axis 0 of (N, 3) rows is ~15x slower in numpy
    # (its inner loop is 3 long), 0.1 s of every 7 x 200k identification.
    lo = np.array([min(float(p[:, k].min()) for p in finite) for k in range(3)])
    hi = np.array([max(float(p[:, k].max()) for p in finite) for k in range(3)])
    extent = float(np.linalg.norm(hi - lo))
    smallest, largest = PLAUSIBLE_SPAN_M
    if smallest <= extent <= largest:
        return None
    size = f"{extent * 1e3:.3g} mm" if extent < 1 else f"{extent:.4g} m"
    return (
        f"the recording spans {size}, {'less' if extent < smallest else 'more'} than any arm "
        f"({smallest * 1e3:g} mm .. {largest:g} m): is its unit right? (the notes say where "
        "it came from; --units overrides it)"
    )


__all__ = [
    "MAX_ABS_ANGLE",
    "MAX_ABS_LENGTH",
    "PLAUSIBLE_SPAN_M",
    "ShownAngle",
    "ShownLength",
    "check_home",
    "check_tracked_offset",
    "joint_value_problem",
    "recording_size_warning",
    "tracked_offset_problem",
]
