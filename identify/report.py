"""Reports of an identification: the JSON document other tools read, and the text table.

The JSON/YAML document is in SI units (declared in its ``units`` block); the
text report is for people: millimetres and degrees. Both can write the table in
either DH convention and add the other forms of the same axes (``identify.forms``).

Long because the JSON document and the text report carry every part of an
identification (fits, relations, refinement, its noise model, validation, flagged
joints) and are written side by side here, so that the two say the same.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any

import numpy as np

from dhscope.identify.calibrate.known_joints import (
    CALIBRATION_INDEX,
    ESTIMATOR_NAMES,
    KnownJointCalibration,
    describe_estimator,
)
from dhscope.identify.calibrate.noise_model import NoiseModel
from dhscope.identify.calibrate.noise_model import describe as describe_noise
from dhscope.identify.calibrate.refinement import Refinement, home_point
from dhscope.identify.calibrate.validation import Validation
from dhscope.identify.forms.all_forms import kinematic_forms, modified_comparison
from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.forms.hayati import HayatiChain, HayatiRow
from dhscope.identify.forms.kinematics import frame_poses
from dhscope.identify.forms.modified import DHConvention, ModifiedRow, ModifiedTable
from dhscope.identify.forms.poe import PoeModel
from dhscope.identify.geometry.conventions import TABLE_FORMS, TableForm
from dhscope.identify.identification import Identification

Section = TableForm
"""Extra text-report sections (``--also``): a DH table in the other convention,
Hayati's rows, the product of exponentials."""

SECTIONS: tuple[Section, ...] = TABLE_FORMS

DOCUMENT_UNITS = {"length": "m", "angle": "rad"}

HAYATI_KEYS = ("theta", "a", "alpha", "beta")
"""A Hayati row's parameters in the JSON document, in the order they apply."""


def _num(value: float) -> float | None:
    """JSON has no NaN: absent quantities (a prismatic joint's radius) are null."""
    return None if value is None or not math.isfinite(value) else float(value)


def _mat(m: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row] for row in np.asarray(m)]


def _row(r: DHRow | ModifiedRow) -> dict[str, float]:
    return {"a": float(r.a), "alpha": float(r.alpha), "d": float(r.d), "theta": float(r.theta)}


def _dh_rows(table: DHTable | ModifiedTable) -> list[dict[str, float]]:
    return [_row(r) for r in table.rows]


def hayati_document(chain: HayatiChain) -> dict[str, Any]:
    """Hayati's rows (near-parallel pairs) among standard rows, as plain data."""
    rows: list[dict[str, Any]] = []
    for r in chain.rows:
        if isinstance(r, HayatiRow):
            rows.append({"kind": "hayati", **{k: float(getattr(r, k)) for k in HAYATI_KEYS}})
        else:
            rows.append({"kind": "dh", **_row(r)})
    return {
        "transform": "Rz(theta + q) Tx(a) Rx(alpha) Ry(beta) (Hayati); "
        "Rz(theta + q) Tz(d) Tx(a) Rx(alpha) (dh rows)",
        "pairs": [int(i) for i in chain.hayati_rows],
        "base": _mat(chain.base),
        "rows": rows,
    }


def poe_document(model: PoeModel) -> dict[str, Any]:
    """Screw axes (world frame, q = 0) and M, as plain data."""
    return {
        "formula": "T(q) = exp([S1] q1) ... exp([Sn] qn) M",
        "frame": "world",
        "screws": [
            {"omega": [float(v) for v in s[:3]], "v": [float(v) for v in s[3:]]}
            for s in model.screws
        ],
        "M": _mat(model.home),
    }


