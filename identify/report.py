"""Reports of an identification: the JSON document other tools read, and the text table.

The JSON/YAML document is in SI units (declared in its ``units`` block); the
text report is for people: millimetres and degrees.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dhscope.identify.kinematics import frame_poses
from dhscope.identify.pipeline import Identification
from dhscope.identify.refinement import Refinement, home_point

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
    point = tracked_point(ident)
    if point is not None:
        doc["tracked_point"] = [float(v) for v in point]
    if ident.refinement is not None:
        _refinement_document(doc, ident.refinement)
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


def tracked_point(ident: Identification) -> np.ndarray | None:
    """The tracked point in frame n (m): refined, else where the joints' loci meet."""
    if ident.refinement is not None:
        return ident.refinement.tracked_point
    if not ident.fits:
        return None
    frame_n = frame_poses(ident.table, ident.home)[-1]
    return (np.linalg.inv(frame_n) @ np.append(home_point(ident.fits), 1.0))[:3]


def _refinement_document(doc: dict[str, Any], ref: Refinement) -> None:
    """The issue-8 additions: dh[i].std, refinement, predicted_fk_error, correlation."""
    unc = ref.uncertainty
    for i, row in enumerate(doc["dh"], start=1):
        row["std"] = ref.row_std(i)
    block: dict[str, Any] = {
        "residual_rms": ref.residual_rms,
        "initial_residual_rms": ref.initial_residual_rms,
        "residual_rms_joint": list(ref.residual_rms_joint),
        "noise": unc.noise,
        "noise_joint": list(unc.noise_joint),
        "samples": ref.samples,
        "iterations": ref.iterations,
        "converged": ref.converged,
        "loss": ref.loss,
        "scale": ref.scale,
        "downweighted": ref.downweighted,
        "held": list(ref.held),
        "flags": list(unc.flags),
        "fk_change": {"rms": ref.fk_change_rms, "max": ref.fk_change_max},
        "initial_dh": [
            {"a": r.a, "alpha": r.alpha, "d": r.d, "theta": r.theta} for r in ref.initial_table.rows
        ],
        "initial_tracked_point": [float(v) for v in ref.initial_tracked_point],
        "base_std": {k: unc.std_of(f"base.{k}") for k in ("tx", "ty", "tz", "rx", "ry", "rz")},
        "tracked_point_std": [unc.std_of(f"point.{c}") for c in "xyz"],
    }
    if ref.own_points:
        block["tracked_points"] = {str(j): [float(v) for v in p] for j, p in ref.own_points.items()}
    hay = ref.hayati
    if hay is not None:
        block["hayati"] = {
            "rows": list(hay.rows),
            "residual_rms_dh": hay.residual_rms_dh,
            "residual_rms_hayati": hay.residual_rms_hayati,
            "chi2": hay.chi2,
            "dof": hay.dof,
            "p_value": hay.p_value,
            "supported": hay.supported,
            "fk_difference": {"rms": hay.fk_difference_rms, "max": hay.fk_difference_max},
            "converged": hay.converged,
            "base": _mat(hay.chain.base),
            "tracked_point": [float(v) for v in hay.tracked_point],
            "chain": [
                {
                    "kind": "hayati",
                    **{k: float(getattr(r, k)) for k in ("theta", "a", "alpha", "beta")},
                }
                if i + 1 in hay.rows
                else {
                    "kind": "dh",
                    **{k: float(getattr(r, k)) for k in ("a", "alpha", "d", "theta")},
                }
                for i, r in enumerate(hay.chain.rows)
            ],
            "std": [dict(s) for s in hay.std],
        }
    doc["refinement"] = block
    doc["predicted_fk_error"] = {"rms": unc.fk_rms, "p95": unc.fk_p95}
    doc["correlation"] = {
        "parameters": list(unc.free_names),
        "matrix": [[float(v) for v in row] for row in unc.correlation],
    }
    doc["condition_number"] = unc.condition_number


