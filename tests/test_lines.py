"""Plücker lines and the dual-number classification, against known geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dhscope.identify.geometry.conventions import PAPER, RECOMMENDED
from dhscope.identify.geometry.lines import PluckerLine, closest_points, intersection_paper, relate

vec = st.tuples(*[st.floats(-1, 1)] * 3).map(np.array)


def brute_closest(p1, n1, p2, n2):
    """Closest points by solving the 2x2 normal equations directly."""
    a = np.array([[n1 @ n1, -(n1 @ n2)], [n1 @ n2, -(n2 @ n2)]])
    b = np.array([(p2 - p1) @ n1, (p2 - p1) @ n2])
    t, s = np.linalg.solve(a, b)
    return p1 + t * n1, p2 + s * n2


@settings(max_examples=200, deadline=None)
@given(vec, vec, vec, vec)
def test_closest_points_match_direct_solution_for_non_perpendicular_axes(p1, n1, p2, n2):
    """Eq. 26-27 with the unit common normal hold for any angle, not just 90 deg."""
    if np.linalg.norm(n1) < 0.1 or np.linalg.norm(n2) < 0.1:
        return
    n1, n2 = n1 / np.linalg.norm(n1), n2 / np.linalg.norm(n2)
    if np.linalg.norm(np.cross(n1, n2)) < 0.05:
        return
    f1, f2 = closest_points(PluckerLine.through(p1, n1), PluckerLine.through(p2, n2))
    g1, g2 = brute_closest(p1, n1, p2, n2)
    assert np.allclose(f1, g1, atol=1e-9) and np.allclose(f2, g2, atol=1e-9)
    # The segment between the feet is normal to both lines.
    assert abs((f2 - f1) @ n1) < 1e-9 and abs((f2 - f1) @ n2) < 1e-9


def test_unnormalised_common_normal_would_be_wrong_at_45_deg():
    """Why the unit normal matters: at 45 deg, n1 x n2 has length 0.707."""
    l1 = PluckerLine.through(np.array([0.0, 0, 0.3]), np.array([1.0, 0, 0]))
    n2 = np.array([1.0, 1.0, 0]) / math.sqrt(2)
    l2 = PluckerLine.through(np.array([0.2, -0.1, 0.8]), n2)
    f1, f2 = closest_points(l1, l2)
    assert abs(f2[2] - f1[2]) == pytest.approx(0.5)
    assert np.linalg.norm(f2 - f1) == pytest.approx(0.5)


@pytest.mark.parametrize("conv", [PAPER, RECOMMENDED], ids=["paper", "recommended"])
def test_classification_of_the_four_cases(conv):
    z = np.array([0.0, 0, 1])
    x = np.array([1.0, 0, 0])
    base = PluckerLine.through(np.array([0.1, 0.2, 0.3]), z)
    cases = {
        "identical": PluckerLine.through(np.array([0.1, 0.2, 0.9]), -z),
        "parallel": PluckerLine.through(np.array([0.4, 0.2, 0.3]), z),
        "intersecting": PluckerLine.through(np.array([0.1, 0.2, 0.5]), x),
        "skew": PluckerLine.through(np.array([0.1, 0.25, 0.5]), x),
    }
    for kind, other in cases.items():
        rel = relate(base, other, conv)
        assert rel.kind == kind
    skew = relate(base, cases["skew"], conv)
    assert skew.distance == pytest.approx(0.05)
    assert skew.angle == pytest.approx(math.pi / 2)
    # The dual part is -distance * sin(angle) (sign by orientation).
    assert abs(skew.dual) == pytest.approx(0.05)


def test_metric_tolerances_are_in_degrees_and_metres_not_raw():
    """1.5 deg apart: parallel for the paper's raw 1e-3 (< 2.56 deg), not for 0.5 deg."""
    n2 = np.array([math.sin(math.radians(1.5)), 0, math.cos(math.radians(1.5))])
    l1 = PluckerLine.through(np.array([0.0, 0, 0]), np.array([0.0, 0, 1]))
    l2 = PluckerLine.through(np.array([0.0, 0.3, 0]), n2)
    assert relate(l1, l2, PAPER).kind == "parallel"
    assert relate(l1, l2, RECOMMENDED).kind == "skew"
    assert relate(l1, l2, RECOMMENDED).parallel_margin < 0 < relate(l1, l2, PAPER).parallel_margin


@settings(max_examples=100, deadline=None)
@given(vec, vec, vec)
def test_intersection_including_lines_through_the_origin(p, n1, n2):
    """Eq. 21, and eq. 22-23's auxiliary frame when a line passes through the origin."""
    if min(np.linalg.norm(n1), np.linalg.norm(n2)) < 0.1:
        return
    n1, n2 = n1 / np.linalg.norm(n1), n2 / np.linalg.norm(n2)
    if np.linalg.norm(np.cross(n1, n2)) < 0.1:
        return
    for point in (p, np.zeros(3)):  # the second: both lines through the origin (k = 0)
        got = intersection_paper(
            PluckerLine.through(point, n1), PluckerLine.through(point, n2), 1e-3
        )
        assert np.allclose(got, point, atol=1e-9)