def to_document(
    ident: Identification, *, dh_convention: DHConvention = "standard"
) -> dict[str, Any]:
    """The identification as plain data (SI units), for JSON and YAML.

    Args:
        ident: The identification.
        dh_convention: How ``dh`` (and the nominal block) is written; a modified
            table adds its ``flange`` row. ``hayati`` and ``poe`` are always there.
    """
    table = ident.table
    forms = kinematic_forms(ident)
    written: DHTable | ModifiedTable = forms.modified if dh_convention == "modified" else table
    doc: dict[str, Any] = {
        "units": dict(DOCUMENT_UNITS),
        "joint_types": table.joint_types,
        "base": _mat(table.base),
        "dh_convention": dh_convention,
        "dh": _dh_rows(written),
        "frames": [_mat(f.pose) for f in ident.frames],
        "home": [float(v) for v in ident.home],
        "joints": [],
        "relations": [],
        "conventions": ident.conventions.describe(),
        "warnings": list(ident.warnings),
        "notes": list(ident.notes),
    }
    if isinstance(written, ModifiedTable):
        doc["flange"] = _row(written.flange)
    doc["hayati"] = hayati_document(forms.hayati)
    if forms.hayati_notes:
        doc["hayati"]["notes"] = list(forms.hayati_notes)
    doc["poe"] = poe_document(forms.poe)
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
                flagged=fit.flagged or None,
            )
        doc["joints"].append(entry)
    doc["flagged_joints"] = flagged_joints(ident)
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
    if ident.tracked_point_choice is not None:
        doc["tracked_point_choice"] = ident.tracked_point_choice.document()
    if ident.refinement is not None:
        _refinement_document(doc, ident.refinement, dh_convention)
    if ident.validation is not None:
        doc["validation"] = validation_document(ident.validation)
    if ident.fits is not None:
        doc["estimator"] = {
            "kind": ident.estimator,
            "name": ESTIMATOR_NAMES[ident.estimator],
            "calibration_index": CALIBRATION_INDEX[ident.estimator],
        }
    if ident.known_joints is not None:
        _known_joints_document(doc, ident.known_joints, dh_convention)
    if ident.comparison is not None:
        comp = ident.comparison
        mod = modified_comparison(ident) if dh_convention == "modified" else None
        nominal_rows = _dh_rows(mod.nominal if mod is not None else comp.nominal)
        difference = mod.difference if mod is not None else comp.difference
        doc["nominal"] = {
            "dh": nominal_rows,
            "difference": [
                dict(zip(("a", "alpha", "d", "theta"), map(float, row), strict=True))
                for row in difference
            ],
            "fk_rms": comp.fk_rms,
            "fk_max": comp.fk_max,
            "fk_samples": comp.samples,
        }
        if mod is not None:
            doc["nominal"]["flange"] = _row(mod.nominal.flange)
    return doc


def flagged_joints(ident: Identification) -> list[int]:
    """The joints (1-based) the geometric step could not fit alone: seeded and fitted
    by the whole-chain refinement only (``AxisFit.flagged``)."""
    return [j for j, f in enumerate(ident.fits or (), start=1) if f.flagged]


FLAG_MARK = "  << flagged"
"""Appended to a text table's row that a flagged joint's axis enters."""


def _flag_rows(ident: Identification) -> set[int]:
    """Rows (1-based) a flagged joint's axis enters: axis j is z of frame j-1, so rows
    j-1 (its a, alpha) and j (its d, theta)."""
    return {i for j in flagged_joints(ident) for i in (j - 1, j) if i >= 1}


def flagged_row_notes(ident: Identification) -> dict[int, str]:
    """Row (1-based) -> what a flagged joint makes of it, for tables that mark rows (the
    viewer's)."""
    out: dict[int, str] = {}
    for j in flagged_joints(ident):
        for i, what in ((j - 1, f"a{j - 1}, alpha{j - 1}"), (j, f"d{j}, theta{j}")):
            if i >= 1:
                said = (
                    f"joint {j} flagged: {what} depend on its axis, which the whole-chain "
                    "refinement alone fitted from a seed (see ± and the warnings)"
                )
                out[i] = f"{out[i]}; {said}" if i in out else said
    return out


def _flag_lines(ident: Identification) -> list[str]:
    joints = flagged_joints(ident)
    if not joints:
        return []
    which = ", ".join(map(str, joints))
    return [
        f"(<< flagged: joint {which} could not be fitted alone (see the warnings); its axis "
        "is the whole-chain refinement's, from a seed, and its rows are as good as their std)"
    ]


def tracked_point(ident: Identification) -> np.ndarray | None:
    """The tracked point in frame n (m): calibrated or refined, else where the joints'
    loci meet."""
    if ident.known_joints is not None:
        return ident.known_joints.tracked_point
    if ident.refinement is not None:
        return ident.refinement.tracked_point
    if not ident.fits:
        return None
    frame_n = frame_poses(ident.table, ident.home)[-1]
    choice = ident.tracked_point_choice
    world = choice.point if choice is not None else home_point(ident.fits)
    return (np.linalg.inv(frame_n) @ np.append(world, 1.0))[:3]