def _shown(value: float) -> float:
    """Rounded as printed, without a "-0.0000" for a value that rounds to zero."""
    return round(value, 4) + 0.0


def _row_text(i: int, jt: str, vals: np.ndarray) -> str:
    a, alpha, d, theta = vals
    return (
        f"{i:>3} {jt:>2} {_shown(a * 1e3):>12.4f} {_shown(math.degrees(alpha)):>11.4f} "
        f"{_shown(d * 1e3):>12.4f} {_shown(math.degrees(theta)):>11.4f}"
    )


def _refinement_text(ref: Refinement) -> list[str]:
    unc = ref.uncertainty
    out = [
        "(± one standard deviation; 0 where the conventions hold the parameter)",
        "",
        f"refinement ({ref.loss}, {ref.samples} samples, {ref.iterations} iterations"
        f"{'' if ref.converged else ', NOT converged'}): residual RMS per coordinate "
        f"{ref.initial_residual_rms * 1e3:.4f} -> {ref.residual_rms * 1e3:.4f} mm, "
        f"noise {unc.noise * 1e3:.4f} mm",
        "  per joint: " + ", ".join(f"{r * 1e3:.4f}" for r in ref.residual_rms_joint) + " mm",
        f"  tracked point moved by the refinement: RMS {ref.fk_change_rms * 1e3:.4f} mm, "
        f"max {ref.fk_change_max * 1e3:.4f} mm over random configurations",
        f"  predicted FK error of the tracked point: RMS {unc.fk_rms * 1e3:.4f} mm, "
        f"95 % {unc.fk_p95 * 1e3:.4f} mm; condition number {unc.condition_number:.1f}",
    ]
    if ref.loss != "linear":
        out.append(
            f"  robust scale {ref.scale * 1e3:.4f} mm: {ref.downweighted} samples down-weighted"
        )
    hay = ref.hayati
    if hay is not None:
        out.append(
            f"  Hayati rows {', '.join(map(str, hay.rows))}: residual RMS "
            f"{hay.residual_rms_dh * 1e3:.5f} (DH) vs {hay.residual_rms_hayati * 1e3:.5f} mm, "
            f"chi-square {hay.chi2:.2f} ({hay.dof} dof, p = {hay.p_value:.3g}), FK difference "
            f"RMS {hay.fk_difference_rms * 1e3:.4f} mm: the data support {hay.supported.upper()}"
        )
        for i in hay.rows:
            r = hay.chain.rows[i - 1]
            out.append(
                f"    row {i}: theta {math.degrees(r.theta):.4f} deg, a {r.a * 1e3:.4f} mm, "  # type: ignore[union-attr]
                f"alpha {math.degrees(r.alpha):.5f} deg, beta {math.degrees(r.beta):.5f} deg"  # type: ignore[union-attr]
            )
    return out


def format_text(ident: Identification) -> str:
    """A report for people: DH table (mm, deg), relations, fit quality, warnings."""
    table = ident.table
    conv = ident.conventions
    ref = ident.refinement
    lines = [f"Standard DH ({table.joint_types}), conventions: {conv.preset}", ""]
    header = "  i  T       a (mm)  alpha (deg)       d (mm)  theta (deg)"
    if ref is not None:
        header += "  ± a (mm)  ± alpha (deg)  ± d (mm)  ± theta (deg)"
    lines.append(header)
    for i, (jt, row) in enumerate(zip(table.joint_types, table.as_array(), strict=True), start=1):
        text = _row_text(i, jt, row)
        if ref is not None:
            std = ref.row_std(i)
            text += (
                f"  {std['a'] * 1e3:8.4f}  {math.degrees(std['alpha']):13.4f}  "
                f"{std['d'] * 1e3:8.4f}  {math.degrees(std['theta']):13.4f}"
            )
        lines.append(text)
    if ref is not None:
        lines += _refinement_text(ref)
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


__all__ = ["DOCUMENT_UNITS", "format_text", "to_document", "tracked_point"]
