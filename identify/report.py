"""Reports of an identification: the JSON document other tools read, and the text table.

The JSON/YAML document is in SI units (declared in its ``units`` block); the
text report is for people: millimetres and degrees.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dhscope.identify.pipeline import Identification

DOCUMENT_UNITS = {"length": "m", "angle": "rad"}


def _num(value: float) -> float | None:
    """JSON has no NaN: absent quantities (a prismatic joint's radius) are null."""
    return None if value is None or not math.isfinite(value) else float(value)


def _mat(m: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(m)]


def to_document(ident: Identification) -> dict[str, Any]:
    """The identification as plain data (SI units), for JSON and YAML."""
    table = ident.table
    doc: dict[str, Any] = {
        "units": dict(DOCUMENT_UNITS),
        "joint_types": table.joint_types,
        "base": _mat(table.base),
        "dh": [{"a": r.a, "alpha": r.alpha, "d": r.d, "theta": r.theta} for r in table.rows],
        "frames": [_mat(f.pose) for f in ident.frames],
        "home": [float(v) for v in ident.home],
        "joints": [],
        "relations": [],
        "conventions": ident.conventions.describe(),
        "warnings": list(ident.warnings),
        "notes": list(ident.notes),
    }
    for j, axis in enumerate(ident.axes):
        entry: dict[str, Any] = {
            "type": axis.joint_type,
            "point": [float(v) for v in axis.point],
            "direction": [float(v) for v in axis.direction],
        }
        if ident.fits is not None:
            fit = ident.fits[j]
            revolute = axis.joint_type == "R"
            entry.update(
                radius=_num(fit.radius),
                rms_radial=_num(fit.rms_radial),
                rms_plane=_num(fit.rms_plane),
                arc_deg=_num(math.degrees(fit.span)) if revolute else None,
                travel=None if revolute else _num(fit.span),
                samples=fit.samples,
                method=fit.method,
                outliers=len(fit.outliers),
                direction_source=fit.direction_source,
            )
        doc["joints"].append(entry)
    for step in ident.frames[1:-1]:
        rel = step.relation
        assert rel is not None
        doc["relations"].append(
            {
                "joints": [step.index, step.index + 1],
                "kind": rel.kind,
                "angle_deg": math.degrees(rel.angle),
                "distance": rel.distance,
                "real": rel.real,
                "dual": rel.dual,
                "parallel_margin": rel.parallel_margin,
                "meet_margin": rel.meet_margin,
                "rule": step.rule,
            }
        )
    if ident.comparison is not None:
        comp = ident.comparison
        doc["nominal"] = {
            "dh": [
                {"a": r.a, "alpha": r.alpha, "d": r.d, "theta": r.theta} for r in comp.nominal.rows
            ],
            "difference": [
                dict(zip(("a", "alpha", "d", "theta"), map(float, row), strict=True))
                for row in comp.difference
            ],
            "fk_rms": comp.fk_rms,
            "fk_max": comp.fk_max,
            "fk_samples": comp.samples,
        }
    return doc


def _shown(value: float) -> float:
    """Rounded as printed, without a "-0.0000" for a value that rounds to zero."""
    return round(value, 4) + 0.0


def _row_text(i: int, jt: str, vals: np.ndarray) -> str:
    a, alpha, d, theta = vals
    return (
        f"{i:>3} {jt:>2} {_shown(a * 1e3):>12.4f} {_shown(math.degrees(alpha)):>11.4f} "
        f"{_shown(d * 1e3):>12.4f} {_shown(math.degrees(theta)):>11.4f}"
    )


def format_text(ident: Identification) -> str:
    """A report for people: DH table (mm, deg), relations, fit quality, warnings."""
    table = ident.table
    conv = ident.conventions
    lines = [f"Standard DH ({table.joint_types}), conventions: {conv.preset}", ""]
    lines.append("  i  T       a (mm)  alpha (deg)       d (mm)  theta (deg)")
    for i, (jt, row) in enumerate(zip(table.joint_types, table.as_array(), strict=True), start=1):
        lines.append(_row_text(i, jt, row))
    if not np.allclose(table.base, np.eye(4)):
        lines += ["", "base (frame 0 in the world, m):"]
        lines += ["  " + " ".join(f"{v:>10.6f}" for v in row) for row in table.base]
    if ident.comparison is not None:
        comp = ident.comparison
        lines += [
            "",
            "difference to nominal:",
            "  i  T      da (mm) dalpha (deg)      dd (mm) dtheta (deg)",
        ]
        for i, (jt, row) in enumerate(
            zip(table.joint_types, comp.difference, strict=True), start=1
        ):
            lines.append(_row_text(i, jt, row))
        lines.append(
            f"forward kinematics vs nominal over {comp.samples} random configurations: "
            f"RMS {comp.fk_rms * 1e3:.3f} mm, max {comp.fk_max * 1e3:.3f} mm"
        )
    lines += ["", "axis pairs:"]
    for step in ident.frames[1:-1]:
        rel = step.relation
        assert rel is not None
        lines.append(
            f"  {step.index}-{step.index + 1}: {rel.kind:<12} "
            f"angle {math.degrees(rel.angle):9.4f} deg  distance {rel.distance * 1e3:10.4f} mm"
        )
    if ident.fits is not None:
        lines += [
            "",
            "fits:",
            "  j  T  samples  radius (mm)  rms radial (mm)  rms plane (mm)  arc (deg)",
        ]
        for j, fit in enumerate(ident.fits, start=1):
            revolute = fit.axis.joint_type == "R"
            radius = f"{fit.radius * 1e3:11.3f}" if revolute else f"{'-':>11}"
            plane = f"{fit.rms_plane * 1e3:14.4f}" if revolute else f"{'-':>14}"
            span = f"{math.degrees(fit.span):9.2f}" if revolute else f"{fit.span * 1e3:6.1f} mm"
            lines.append(
                f"  {j}  {fit.axis.joint_type}  {fit.samples:7d}  {radius}  "
                f"{fit.rms_radial * 1e3:15.4f}  {plane}  {span}"
            )
    if ident.notes:
        lines += ["", "notes:"] + [f"  {n}" for n in ident.notes]
    if ident.warnings:
        lines += ["", "warnings:"] + [f"  {w}" for w in ident.warnings]
    return "\n".join(lines) + "\n"


__all__ = ["DOCUMENT_UNITS", "format_text", "to_document"]