def noise_model_document(model: NoiseModel) -> dict[str, Any]:
    """The noise model the uncertainty assumes, for the JSON (SI)."""
    return {
        "kind": model.kind,
        "description": describe_noise(model),
        "fk_rms_white": _num(model.fk_rms_white),
        "fk_rms_ar1": _num(model.fk_rms_ar1),
        "jackknife_runs": model.jackknife_runs,
        "joints": [
            {
                "joint": jn.joint,
                "samples": jn.samples,
                "scale": list(jn.scale),
                "lag1": list(jn.lag1),
                "correlation_time": list(jn.correlation_time),
                "rho": list(jn.rho),
                "effective_samples": jn.effective_samples,
                "std_factor": jn.std_factor,
            }
            for jn in model.joints
        ],
        "warnings": list(model.warnings),
    }


def noise_model_text(model: NoiseModel) -> list[str]:
    """The report's lines on the noise model (mm)."""
    out = [f"  {describe_noise(model)}"]
    if model.kind == "ar1" and math.isfinite(model.fk_rms_white):
        ar1 = (
            f"the AR(1) covariance alone {model.fk_rms_ar1 * 1e3:.4f} mm, "
            if model.jackknife_runs and math.isfinite(model.fk_rms_ar1)
            else ""
        )
        out.append(f"  ({ar1}white noise would predict {model.fk_rms_white * 1e3:.4f} mm RMS)")
    if model.joints:
        out.append(
            "  per joint lag-1 (radial/axial): "
            + ", ".join(f"{jn.lag1[0]:.2f}/{jn.lag1[1]:.2f}" for jn in model.joints)
            + "; effective samples: "
            + ", ".join(f"{jn.effective_samples:.0f}" for jn in model.joints)
        )
    return out


def validation_document(validation: Validation) -> dict[str, Any]:
    """The held-out validation, for the JSON (SI)."""
    return {
        "folds": validation.folds,
        "samples": validation.samples,
        "chosen": validation.chosen,
        "reason": validation.reason,
        "held_out_rms": {s.model: s.rms for s in validation.scores},
        "held_out_rms_joint": {s.model: list(s.rms_joint) for s in validation.scores},
    }


def _refinement_document(
    doc: dict[str, Any], ref: Refinement, dh_convention: DHConvention = "standard"
) -> None:
    """The refinement's additions: dh[i].std, refinement, predicted_fk_error, correlation.

    ``dh[i].std`` is the standard table's (a modified table's rows are other numbers).
    """
    unc = ref.uncertainty
    if dh_convention == "standard":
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
        "converged": bool(ref.converged),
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
    if unc.noise_model is not None:
        block["noise_model"] = noise_model_document(unc.noise_model)
    if ref.held_pose is not None:
        hp = ref.held_pose
        block["held_pose"] = {
            "adopted": hp.adopted,
            "tau": hp.tau,
            "tau_best": hp.tau_best,
            "statistic": hp.statistic,
            "offsets_rms": hp.offsets_rms,
            "offsets_max": hp.offsets_max,
        }
    if ref.own_points:
        block["tracked_points"] = {str(j): [float(v) for v in p] for j, p in ref.own_points.items()}
    hay = ref.hayati
    if hay is not None:
        block["hayati"] = {
            **hayati_document(hay.chain),
            "residual_rms_dh": hay.residual_rms_dh,
            "residual_rms_hayati": hay.residual_rms_hayati,
            "chi2": hay.chi2,
            "dof": hay.dof,
            "p_value": hay.p_value,
            "supported": hay.supported,
            "fk_difference": {"rms": hay.fk_difference_rms, "max": hay.fk_difference_max},
            "converged": bool(hay.converged),
            "tracked_point": [float(v) for v in hay.tracked_point],
            "std": [dict(s) for s in hay.std],
        }
    doc["refinement"] = block
    doc["predicted_fk_error"] = {"rms": unc.fk_rms, "p95": unc.fk_p95}
    doc["correlation"] = {
        "parameters": list(unc.free_names),
        "matrix": [[float(v) for v in row] for row in unc.correlation],
    }
    doc["condition_number"] = unc.condition_number


def _known_joints_document(
    doc: dict[str, Any], cal: KnownJointCalibration, dh_convention: DHConvention
) -> None:
    """The known-joint-value calibration's additions: its ``dh[i].std`` (the table is
    its own), ``predicted_fk_error`` and the ``known_joints`` block."""
    if dh_convention == "standard":
        for i, row in enumerate(doc["dh"], start=1):
            row["std"] = cal.row_std(i)
    doc["predicted_fk_error"] = {"rms": cal.fk_rms, "p95": cal.fk_p95}
    doc["known_joints"] = cal.document()


def _shown(value: float) -> float:
    """Rounded as printed, without a "-0.0000" for a value that rounds to zero."""
    return round(value, 4) + 0.0


