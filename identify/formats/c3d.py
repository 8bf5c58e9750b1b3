"""C3D (the biomechanics binary standard), read with ``ezc3d``.

``ezc3d`` (pyomeca, MIT, C++ with Python wheels for 3.8-3.13) is the maintained C3D
reader: it handles the three processor formats (Intel, DEC, MIPS), integer and float
storage and the parameter section, which a hand-written reader would each get wrong
in some exporter's files. Points: ``POINT:LABELS``, ``POINT:UNITS``, ``POINT:RATE``;
a negative residual marks a sample not seen (ezc3d reads it as NaN).
"""

from __future__ import annotations

import os
import tempfile
from typing import Any, cast

import numpy as np

from dhscope.identify.errors import RecordingError
from dhscope.identify.formats.take import Take, UpAxis, times_from_rate, unit_from_word


def read_c3d(data: bytes, source: str) -> Take:
    """Parse a C3D file (its bytes: ezc3d reads from a path, so a temporary copy)."""
    try:
        import ezc3d
    except ImportError:  # pragma: no cover - a dependency
        raise RecordingError("reading C3D needs the ezc3d package", source) from None
    fd, path = tempfile.mkstemp(suffix=".c3d")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        try:
            c3d = ezc3d.c3d(path)
        except (RuntimeError, ValueError, IndexError) as exc:
            raise RecordingError(f"not a readable C3D file ({exc})", source) from None
    finally:
        os.unlink(path)
    params = c3d["parameters"]["POINT"]
    labels = [str(s).strip() for s in params["LABELS"]["value"]]
    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, markers, frames)
    if points.ndim != 3 or points.shape[1] == 0:
        raise RecordingError("C3D file holds no points", source)
    meta_points = c3d["data"].get("meta_points", {})
    residuals = meta_points.get("residuals") if meta_points else None
    markers = {}
    for i, name in enumerate(labels[: points.shape[1]]):
        xyz = points[:3, i, :].T.copy()
        if residuals is not None:
            xyz[np.asarray(residuals)[0, i, :] < 0] = np.nan
        markers[name or f"point{i + 1}"] = xyz
    unit_values = params.get("UNITS", {}).get("value", [])
    unit = str(unit_values[0]).strip() if len(unit_values) else ""
    rate_values = params.get("RATE", {}).get("value", [])
    rate = float(rate_values[0]) if len(rate_values) else None
    up, up_where = _up_axis(params)
    return Take(
        source=source,
        format="C3D",
        markers=markers,
        times=times_from_rate(points.shape[2], rate),
        unit=unit_from_word(unit, source, "POINT:UNITS") if unit else None,
        unit_where="POINT:UNITS",
        up_axis=up,
        up_where=up_where,
        rate=rate,
    )


def _up_axis(params: dict[str, Any]) -> tuple[UpAxis | None, str]:
    """POINT:Y_SCREEN names the axis drawn up on screen (``+Z`` in most labs)."""
    value = params.get("Y_SCREEN", {}).get("value", [])
    if len(value):
        axis = str(value[0]).strip().lstrip("+-").upper()
        if axis in ("X", "Y", "Z"):
            return cast(UpAxis, axis), "POINT:Y_SCREEN"
    return None, ""


__all__ = ["read_c3d"]
