"""The geometric pipeline's other discrete choices: each is decided with its margin said,
or warned.

Truth: arcs and axes of known geometry (the motion's own direction, a pair's own
angle), built here.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.geometry.fits import (
    JOINT_LOG_AGREEMENT,
    JointAxis,
    fit_circle,
    sign_by_joint_values,
)
from dhscope.identify.geometry.frames import build_frames
from dhscope.identify.geometry.joint_fit import fit_joint
from dhscope.identify.geometry.lines import NEAR_TOLERANCE
from dhscope.identify.pipeline import identify_axes

RADIUS = 0.2
"""Circle radius of the arcs (m)."""


def arc_path(knots_deg: list[float], per_leg: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """Points on a circle about base z moving through the angles ``knots_deg`` in
    turn, and those angles (rad): the motion's own direction is known."""
    angle = np.concatenate([np.linspace(a, b, per_leg) for a, b in itertools.pairwise(knots_deg)])
    angle = np.radians(angle)
    pts = np.column_stack([RADIUS * np.cos(angle), RADIUS * np.sin(angle), np.zeros_like(angle)])
    return pts, angle


@pytest.mark.parametrize("knots", [[0, 90, 30], [0, 60, -20], [0, -30, 90, 60], [0, 90, 85]])
def test_paper_direction_rule_warns_where_it_contradicts_the_motion(knots: list[float]) -> None:
    pts, _ = arc_path(knots)
    paper = fit_circle(pts, direction_rule="paper")
    robust = fit_circle(pts, direction_rule="robust")
    turns = [b - a for a, b in itertools.pairwise(knots)]
    longest = max(turns, key=abs)
    assert robust.axis.direction[2] * longest > 0  # the motion's longest sweep
    if paper.axis.direction[2] * longest < 0:
        (warning,) = [w for w in paper.warnings if "paper's direction rule" in w]
        assert f"({abs(longest):.1f} deg)" in warning
    else:
        assert not [w for w in paper.warnings if "paper's direction rule" in w]


def test_paper_direction_rule_on_a_one_way_sweep_says_nothing() -> None:
    pts, _ = arc_path([0, 90])
    assert fit_circle(pts, direction_rule="paper").warnings == ()


def test_joint_log_sign_reports_its_agreement_and_warns_when_weak() -> None:
    pts, angle = arc_path([0, 80])
    fit = fit_circle(pts)
    flipped = sign_by_joint_values(fit, -angle)  # a joint whose positive sense is -z
    assert flipped.axis.direction[2] < 0 and flipped.direction_source == "joint-log"
    assert any("correlation 1.000" in n for n in flipped.notes)
    assert not flipped.warnings
    noise = np.random.default_rng(0).normal(0.0, 1.0, len(angle))
    weak = sign_by_joint_values(fit, angle + noise)  # another joint's log, or out of step
    (warning,) = [w for w in weak.warnings if "agree only weakly" in w]
    shown = float(warning.split("correlation ")[1].split(")")[0])
    assert shown < JOINT_LOG_AGREEMENT


def _pair(angle: float) -> list[JointAxis]:
    """Two revolute axes 0.3 m apart, the second turned by ``angle`` (rad) about their
    common normal (base x): parallel for 0."""
    direction = np.array([0.0, math.sin(angle), math.cos(angle)])
    return [
        JointAxis("R", np.zeros(3), np.array([0.0, 0.0, 1.0])),
        JointAxis("R", np.array([0.3, 0.0, 0.0]), direction),
    ]


@pytest.mark.parametrize(
    ("tilt_deg", "kind", "other"),
    [(0.45, "parallel", "skew"), (0.55, "skew", "parallel")],
)
def test_a_classification_close_to_its_tolerance_is_noted_with_its_margin(
    tilt_deg: float, kind: str, other: str
) -> None:
    conv = resolve_conventions("recommended")
    ident = identify_axes(_pair(math.radians(tilt_deg)), conv, home=np.zeros(2))
    assert ident.relations[0].kind == kind
    margin = abs(math.degrees(conv.angle_tolerance) - tilt_deg)
    assert margin < NEAR_TOLERANCE * math.degrees(conv.angle_tolerance)
    (note,) = [n for n in ident.notes if "close margin" in n]
    assert f"the parallel test by {margin:.3f} deg" in note and f"classify them {other}" in note


def test_a_clear_classification_is_not_noted() -> None:
    ident = identify_axes(_pair(math.radians(3.0)), resolve_conventions("recommended"))
    assert ident.relations[0].kind == "skew"
    assert not [n for n in ident.notes if "close margin" in n]


def test_frame_0_says_when_its_x_comes_from_the_base_y() -> None:
    along_x = [JointAxis("R", np.zeros(3), np.array([1.0, 0.0, 0.0]))] * 2
    frames = build_frames(along_x, resolve_conventions("recommended"))
    assert "x = its y made normal to z (axis 1 is 0.0 deg from its x)" in frames[0].rule
    assert np.allclose(frames[0].x, [0.0, 1.0, 0.0])
    upright = [JointAxis("R", np.zeros(3), np.array([0.0, 0.0, 1.0]))] * 2
    assert build_frames(upright, resolve_conventions())[0].rule.endswith(
        "x = its x made normal to z"
    )


def test_orientations_turning_the_other_way_keep_the_points_sense_and_say_so() -> None:
    pts, angle = arc_path([0, 80])
    turning = np.column_stack(
        [np.zeros_like(angle), np.zeros_like(angle), np.sin(angle / 2), np.cos(angle / 2)]
    )
    same = fit_joint(pts, "R", orientations=turning)
    assert same.direction_source == "orientation" and same.axis.direction[2] > 0
    assert not [w for w in same.warnings if "turn the other way" in w]
    conjugated = turning * np.array([-1.0, -1.0, -1.0, 1.0])
    other = fit_joint(pts, "R", orientations=conjugated)
    assert other.direction_source == "orientation" and other.axis.direction[2] > 0
    assert [w for w in other.warnings if "turn the other way" in w]
