"""Exports of the Hayati model against a simulated robot.

Truth: the simulated robot's forward kinematics of its tracked point (exact data), and
the recorded samples themselves (noisy data: the residual is recomputed here from the
exported numbers with a per-sample 1-D search, not taken from the refinement).
"""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from dhscope.app.cmd_identify import render
from dhscope.identify.calibrate.uncertainty import random_configurations
from dhscope.identify.errors import InputError
from dhscope.identify.forms.dh import DHRow, DHTable
from dhscope.identify.forms.hayati import HayatiChain, HayatiRow, hayati_end_pose
from dhscope.identify.forms.hayati_export import (
    HAYATI_CSV_COLUMNS,
    hayati_csv,
    hayati_for_export,
    hayati_from_yaml,
    hayati_latex,
    hayati_markdown,
    hayati_yaml,
)
from dhscope.identify.forms.kinematics import end_pose
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.pipeline import identify
from tests.synthetic import PUMA560, sweep, tracked_point_local

EXACT_FK = 1e-9
"""1 nm: exact data and a lossless (repr-precision) file give the same robot."""

NOISE = 5e-5
"""0.05 mm per coordinate (the refinement tests' tracker)."""

RESIDUAL_AGREEMENT = 1e-6
"""Relative: the residual recomputed from the exported numbers matches the reported one
to the per-sample search's convergence (xatol 1e-12 rad), far below noise."""

HOME6 = np.array([0.1, -0.4, 0.6, -0.3, 0.5, 0.2])
"""A recording pose with every joint off zero."""

SEARCH = 0.05
"""rad: each sample's joint value is sought within this of the commanded one (the
refined theta offsets differ from the truth by far less)."""


def near_parallel_6r(tilt_deg: float = 0.3) -> DHTable:
    """PUMA-like, axes 2-3 tilted by ``tilt_deg`` (taken as parallel: 0.5 deg tolerance)."""
    arr = PUMA560.as_array().copy()
    arr[1, 1] = math.radians(tilt_deg)
    return DHTable.from_array(arr, "RRRRRR")


def _fk(chain: HayatiChain, point: np.ndarray, q: np.ndarray) -> np.ndarray:
    return (hayati_end_pose(chain, q) @ np.append(point, 1.0))[..., :3]


def test_geometric_hayati_yaml_round_trip_is_the_simulated_robot():
    """Exact data, no refinement: the exported (geometric) Hayati YAML, parsed back,
    moves the tracked point as the simulated robot does, and has a Hayati row 2."""
    truth = near_parallel_6r(0.3)
    point = tracked_point_local(truth, HOME6)
    rec = sweep(truth, HOME6, point, samples=60)
    ident = identify(rec, truth.joint_types, resolve_conventions(refine=False), home=HOME6)
    export = hayati_for_export(ident)
    assert export.source == "geometric"
    chain, got_point = hayati_from_yaml(hayati_yaml(export))
    assert chain.hayati_rows == (2,) and got_point is not None
    q = random_configurations("RRRRRR", 200, seed=4)
    want = (end_pose(truth, q) @ np.append(point, 1.0))[:, :3]
    assert np.abs(_fk(chain, got_point, q) - want).max() < EXACT_FK
    # The tilt lives in the Hayati row's alpha/beta, not in a runaway d.
    r = chain.rows[1]
    assert isinstance(r, HayatiRow)
    assert math.hypot(r.alpha, r.beta) == pytest.approx(math.radians(0.3), abs=1e-9)
    # CSV (mm, deg) read back by hand gives the same robot: kind-labelled, d/beta empty.
    rows = list(csv.DictReader(io.StringIO(hayati_csv(export))))
    assert tuple(rows[0]) == HAYATI_CSV_COLUMNS
    parsed: list[HayatiRow | DHRow] = []
    for row in rows:
        a = float(row["a_mm"]) / 1e3
        alpha = math.radians(float(row["alpha_deg"]))
        theta = math.radians(float(row["theta_deg"]))
        if row["kind"] == "hayati":
            assert row["d_mm"] == ""
            parsed.append(HayatiRow(theta, a, alpha, math.radians(float(row["beta_deg"]))))
        else:
            assert row["beta_deg"] == ""
            parsed.append(DHRow(a, alpha, float(row["d_mm"]) / 1e3, theta))
    from_csv = HayatiChain(tuple(parsed), "RRRRRR", ident.table.base)
    assert np.abs(_fk(from_csv, got_point, q) - want).max() < EXACT_FK


