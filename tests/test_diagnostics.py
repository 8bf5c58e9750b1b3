"""Parallel-axis diagnostics against geometry whose answer is known in closed form.

Axis 1 is the base z axis; axis 2 passes through (D, 0, h) with direction
(0, sin g, cos g). Their common normal is the x direction at height h, so the
strict feet are (0, 0, h) and (D, 0, h), and row 1's d there is h. Tilting axis 2
by delta about the normal of the pair's plane through (D, 0, h) turns its
direction to (sin delta, sin g cos delta, cos g cos delta); the foot on axis 2
then sits at parameter u* = -D sin delta / (sin^2 delta + sin^2 g cos^2 delta),
height h + u* cos g cos delta (h - D / tan delta for g = 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.fits import JointAxis
from dhscope.identify.geometry.lines import PluckerLine, closest_points
from dhscope.identify.geometry.parallel_diagnostics import (
    DIAG_TILT,
    NEAR_PARALLEL_DIAGNOSE,
    diagnose,
    diagnosis_markdown,
)
from dhscope.identify.pipeline import identify_axes

D = 0.25
"""Distance between the two axes (m)."""
H = 0.1
"""Height of their common normal above the base (m)."""
C1 = 0.04
"""Height of axis 1's point (its circle centre, m): where the ``paper`` rule puts
a parallel pair's normal."""


def _pair(angle: float, pivot_shift: float = 0.0, preset: str = "recommended"):
    """An identification of axis 1 = base z and axis 2 at distance D, angle ``angle``."""
    n2 = np.array([0.0, math.sin(angle), math.cos(angle)])
    p2 = np.array([D, 0.0, H]) + pivot_shift * n2
    axes = [
        JointAxis("R", np.array([0.0, 0.0, C1]), np.array([0.0, 0.0, 1.0])),
        JointAxis("R", p2, n2),
        # Axis 3 meets axis 2 at a right angle: a pair far from parallel.
        JointAxis("R", p2 + np.array([0.1, 0.0, 0.0]), np.array([1.0, 0.0, 0.0])),
    ]
    return identify_axes(axes, resolve_conventions(preset))  # type: ignore[arg-type]


def _rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix form, independent of the module's Rodrigues helper."""
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rot = np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx
    return rot @ v


def test_exactly_parallel_feet_undefined_and_tilt_closed_form() -> None:
    ident = _pair(0.0)
    diag = diagnose(ident)[0]
    assert diag.kind == "parallel"
    assert diag.near_parallel
    assert diag.strict == "undefined"
    assert diag.strict_feet is None and diag.strict_d is None
    assert "undefined" in diag.explanation
    # The tilt turns axis 2 in the plane of the pair, about base y.
    np.testing.assert_allclose(np.abs(diag.tilt_axis), [0, 1, 0], atol=1e-12)
    # Tilted by delta, axis 2 meets axis 1 D / tan(delta) below (above) the pivot.
    swing = D / math.tan(DIAG_TILT)
    assert diag.d_tilt_plus == pytest.approx(H - swing, rel=1e-9)
    assert diag.d_tilt_minus == pytest.approx(H + swing, rel=1e-9)
    assert diag.d_swing == pytest.approx(swing, rel=1e-9)
    # previous-origin (the recommended default) puts d1 at 0; paper at axis 1's centre.
    assert diag.table_d == pytest.approx(0.0, abs=1e-12)
    assert diag.d_by_rule["previous-origin"] == pytest.approx(0.0, abs=1e-12)
    assert diag.d_by_rule["paper"] == pytest.approx(C1, abs=1e-12)
    assert "`paper` would give d1 = 40.00 mm" in diag.explanation


