"""The uncertainty cones layer: drawn from the refinement's covariance, nothing without one.

Truth: :func:`identify.uncertainty.axis_direction_std` of the refinement (the cone's
drawn half-angle must be its 2-sigma times the stated factor), and cone geometry
measured back from the vertices sent to viser.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dhscope.app.viewer.uncertainty_layer import (
    CONE_LENGTH,
    MAX_HALF_ANGLE,
    TARGET_HALF_ANGLE,
    UncertaintyConesLayer,
    cone_factor,
    cone_mesh,
    cone_segments,
    cone_spec,
    nice_floor,
)
from dhscope.identify.calibrate.uncertainty import axis_direction_std
from dhscope.identify.geometry.conventions import resolve_conventions
from dhscope.identify.pipeline import identify
from tests.synthetic import UR3, sweep, tracked_point_local

HOME = np.radians([0, 0, -90, 0, 90, 0])


def _half_angles(vertices: np.ndarray) -> np.ndarray:
    """Half-angle (rad) of each rim vertex seen from the apex, about apex -> rim centre."""
    apex, rim, centre = vertices[0], vertices[1:-1], vertices[-1]
    axis = (centre - apex) / np.linalg.norm(centre - apex)
    rays = rim - apex
    cos = rays @ axis / np.linalg.norm(rays, axis=1)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def test_cone_geometry():
    vertices, faces = cone_mesh(np.zeros(3), np.array([0.0, 0.0, 2.0]), 1.0, math.radians(10))
    assert np.allclose(_half_angles(vertices.astype(float)), math.radians(10), atol=1e-6)
    assert np.allclose(vertices[1:-1, 2], 1.0)  # the rim is `length` along the axis
    assert faces.max() == len(vertices) - 1 and len(faces) == 2 * (len(vertices) - 2)
    segs = cone_segments(np.zeros(3), np.array([0.0, 0.0, 2.0]), 1.0, math.radians(10))
    rim = segs[:, 1][segs[:, 0, 2] > 0.5]  # the rim's segments end on the rim
    assert np.allclose(np.hypot(rim[:, 0], rim[:, 1]), math.tan(math.radians(10)))


@pytest.mark.parametrize(
    ("x", "want"), [(1.0, 1.0), (4.99, 2.0), (5.0, 5.0), (999.0, 500.0), (0.03, 0.02)]
)
def test_nice_floor_is_the_1_2_5_step_at_or_below(x, want):
    assert nice_floor(x) == pytest.approx(want)


def test_factor_makes_the_median_cone_a_few_degrees_and_caps_a_barely_determined_axis():
    # The paper's KUKA, rounded: six axes of ~0.001 deg, the 7th 0.06 deg.
    two_sigma_deg = np.array([0.0011, 0.00065, 0.00064, 0.00088, 0.0022, 0.0032, 0.061])
    sigma = np.radians(two_sigma_deg) / 2
    spec = cone_spec(sigma)
    median = math.degrees(2 * np.median(sigma) * spec.factor)
    # Rounded down to a 1-2-5 step: within 2.5x under the target, never above it.
    assert math.degrees(TARGET_HALF_ANGLE) / 2.5 < median <= math.degrees(TARGET_HALF_ANGLE)
    assert nice_floor(spec.factor) == spec.factor
    assert spec.factor == 5000  # 6 deg / 0.0011 deg = 5455 -> 5000
    assert list(spec.capped) == [False] * 6 + [True]
    assert spec.half_angles[6] == MAX_HALF_ANGLE
    assert np.allclose(spec.half_angles[:6], 2 * sigma[:6] * spec.factor)
    assert "2σ × 5000" in spec.legend() and "7: 0.061° (capped)" in spec.legend()
    # A user's factor is used as given.
    assert cone_spec(sigma, 100.0).factor == 100.0
    # Exact data (zero noise) asks for no factor; wide cones are not shrunk.
    assert cone_factor(np.zeros(3)) == 1.0
    assert cone_factor(np.radians([10.0, 10.0])) == 1.0


@pytest.fixture(scope="module")
def refined():
    rec = sweep(UR3, HOME, tracked_point_local(UR3, HOME), noise=5e-5, seed=1)
    return rec, identify(rec, "RRRRRR", resolve_conventions(), home=HOME)


def test_drawn_cones_are_2_sigma_times_the_stated_factor(server, refined):
    rec, ident = refined
    layer = UncertaintyConesLayer(server.scene, "/test_cones")
    layer.update(ident)
    ref = ident.refinement
    std = axis_direction_std(ref.solution, "RRRRRR", ref.uncertainty.noise)
    # 0.05 mm on ~100 mm arcs: thousandths of a degree, visible only exaggerated.
    assert (std > 0).all() and math.degrees(std.max()) < 0.05
    factor = layer.spec.factor
    legend = layer.handles["legend"].text
    assert f"2σ × {factor:g}" in legend
    for j in range(1, 7):
        mesh = layer.handles[f"cone{j}"]
        drawn = _half_angles(np.asarray(mesh.vertices, dtype=float))
        want = min(2 * std[j - 1] * factor, MAX_HALF_ANGLE)
        assert np.allclose(drawn, want, rtol=1e-4), (j, math.degrees(drawn[0]), want)
        assert f"{j}: {math.degrees(2 * std[j - 1]):.2g}°" in legend
        # The cone opens along the refined axis (z of frame j-1), from that axis.
        vertices = np.asarray(mesh.vertices, dtype=float)
        pose = ident.frames[j - 1].pose
        along = vertices[-1] - vertices[0]
        assert np.linalg.norm(along) == pytest.approx(CONE_LENGTH * layer._scale_for(ident).extent)
        assert np.allclose(np.cross(along / np.linalg.norm(along), pose[:3, 2]), 0, atol=1e-6)
        off = np.cross(vertices[0] - pose[:3, 3], pose[:3, 2])
        assert np.linalg.norm(off) < 1e-6
    # The median cone is a few degrees: the factor made it visible.
    median = math.degrees(2 * np.median(std) * factor)
    assert math.degrees(TARGET_HALF_ANGLE) / 2.5 < median <= math.degrees(TARGET_HALF_ANGLE)
    # No per-cone labels: one legend, below the robot (the axis labels are at the heads).
    assert [k for k in layer.handles if "label" in k] == []
    unrefined = identify(rec, "RRRRRR", resolve_conventions(refine=False), home=HOME)
    layer.update(unrefined)
    assert not layer.has_content and layer.spec is None
    layer.remove()


def test_a_chosen_factor_is_drawn_and_stated(server, refined):
    _, ident = refined
    layer = UncertaintyConesLayer(server.scene, "/test_cones_fixed")
    layer.update(ident)
    adaptive = layer.handles["cone1"]
    layer.update(ident, HOME + 0.3)  # a joint slider moved: the axes did not, nothing re-sent
    assert layer.handles["cone1"] is adaptive
    layer.factor = 20.0
    layer.update(ident)
    assert layer.handles["cone1"] is not adaptive
    ref = ident.refinement
    std = axis_direction_std(ref.solution, "RRRRRR", ref.uncertainty.noise)
    drawn = _half_angles(np.asarray(layer.handles["cone1"].vertices, dtype=float))
    assert np.allclose(drawn, 2 * std[0] * 20.0, rtol=1e-4)
    assert "2σ × 20 " in layer.handles["legend"].text
    layer.remove()