def _row_text(i: int | str, jt: str, vals: np.ndarray) -> str:
    a, alpha, d, theta = vals
    return (
        f"{i:>3} {jt:>2} {_shown(a * 1e3):>12.4f} {_shown(math.degrees(alpha)):>11.4f} "
        f"{_shown(d * 1e3):>12.4f} {_shown(math.degrees(theta)):>11.4f}"
    )


TEXT_HEADER = "  i  T       a (mm)  alpha (deg)       d (mm)  theta (deg)"
MODIFIED_HEADER = "  i  T   a_i-1 (mm) alpha_i-1 (deg)   d_i (mm)  theta_i (deg)"
MODIFIED_DIFF_HEADER = "  i  T      da (mm) dalpha (deg)      dd (mm) dtheta (deg)"


def _table_lines(table: DHTable | ModifiedTable) -> list[str]:
    """The rows (mm, deg) under their header; a modified table ends with its flange row F."""
    modified = isinstance(table, ModifiedTable)
    lines = [MODIFIED_HEADER if modified else TEXT_HEADER]
    for i, (jt, row) in enumerate(zip(table.joint_types, table.as_array(), strict=True), start=1):
        lines.append(_row_text(i, jt, row))
    if isinstance(table, ModifiedTable):
        lines.append(_row_text("F", "", table.flange.as_array()))
    return lines


def _modified_lines(ident: Identification) -> list[str]:
    modified = kinematic_forms(ident).modified
    lines = [
        f"Modified DH, Craig ({modified.joint_types}): row i = (a_i-1, alpha_i-1, d_i, theta_i), "
        "A_i = Rx(alpha_i-1) Tx(a_i-1) Rz(theta_i) Tz(d_i); F = the fixed flange row",
        "",
        # Modified row j is joint j's own (a_j-1, alpha_j-1 to its axis; d_j, theta_j along it).
        *_marked(_table_lines(modified), set(flagged_joints(ident))),
        *_flag_lines(ident),
    ]
    mod = modified_comparison(ident)
    if mod is not None:
        lines += ["", "difference to nominal (modified DH):", MODIFIED_DIFF_HEADER]
        for i, row in enumerate(mod.difference, start=1):
            if i <= modified.n:
                lines.append(_row_text(i, modified.joint_types[i - 1], row))
            else:
                lines.append(_row_text("F", "", row))
    return lines


def _standard_lines(ident: Identification) -> list[str]:
    table = ident.table
    lines = [f"Standard DH ({table.joint_types}), conventions: {ident.conventions.preset}", ""]
    rows = _table_lines(table)
    ref, cal = ident.refinement, ident.known_joints
    marked = _flag_rows(ident)
    row_std = cal.row_std if cal is not None else ref.row_std if ref is not None else None
    if row_std is None:
        return lines + _marked(rows, marked) + _flag_lines(ident)
    rows[0] += "  ± a (mm)  ± alpha (deg)  ± d (mm)  ± theta (deg)"
    for i in range(1, table.n + 1):
        std = row_std(i)
        rows[i] += (
            f"  {std['a'] * 1e3:8.4f}  {math.degrees(std['alpha']):13.4f}  "
            f"{std['d'] * 1e3:8.4f}  {math.degrees(std['theta']):13.4f}"
        )
    out = lines + _marked(rows, marked) + _flag_lines(ident)
    if ref is not None:
        out += _refinement_text(ref)
    else:
        out.append("(± one standard deviation; 0 where the conventions hold the parameter)")
    return out + (cal.text_lines() if cal is not None else [])


def _marked(rows: list[str], marked: set[int]) -> list[str]:
    """The table's lines (header first) with the flagged rows marked."""
    return [r + FLAG_MARK if i in marked else r for i, r in enumerate(rows)]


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
    if ref.held_pose is not None:
        out.append("  " + ref.held_pose.note())
    if unc.noise_model is not None:
        out += noise_model_text(unc.noise_model)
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
            assert isinstance(r, HayatiRow)  # hay.rows are the chain's Hayati rows
            out.append(
                f"    row {i}: theta {math.degrees(r.theta):.4f} deg, a {r.a * 1e3:.4f} mm, "
                f"alpha {math.degrees(r.alpha):.5f} deg, beta {math.degrees(r.beta):.5f} deg"
            )
    return out