@pytest.mark.parametrize("angle_deg", [0.2, 2.0])
def test_tilted_pair_strict_feet_closed_form(angle_deg: float) -> None:
    g = math.radians(angle_deg)
    ident = _pair(g)
    diag = diagnose(ident)[0]
    # 0.2 deg is parallel under the 0.5 deg tolerance, 2 deg is skew; both near parallel.
    assert diag.kind == ("parallel" if angle_deg < 0.5 else "skew")
    assert diag.near_parallel and g < NEAR_PARALLEL_DIAGNOSE
    assert diag.angle == pytest.approx(g, rel=1e-12)
    assert diag.strict == "defined"
    f1, f2 = diag.strict_feet  # type: ignore[misc]
    np.testing.assert_allclose(f1, [0, 0, H], atol=1e-12)
    np.testing.assert_allclose(f2, [D, 0, H], atol=1e-12)
    assert diag.strict_d == pytest.approx(H, abs=1e-12)
    if diag.kind == "skew":
        assert diag.table_d == pytest.approx(H, abs=1e-12)  # the frame sits at the feet
        assert diag.strict_offset == pytest.approx(0.0, abs=1e-12)
    # Tilt in closed form (pivot = the foot on axis 2).
    s, c = math.sin(g), math.cos(g)
    for sign, got in ((1, diag.d_tilt_plus), (-1, diag.d_tilt_minus)):
        delta = sign * DIAG_TILT
        u = -D * math.sin(delta) / (math.sin(delta) ** 2 + (s * math.cos(delta)) ** 2)
        assert got == pytest.approx(H + u * c * math.cos(delta), rel=1e-9, abs=1e-12)
    # Tolerance bookkeeping comes from the relation (metric: angle, distance).
    assert diag.parallel_tolerance == pytest.approx(math.radians(0.5))
    assert diag.parallel_margin == pytest.approx(math.radians(0.5) - g, abs=1e-12)


def test_tilt_swing_matches_finite_difference_from_closest_points() -> None:
    """An off-foot pivot, so that no closed form is assumed: recompute with lines.closest_points."""
    g = math.radians(1.0)
    ident = _pair(g, pivot_shift=0.3)
    diag = diagnose(ident)[0]
    axis2 = ident.axes[1]
    for sign, got in ((1, diag.d_tilt_plus), (-1, diag.d_tilt_minus)):
        n_t = _rotate(axis2.direction, diag.tilt_axis, sign * DIAG_TILT)  # type: ignore[arg-type]
        l1 = PluckerLine.through(np.zeros(3), np.array([0.0, 0.0, 1.0]))
        l2 = PluckerLine.through(axis2.point, n_t)
        _, foot2 = closest_points(l1, l2)
        assert got == pytest.approx(float(foot2[2]), rel=1e-9)
    # Sign and size: tilting towards +w drops the normal, and by far more than
    # the tilt's own scale (D * tilt): d is ill-determined.
    assert diag.d_tilt_plus < diag.strict_d < diag.d_tilt_minus  # type: ignore[operator]
    assert diag.d_swing > 100 * D * DIAG_TILT  # type: ignore[operator]


def test_far_from_parallel_pairs_are_not_re_examined() -> None:
    ident = _pair(0.0)
    far = diagnose(ident)[1]  # axes 2 (z) and 3 (x): perpendicular
    assert not far.near_parallel
    assert far.strict == "skipped"
    assert far.d_tilt_plus is None and far.tilt_axis is None
    assert far.d_by_rule == {}


def test_markdown_table_and_explanations() -> None:
    md = diagnosis_markdown(diagnose(_pair(0.0)))
    lines = md.splitlines()
    assert lines[0].startswith("| axes | relation |")
    assert lines[1].startswith("|---|")
    assert "| 1-2 | parallel |" in md
    assert "undefined (parallel)" in md
    assert "**Axes 1-2.**" in md and "**Axes 2-3.**" not in md


@pytest.mark.shared
def test_ur3_parallel_origin_rules(faria_data) -> None:
    """UR3 with the paper's rules: d2 = 112.37 mm (paper) against 0.00 (previous-origin)."""
    from dhscope.identify.io.recording import JointRecording, Recording
    from dhscope.identify.pipeline import identify

    folder = faria_data / "UR3"
    joints = tuple(
        JointRecording(np.loadtxt(folder / f"j{j}.csv", delimiter=",")[:, 1:], f"j{j}.csv")
        for j in range(1, 7)
    )
    home = np.radians([0, 0, -90, 0, 90, 0])
    ident = identify(Recording(joints), "RRRRRR", resolve_conventions("paper"), home=home)
    diags = diagnose(ident)
    d2 = diags[1]
    assert d2.kind == "parallel" and d2.pair == (2, 3)
    assert d2.table_d * 1e3 == pytest.approx(112.37, abs=0.01)
    assert d2.d_by_rule["paper"] * 1e3 == pytest.approx(112.37, abs=0.01)
    assert d2.d_by_rule["previous-origin"] * 1e3 == pytest.approx(0.0, abs=0.01)
    assert "112.37 mm" in d2.explanation and "0.00 mm" in d2.explanation
    assert d2.strict == "defined" and abs(d2.strict_offset) > 100.0  # type: ignore[arg-type]
    assert [dg.near_parallel for dg in diags] == [False, True, True, False, False]