def _recomputed_residual_rms(
    chain: HayatiChain, point: np.ndarray, rec, home: np.ndarray, commanded: list[np.ndarray]
) -> float:
    """RMS over every coordinate of every sample, each sample's joint value fitted."""
    ssr, count = 0.0, 0
    for j, (jr, qs) in enumerate(zip(rec.joints, commanded, strict=True)):
        for x, q0 in zip(jr.points, qs, strict=True):

            def cost(v: float, j=j, x=x) -> float:
                q = home.copy()
                q[j] = v
                return float(np.sum((_fk(chain, point, q) - x) ** 2))

            best = minimize_scalar(
                cost, bounds=(q0 - SEARCH, q0 + SEARCH), method="bounded", options={"xatol": 1e-12}
            )
            ssr += best.fun
            count += 3
    return math.sqrt(ssr / count)


def test_refined_hayati_export_has_the_reported_residual():
    """Noisy data: the refined Hayati model is what ``--table hayati`` exports, and its
    exported numbers reproduce the residual the JSON reports, on the samples."""
    truth = near_parallel_6r(0.3)
    point = tracked_point_local(truth, HOME6)
    samples = 40
    rec = sweep(truth, HOME6, point, noise=NOISE, seed=3, samples=samples)
    ident = identify(rec, truth.joint_types, resolve_conventions(refine=True), home=HOME6)
    doc = json.loads(render(ident, "json"))
    reported = doc["refinement"]["hayati"]["residual_rms_hayati"]
    text = render(ident, "yaml", table="hayati")
    assert "source: refined" in text
    chain, got_point = hayati_from_yaml(text)
    assert chain.hayati_rows == (2,) and got_point is not None
    half = math.radians(120) / 2
    commanded = [HOME6[j] + np.linspace(-half, half, samples) for j in range(6)]
    got = _recomputed_residual_rms(chain, got_point, rec, HOME6, commanded)
    assert got == pytest.approx(reported, rel=RESIDUAL_AGREEMENT)
    # ...and it is the better model here: below the DH fit's residual.
    assert got < doc["refinement"]["hayati"]["residual_rms_dh"]
    for fmt, mark in (("markdown", "refined by maximum likelihood"), ("latex", "booktabs")):
        out = render(ident, fmt, table="hayati")  # type: ignore[arg-type]
        assert mark in out and "hayati" in out
    assert "refined" in hayati_markdown(hayati_for_export(ident))


def test_people_formats_label_rows_and_leave_missing_parameters_empty():
    chain = HayatiChain(
        (DHRow(0.0, math.pi / 2, 0.3, 0.0), HayatiRow(0.1, 0.4318, 0.002, -0.004)),
        "RR",
    )
    from dhscope.identify.forms.hayati_export import HayatiExport

    export = HayatiExport(chain, np.array([0.0, 0.0, 0.07]), "geometric")
    md = hayati_markdown(export).splitlines()
    row2 = next(line for line in md if line.startswith("| 2 |"))
    cells = [c.strip() for c in row2.strip("|").split("|")]
    assert cells[2] == "hayati" and cells[3] == "431.8000" and cells[5] == "—"
    assert cells[7] == f"{math.degrees(-0.004):.4f}"
    tex = hayati_latex(export)
    assert "$\\beta_i$ (deg)" in tex and "& -- &" in tex and "not fitted" in tex


def test_bad_hayati_yaml_is_a_one_line_input_error():
    with pytest.raises(InputError, match="not a Hayati model"):
        hayati_from_yaml("name: x\ndh: []\n", "robot.yaml")
    bad = "model: hayati\njoint_types: RR\nrows: [{kind: hayati, theta: 0, a: 1, alpha: 0}]\n"
    with pytest.raises(InputError, match="1 rows for joint types RR"):
        hayati_from_yaml(bad, "h.yaml")
    bad = "model: hayati\njoint_types: R\nrows: [{kind: hayati, theta: 0, a: .nan}]\n"
    with pytest.raises(InputError, match="row 1 a must be a finite number"):
        hayati_from_yaml(bad, "h.yaml")


def test_cli_table_hayati(tmp_path, capsys):
    from dhscope.app.cli import main
    from dhscope.identify.io.robots import load_robot
    from dhscope.identify.simulate.recordings import simulate, write_recording

    write_recording(simulate(load_robot("ur3"), samples=40, seed=2), tmp_path)
    assert main(["identify", str(tmp_path), "--no-refine", "--format", "csv", "--table",
                 "hayati"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    kinds = [r["kind"] for r in csv.DictReader(io.StringIO(out))]
    assert kinds == ["dh", "hayati", "hayati", "dh", "dh", "dh"]  # UR3's parallel 2-3-4
    assert main(["identify", str(tmp_path), "--format", "latex"]) == 0
    assert "Standard DH" in capsys.readouterr().out
    assert main(["identify", str(tmp_path), "--format", "json", "--table", "hayati"]) == 2
    assert "--table hayati writes" in capsys.readouterr().err