def _hayati_lines(ident: Identification) -> list[str]:
    forms = kinematic_forms(ident)
    chain = forms.hayati
    pairs = ", ".join(f"{i}-{i + 1}" for i in chain.hayati_rows) or "none"
    lines = [
        "Hayati rows for near-parallel pairs (" + pairs + "): "
        "A_i = Rz(theta_i) Tx(a_i) Rx(alpha_i) Ry(beta_i), no d; other rows standard DH",
        "written from the DH table's frames (not fitted)"
        + (
            "; the refined Hayati model is in the refinement section, and is what "
            "--table hayati exports"
            if ident.refinement is not None and ident.refinement.hayati is not None
            else ""
        ),
        *forms.hayati_notes,
        "",
        "  i  kind    theta (deg)       a (mm)  alpha (deg)   beta (deg)       d (mm)",
    ]
    for i, row in enumerate(chain.rows, start=1):
        if isinstance(row, HayatiRow):
            lines.append(
                f"{i:>3}  hayati {_shown(math.degrees(row.theta)):>11.4f} "
                f"{_shown(row.a * 1e3):>12.4f} {_shown(math.degrees(row.alpha)):>12.4f} "
                f"{_shown(math.degrees(row.beta)):>12.4f} {'-':>12}"
            )
        else:
            lines.append(
                f"{i:>3}  dh     {_shown(math.degrees(row.theta)):>11.4f} "
                f"{_shown(row.a * 1e3):>12.4f} {_shown(math.degrees(row.alpha)):>12.4f} "
                f"{'-':>12} {_shown(row.d * 1e3):>12.4f}"
            )
    return lines


def _poe_lines(ident: Identification) -> list[str]:
    model = kinematic_forms(ident).poe
    lines = [
        "Product of exponentials: T(q) = exp([S1] q1) ... exp([Sn] qn) M, "
        "screws S = (omega, v) in the world frame at q = 0 (v in mm)",
        "",
        "  i  T    omega_x    omega_y    omega_z     v_x (mm)     v_y (mm)     v_z (mm)",
    ]
    for i, (jt, screw) in enumerate(zip(model.joint_types, model.screws, strict=True), start=1):
        w, v = screw[:3], screw[3:] * 1e3
        lines.append(
            f"{i:>3}  {jt} "
            + " ".join(f"{_shown(x):>10.6f}" for x in w)
            + " "
            + " ".join(f"{_shown(x):>12.4f}" for x in v)
        )
    lines += ["", "M (the last frame at q = 0; translation in mm):"]
    for row in model.home[:3]:
        lines.append(
            "  "
            + " ".join(f"{_shown(x):>10.6f}" for x in row[:3])
            + f" {_shown(row[3] * 1e3):>12.4f}"
        )
    return lines


def format_text(
    ident: Identification,
    *,
    dh_convention: DHConvention = "standard",
    also: Collection[Section] = (),
) -> str:
    """A report for people: DH table (mm, deg), relations, fit quality, warnings.

    Args:
        ident: The identification.
        dh_convention: The convention of the main table (and of the nominal differences).
        also: Extra sections, in :data:`SECTIONS` order, after the main table.
    """
    table = ident.table
    if dh_convention == "modified":
        lines = _modified_lines(ident)
        lines[0] += f", conventions: {ident.conventions.preset}"
    else:
        lines = _standard_lines(ident)
    if ident.fits is not None:
        lines += ["", describe_estimator(ident.estimator)]
    if not np.allclose(table.base, np.eye(4)):
        lines += ["", "base (frame 0 in the world, m):"]
        lines += ["  " + " ".join(f"{v:>10.6f}" for v in row) for row in table.base]
    if ident.comparison is not None:
        comp = ident.comparison
        if dh_convention == "standard":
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
    extra = {
        "standard": _standard_lines,
        "modified": _modified_lines,
        "hayati": _hayati_lines,
        "poe": _poe_lines,
    }
    for section in SECTIONS:
        if section in also and section != dh_convention:
            lines += ["", *extra[section](ident)]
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
                + ("  << flagged: seeded, plane not measured" if fit.flagged else "")
            )
    if ident.notes:
        lines += ["", "notes:"] + [f"  {n}" for n in ident.notes]
    if ident.warnings:
        lines += ["", "warnings:"] + [f"  {w}" for w in ident.warnings]
    return "\n".join(lines) + "\n"


__all__ = [
    "DOCUMENT_UNITS",
    "FLAG_MARK",
    "SECTIONS",
    "Section",
    "flagged_joints",
    "flagged_row_notes",
    "format_text",
    "hayati_document",
    "poe_document",
    "to_document",
    "tracked_point",
]
